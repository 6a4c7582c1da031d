/*
BreatherRender: a take rendered offline, through NRT (Score.recordNRT): no audio device,
no JACK.

It asks the sidecar for every breath group of the text in turn, plans them with the same
BreathPlanner as the real-time Breather, and writes one Score. The timeline is the one the
real-time player would follow from its first inspiration, with each event moved to the
nearest control block (the server acts on commands at block starts), so the take is
exact: speech starts on the first sample of its expiration. The Score writes the sound
(`take.wav`, 16-bit stereo), the seven control values at every frame time (`frames.wav`,
one sample a frame, from a buffer), and with `stems` a float WAV of the sound, the lung and
the speech alone at audio rate; `timeline.tsv` lists each group's offsets and times.
`breather render` turns these into the four files of a take (WAV, frames CSV, breaths
JSON, plot).
*/
BreatherRender {
	classvar <lead = 0.5, <tail = 1.5, <sampleRate = 48000, <blockSize = 64;
	var <text, <dir, <params, <sidecar, <>voice = "", <>markers = "", <>lang = "", <>stems = false, <>frameRate = 60;
	var <groups, <timeline;

	*new { |text, dir, params, sidecarPort|
		if(text.isKindOf(String).not) { Error("BreatherRender: give a String, not %".format(text.class.name)).throw };
		if(dir.isKindOf(String).not) { Error("BreatherRender: give a folder path").throw };
		^super.newCopyArgs(text, dir, Breather.checkParams(params), BreatherSidecar.forPort(sidecarPort))
	}

	// Call from a Routine. Returns nil when the stems and the timeline are written, or a
	// message saying what went wrong.
	run {
		var why, file;
		File.mkdir(dir);
		file = File(dir +/+ "text.txt", "w");
		file.write(text);
		file.close;
		why = this.prFetchGroups;
		if(why.notNil) { ^why };
		this.prPlan;
		^this.prRender
	}

	stemsPath { ^dir +/+ "stems.wav" }

	takePath { ^dir +/+ "take.wav" }

	framesPath { ^dir +/+ "frames.wav" }

	timelinePath { ^dir +/+ "timeline.tsv" }

	prFetchGroups {
		var cond = CondVar.new, answered = false, failed, offset = 0, textId = "render-%-%".format(thisProcess.pid, Main.elapsedTime.round(0.001));
		var low = params.lowLevel;
		sidecar.retain;
		sidecar.ensureRunning({ answered = true; cond.signalAll }, { |why| failed = why; cond.signalAll });
		cond.waitFor(30, { answered or: { failed.notNil } });
		if(answered.not) { sidecar.release; ^failed ? "the sidecar did not answer" };
		answered = false;
		sidecar.sendText(textId, text, { answered = true; cond.signalAll }, { |code, msg| failed = "%: %".format(code, msg); cond.signalAll });
		cond.waitFor(30, { answered or: { failed.notNil } });
		if(answered.not) { sidecar.release; ^failed ? "the sidecar did not take the text" };
		groups = List.new;
		while { offset < text.size and: { failed.isNil } } {
			var reply;
			sidecar.request('/breather/group', [textId, offset, low[\lengthUtterance], low[\urgencyLimit], markers, lang,
				BreathPlanner.ratePerMinute(low), 1.0, voice], { |msg| reply = msg; cond.signalAll },
				{ |code, msg| failed = "the sidecar refused a group: % %".format(code, msg); cond.signalAll }, 30);
			cond.waitFor(31, { reply.notNil or: { failed.notNil } });
			if(reply.notNil) {
				groups.add(BreatherSidecar.groupReply(reply));
				offset = groups.last[\end];
			} { failed = failed ? "no answer from the sidecar" };
		};
		sidecar.forget(textId);
		sidecar.release;
		^failed
	}

	*quantize { |seconds| ^(seconds * sampleRate / blockSize).round * blockSize / sampleRate }

	// The real-time player's timeline from its first inspiration, each event on a block.
	prPlan {
		var low = params.lowLevel, t = lead;
		timeline = List.new;
		groups.do { |g, i|
			var plan, expiration, ends;
			if(g[\status] != "empty") {
				plan = BreathPlanner.groupPlan(g, low, i);
				expiration = t + plan[\lengthInspiration];
				ends = expiration + plan[\lengthSpeech];
				timeline.add((group: g, plan: plan, index: i,
					inspiration: this.class.quantize(t), expiration: this.class.quantize(expiration),
					end: this.class.quantize(ends)));
				t = ends;
			};
		};
	}

	prRender {
		var score = Score.new, options = ServerOptions.new, low = params.lowLevel, cond = CondVar.new;
		var done = false, length, nextBuf = 2, nextNode = 1010, file;
		var ids = (group: 1001, control: 1002, out: 0, speechBus: 16, noseBuf: 0, mouthBuf: 1);
		var controlBus = 24, framesBuf;
		var noseSample = BreatherRig.soundsDir +/+ "nose.wav", mouthSample = BreatherRig.soundsDir +/+ "mouth.wav";
		length = (timeline.notEmpty.if { timeline.last[\end] } { lead }) + tail;
		Breather.synthDefs.do { |def| score.add([0.0, [\d_recv, def.asBytes]]) };
		score.add([0.0, [\b_allocRead, 0, noseSample], [\b_allocRead, 1, mouthSample]]);
		timeline.do { |e|
			if(e[\plan][\measured]) {
				e[\buf] = nextBuf;
				score.add([0.0, [\b_allocRead, nextBuf, e[\group][\path]]]);
				nextBuf = nextBuf + 1;
			};
		};
		framesBuf = nextBuf;
		// The control synth writes its seven channels to a private bus; with stems, the lung
		// goes to output 2 and the speech to 3.
		score.add([0.0, [\b_alloc, framesBuf, (length * frameRate).ceil.asInteger + 1, 7],
			[\g_new, 1000, 0, 0], [\g_new, 1001, 0, 1000],
			[\s_new, \breatherControl, 1002, 1, 1000, \out, controlBus, \speechBus, ids[\speechBus]]
				++ BreathPlanner.controlSettings(low),
			[\s_new, \breatherFrames, 1003, 1, 1000, \in, controlBus, \buf, framesBuf, \rate, frameRate]]
			++ if(stems) { [[\s_new, \breatherStem, 1004, 1, 1000, \in, controlBus, \out, 2],
				[\s_new, \breatherStem, 1005, 1, 1000, \in, ids[\speechBus], \out, 3]] } { [] });
		timeline.do { |e|
			var plan = e[\plan].copy, g = e[\group];
			plan[\lengthInspiration] = e[\expiration] - e[\inspiration];
			plan[\lengthSpeech] = e[\end] - e[\expiration];
			if(plan[\measured]) { plan[\speechFrame] = (g[\speechStart] * this.prFileRate(g[\path])).round.asInteger };
			score.add([e[\inspiration]] ++ BreathPlanner.inspirationMessages(plan, low, ids.copy.put(\breathNode, nextNode)));
			score.add([e[\expiration]] ++ BreathPlanner.expirationMessages(plan,
				ids.copy.put(\speechNode, if(plan[\measured]) { nextNode + 1 }).put(\speechBuf, e[\buf])));
			score.add([e[\end]] ++ BreathPlanner.idleMessages(ids));
			nextNode = nextNode + 2;
		};
		score.add([length - (1 / sampleRate), [\b_write, framesBuf, this.framesPath, "wav", "float"]]);
		score.add([length, [\c_set, 0, 0]]);
		score.sort;
		options.numOutputBusChannels = if(stems) { 4 } { 2 };
		options.numInputBusChannels = 0;
		options.sampleRate = sampleRate;
		options.blockSize = blockSize;
		options.numBuffers = (nextBuf + 16).nextPowerOfTwo.max(1024);
		options.memSize = 65536;
		options.verbosity = -1;
		score.recordNRT(dir +/+ "score.osc", if(stems) { this.stemsPath } { this.takePath }, nil, sampleRate, "WAV",
			if(stems) { "float" } { "int16" }, options, "", length, { done = true; cond.signalAll });
		cond.waitFor(3600, { done });
		if(File.exists(this.framesPath).not) { ^"the NRT render wrote nothing" };
		file = File(this.timelinePath, "w");
		file.write("index\tstart\tend\tinspiration_start\tinspiration_end\tspeech_start\tspeech_end\tvolume\tstatus\n");
		timeline.do { |e|
			file.write([e[\index], e[\group][\start], e[\group][\end], e[\inspiration], e[\expiration], e[\expiration],
				e[\end], e[\plan][\volumeLung], e[\group][\status]].collect { |x| if(x.isFloat) { x.asStringPrec(17) } { x.asString } }.join($\t) ++ "\n");
		};
		file.close;
		File.delete(dir +/+ "score.osc");
		^nil
	}

	prFileRate { |path|
		var sf = SoundFile.openRead(path), rate;
		if(sf.isNil) { ^22050 };
		rate = sf.sampleRate;
		sf.close;
		^rate
	}
}
