// End-to-end run for the mirror's tests (tests/python/test_mirror_*.py) and benchmarks: a
// real character on a private server mirrors to the clients named by BREATHER_CLIENTS while
// it speaks a text. BREATHER_CLIENTS is "port:format[:mapping] ...", e.g.
// "9000:breather 9001:vmc:arkit"; formats and mappings are symbols, checked by addClient.
(
var serverPort = "BREATHER_SERVER_PORT".getenv.asInteger;
var sidecarPort = "BREATHER_SIDECAR_PORT".getenv.asInteger;
var clients = "BREATHER_CLIENTS".getenv.split($ ).reject(_.isEmpty).collect { |spec| spec.split($:) };
var text = "BREATHER_TEXT".getenv;
Routine {
	var s = Server(\mirrorE2E, NetAddr("127.0.0.1", serverPort)), b, cond = CondVar.new, booted = false;
	s.options.numInputBusChannels = 0;
	// A benchmark may listen to the server's own replies beside sclang.
	s.options.maxLogins = ("BREATHER_MAX_LOGINS".getenv ? "1").asInteger;
	s.waitForBoot({ booted = true; cond.signalAll });
	cond.waitFor(30, { booted });
	if(booted.not) { "E2E: server did not boot".postln; 1.exit };
	b = Breather(s, \e2e, sidecarPort: sidecarPort);
	b.whenReady { cond.signalAll };
	cond.waitFor(40, { b.ready or: { b.status == \failed } });
	if(b.ready.not) { "E2E: character not ready".postln; 1.exit };
	clients.do { |spec|
		b.addClient(NetAddr("127.0.0.1", spec[0].asInteger), (spec[1] ? "breather").asSymbol, spec[2] !? (_.asSymbol));
	};
	"E2E LANGPORT %".format(NetAddr.langPort).postln;
	2.wait;  // quiet breathing first, and time for a handshake
	b.say(text);
	b.addDependant({ |who, what, event|
		// Each group's mouth track, for tests/python/test_mouth_live.py.
		if(what == \group) { "E2E MOUTH % % %".format(event[\time].asStringPrec(17), event[\speechStart].asStringPrec(17), event[\mouth]).postln };
		cond.signalAll
	});
	cond.waitFor(("BREATHER_LIMIT".getenv ? "120").asFloat, { b.speaking.not and: { b.state == \idle } });
	2.wait;
	"E2E CLOCK rate % sampleRate % marks % jumps %".format(b.mirror.clock.measuredRate.asStringPrec(12),
		b.mirror.clock.measuredSampleRate.asStringPrec(12), b.mirror.clock.marksUsed, b.mirror.clock.jumps).postln;
	"E2E DONE groups % holds % late %".format(b.groupsSpoken, b.holds, b.lateGroups).postln;
	b.free;
	b.sidecar.free;
	s.quit;
	1.wait;
	0.exit;
}.play(SystemClock);
)
