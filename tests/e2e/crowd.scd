// End-to-end run for the crowd's test and benchmark (tests/python/crowd.py): one character
// per line of BREATHER_TEXTS_FILE on one private server (scsynth, or supernova when
// BREATHER_SERVER_PROGRAM is "supernova"), all mirrored at 60 Hz to one client,
// 127.0.0.1:BREATHER_CLIENT_PORT, and speaking their texts at once (the says spread over
// BREATHER_SPREAD seconds, each breathing in BREATHER_LEAD s after its say). Prints what
// the client cannot see: each character's counts, the server's CPU, the sidecar's reply times.
(
var serverPort = "BREATHER_SERVER_PORT".getenv.asInteger;
var sidecarPort = "BREATHER_SIDECAR_PORT".getenv.asInteger;
var clientPort = "BREATHER_CLIENT_PORT".getenv.asInteger;
var texts = File.readAllString("BREATHER_TEXTS_FILE".getenv).split($\n).reject(_.isEmpty);
var spread = ("BREATHER_SPREAD".getenv ? "2").asFloat;
var lead = ("BREATHER_LEAD".getenv ? "2").asFloat;
var limit = ("BREATHER_LIMIT".getenv ? "120").asFloat;
var wave = ("BREATHER_WAVE".getenv ? texts.size.asString).asInteger;
// A crowd is where throughput is the point: espeak-ng's voice unless BREATHER_VOICE names another
// (a Piper voice costs a core per TTS worker: tests/bench_crowd.py --voice measures it).
var voice = "BREATHER_VOICE".getenv ? "en-us";
var percentile = { |values, p| var sorted = values.asArray.sort; sorted[(p / 100 * (sorted.size - 1)).round.asInteger] };
// A cache of the sidecar's own (a cold one, say), when BREATHER_SIDECAR_CACHE names it.
"BREATHER_SIDECAR_CACHE".getenv !? { |dir| BreatherSidecar.extraArgs = ["--cache", dir] };
if("BREATHER_SERVER_PROGRAM".getenv == "supernova") { Server.supernova } { Server.scsynth };
Routine {
	var s = Server(\crowdE2E, NetAddr("127.0.0.1", serverPort)), crowd, cond = CondVar.new, booted = false;
	var client = NetAddr("127.0.0.1", clientPort), cpu = List.new, sampler, started, replies;
	s.options.numInputBusChannels = 0;
	s.options.numOutputBusChannels = 2;
	Breather.prepareOptions(s.options, texts.size);
	s.waitForBoot({ booted = true; cond.signalAll });
	cond.waitFor(30, { booted });
	if(booted.not) { "CROWD: server did not boot".postln; 1.exit; inf.wait };
	// The crowd starts at once (or in waves of BREATHER_WAVE, each once the one before runs).
	crowd = List.new;
	texts.clump(wave).do { |some|
		var made = some.collect { |text, j| Breather(s, "c%".format(crowd.size + j).asSymbol, sidecarPort: sidecarPort) };
		made.do { |b| b.whenReady { cond.signalAll } };
		crowd.addAll(made);
		cond.waitFor(30, { made.every { |b| b.ready or: { b.status == \failed } } });
	};
	crowd = crowd.asArray;
	if(crowd.every(_.ready).not) {
		crowd.reject(_.ready).do { |b|
			"CROWD: % is % (%; buses %, takes %, group %)".format(b.name, b.status, b.failure, b.rig.controlBus,
				b.rig.takes, b.rig.group).postln
		};
		1.exit;
		inf.wait;
	};
	crowd.do { |b| b.lead = lead; b.voice = voice; b.addClient(client) };
	"CROWD READY % sclang % server % % lang % %".format(texts.size, thisProcess.pid, s.pid, Server.program.basename,
		NetAddr.langPort, s.options.protocol).postln;
	2.wait;  // quiet breathing first
	started = Main.elapsedTime;
	"CROWD SPEAKING".postln;
	crowd.do { |b, i| SystemClock.sched(spread * i / texts.size, { b.say(texts[i]); nil }) };
	// The server's CPU (its /status replies, which sclang asks for about every 0.7 s), once a second.
	sampler = Routine { loop { 1.wait; cpu.add([s.avgCPU, s.peakCPU]) } }.play(SystemClock);
	(spread + 0.5).wait;
	// Polled, not woken by every character's every change: each wake of a wait with a time-out
	// leaves an item in sclang's scheduler queue until that time-out, and a crowd fills it.
	limit = Main.elapsedTime + limit;
	while { Main.elapsedTime < limit and: { crowd.every { |b| b.speaking.not and: { b.state == \idle } }.not } } { 0.25.wait };
	sampler.stop;
	"CROWD DONE % s".format((Main.elapsedTime - started).round(0.01)).postln;
	crowd.do { |b|
		"CROWD CHARACTER % groups % holds % late % frames % speaking %".format(b.name, b.groupsSpoken, b.holds,
			b.lateGroups, b.mirror.lastCounter, b.speaking).postln
	};
	"CROWD CPU avg % peak %".format(if(cpu.isEmpty) { -1 } { cpu.collect(_[0]).mean.round(0.01) },
		if(cpu.isEmpty) { -1 } { cpu.collect(_[1]).maxItem.round(0.01) }).postln;
	replies = crowd.first.sidecar.replyTimes['/breather/group'] ? [];
	if(replies.notEmpty) {
		"CROWD SIDECAR replies % p50 % p99 % max % ms".format(replies.size, (percentile.(replies, 50) * 1000).round(0.1),
			(percentile.(replies, 99) * 1000).round(0.1), (replies.maxItem * 1000).round(0.1)).postln;
	};
	1.wait;  // the last frames on their way
	crowd.do(_.free);
	crowd.first.sidecar.free;
	1.wait;
	s.quit;
	1.wait;
	0.exit;
}.play(SystemClock);
)
