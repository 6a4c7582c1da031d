// The real-time demo, run by `breather demo`: a character on a server of its own reads
// $BREATHER_TEXT_FILE aloud, through JACK; this records what is played (demo.wav), every
// mirrored frame (frames.tsv: numbers only; `breather demo` writes the CSV) and the timeline of its breath groups (timeline.tsv)
// into $BREATHER_WORK. Times are seconds from the start of the recording.
(
var fail = { |message| "BREATHER-ERROR 1 %".format(message).postln; 1.exit; nil.alwaysYield };  // waits for the exit
// Ends this sclang when `breather` stops the take or is gone (BreatherParentWatch).
BreatherParentWatch.fromEnvironment;
Routine {
	var work = "BREATHER_WORK".getenv, text = File.readAllString("BREATHER_TEXT_FILE".getenv);
	var port = "BREATHER_SERVER_PORT".getenv.asInteger, sidecarPort = "BREATHER_SIDECAR_PORT".getenv.asInteger;
	var s = Server(\breatherDemo, NetAddr("127.0.0.1", port)), cond = CondVar.new, booted = false;
	var b, buf, recorder, recStart, frames, watcher, t, file;
	s.options.numInputBusChannels = 0;
	s.options.numOutputBusChannels = 2;
	s.waitForBoot({ booted = true; cond.signalAll });
	cond.waitFor(30, { booted });
	if(booted.not) { fail.("the server did not boot (is JACK running?)") };
	b = Breather(s, \demo, sidecarPort: sidecarPort);
	// A take like a render's: the same seed, the same groups and breaths.
	b.seed = ("BREATHER_SEED".getenv ? BreathVariation.defaultSeed.asString).asInteger;
	b.voice = "BREATHER_VOICE".getenv ? "";
	// And the render's first breath: sized for its measured group, which the lead leaves time
	// to fetch (with no lead the first breath is an estimate, corrected in flight).
	b.lead = BreatherStateMachine.startLead;
	b.whenReady { cond.signalAll };
	cond.waitFor(40, { b.ready or: { b.status == \failed } });
	if(b.ready.not) { fail.("the character did not start: %".format(b.failure)) };
	buf = Buffer.alloc(s, 65536, 2);
	s.sync;
	buf.write(work +/+ "demo.wav", "wav", "int16", 0, 0, true);
	s.sync;
	frames = File(work +/+ "frames.tsv", "w");
	frames.write(BreatherRender.framesTsvColumns.join($\t) ++ "\n");
	t = Main.elapsedTime;
	recStart = t - b.epoch;
	recorder = Synth.basicNew(\breatherRecord, s);
	s.sendBundle(t + b.latency - thisThread.seconds, recorder.newMsg(s, [\buf, buf], \addToTail));
	watcher = { |who, what, counter, time, values|
		var at = time - recStart;
		if(what == \frame and: { at >= 0 }) {
			frames.write(([counter, at] ++ values).collect { |x| if(x.isFloat) { x.asStringPrec(17) } { x.asString } }.join($\t) ++ "\n");
		};
	};
	b.mirror.addDependant(watcher);
	"DEMO speaking % characters".format(text.size).postln;
	0.5.wait;
	b.say(text);
	b.addDependant({ cond.signalAll });
	cond.waitFor(text.size * 0.2 + 30, { b.speaking.not and: { b.state == \idle } });
	1.5.wait;
	t = Main.elapsedTime;
	s.sendBundle(t + b.latency - thisThread.seconds, recorder.freeMsg);
	(b.latency + 0.2).wait;
	buf.close;
	buf.free;
	b.mirror.removeDependant(watcher);
	frames.close;
	file = File(work +/+ BreatherRender.timelineFile, "w");
	file.write(BreatherRender.timelineHeader);
	b.history.do { |g, i|
		file.write(BreatherRender.timelineRow([i, g[\start], g[\end], g[\inspiration] - recStart, g[\time] - recStart,
			g[\time] - recStart, g[\time] + g[\duration] - recStart, g[\volume], g[\status]]));
	};
	file.close;
	"DEMO-OK % groups, % held breaths, % late".format(b.history.size, b.holds, b.lateGroups).postln;
	b.free;
	b.sidecar.free;
	s.quit;
	1.wait;
	0.exit;
}.play(AppClock);
)
