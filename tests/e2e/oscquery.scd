// End-to-end run for tests/python/test_oscquery_e2e.py: a real character on a private
// server publishes its address space (b.publish) at BREATHER_OSCQUERY_PORT in the format
// BREATHER_OSCQUERY_FORMAT, then, once the test has found the service (it sends
// /breather/e2e/go to the language port printed), speaks BREATHER_TEXT. Before that it
// tries bad ports and formats and prints each Error's message ("E2E REFUSED ...");
// BREATHER_BUSY_PORT is a port the test holds, so publishing there fails in the process.
(
var serverPort = "BREATHER_SERVER_PORT".getenv.asInteger;
var sidecarPort = "BREATHER_SIDECAR_PORT".getenv.asInteger;
var port = "BREATHER_OSCQUERY_PORT".getenv.asInteger;
var busy = "BREATHER_BUSY_PORT".getenv.asInteger;
var format = "BREATHER_OSCQUERY_FORMAT".getenv.asSymbol;
var text = "BREATHER_TEXT".getenv;
Routine {
	var s = Server(\oscqueryE2E, NetAddr("127.0.0.1", serverPort)), b, cond = CondVar.new, booted = false, go = false;
	var failing;
	s.options.numInputBusChannels = 0;
	s.waitForBoot({ booted = true; cond.signalAll });
	cond.waitFor(30, { booted });
	if(booted.not) { "E2E: server did not boot".postln; 1.exit };
	b = Breather(s, \e2e, sidecarPort: sidecarPort);
	b.whenReady { cond.signalAll };
	cond.waitFor(40, { b.ready or: { b.status == \failed } });
	if(b.ready.not) { "E2E: character not ready".postln; 1.exit };
	[[70000, \values], ["8080", \values], [0, \values], [port, \nonsense]].do { |args|
		try { b.publish(*args); "E2E ACCEPTED %".format(args).postln } { |error| "E2E REFUSED %".format(error.errorString).postln }
	};
	"E2E CLIENTS AFTER REFUSALS %".format(b.clients.size).postln;
	// A port in use: the process says so and stops; its client goes.
	failing = b.publish(busy, format);
	cond.waitFor(15, { failing.running.not });
	"E2E BUSY running % clients %".format(failing.running, b.clients.size).postln;
	b.publish(port, format);
	OSCFunc({ go = true; cond.signalAll }, '/breather/e2e/go', NetAddr("127.0.0.1", nil)).oneShot;
	"E2E LANGPORT %".format(NetAddr.langPort).postln;
	cond.waitFor(60, { go });
	b.say(text);
	b.addDependant({ cond.signalAll });
	cond.waitFor(60, { b.speaking.not and: { b.state == \idle } });
	"E2E SPOKEN".postln;
	1.wait;
	b.unpublish;
	"E2E UNPUBLISHED clients %".format(b.clients.size).postln;
	2.wait;
	b.free;
	b.sidecar.free;
	s.quit;
	1.wait;
	"E2E DONE".postln;
	0.exit;
}.play(SystemClock);
)
