/*
BreatherRender: a take rendered offline, through NRT (Score.recordNRT): no audio device,
no JACK.

It asks the sidecar for every breath group of the text in turn, plans them with the same
BreathPlanner as the real-time Breather, and writes one Score. The timeline is the one the
real-time player would follow from its first inspiration (BreathPlanner.step), with each
event moved to the nearest control block (the server acts on commands at block starts),
so the take is exact: speech starts on the first sample of its expiration. Buses, buffers
and nodes come from the allocators of a Server that never boots, and the character's nodes
from BreatherRig's messages, as in real time. The Score writes the sound (`take.wav`,
16-bit stereo), the seven control values at every frame time (`frames.wav`, one sample a
frame, from a buffer), and with `stems` a float WAV of the sound, the lung and the speech
alone at audio rate; `timeline.tsv` lists each group's offsets and times and `info.tsv` the
frame and sample rates. `onGroup` (offset, size) hears of every group as it comes back,
`onPhase` (a String) of the NRT render starting. With `releaseSidecarEarly` the render lets go
of the sidecar once it has its groups, so that `breather render` may stop the sidecar it
started and free its memory for NRT. `breather render` (or `*render`) turns these into the four files of
a take (WAV, frames CSV, breaths JSON, plot).

The sidecar keeps every WAV of the text until the render has read them: the text is
forgotten only after NRT. A file missing anyway fails the render, loudly.
*/
BreatherRender {
	classvar <lead = 0.5, <tail = 1.5, <sampleRate = 48000, <blockSize = 64, <bufferLead = 0.25;
	var <text, <dir, <params, <sidecar, <>voice = "", <>markers = "", <>lang = "", <>stems = false, <>frameRate = 60, <style;
	var <seed, <breathSounds, <>onGroup, <>onPhase, <>releaseSidecarEarly = false;
	// Which of a character's texts this is (the budget's variation is keyed by it): 0 for a
	// take of one text, the turn's number among the character's for BreatherDialogue.
	var <>serial = 0;
	var <groups, <timeline, <failedToWrite = false, textId;

	*new { |text, dir, params, sidecarPort|
		if(text.isKindOf(String).not) { Error("BreatherRender: give a String, not %".format(text.class.name)).throw };
		if(dir.isKindOf(String).not) { Error("BreatherRender: give a folder path").throw };
		^super.newCopyArgs(text, dir, BreathParams.from(params), BreatherSidecar.forPort(sidecarPort))
			.style_(BreatherProtocol.defaultStyle).seed_(BreathVariation.defaultSeed)
	}

	style_ { |name| style = BreatherProtocol.checkStyle(name) }

	// BreathParams from a preset name and settings "name=value;name=value" (as `breather
	// render --set` passes them); throws an Error that says what is wrong.
	*paramsFrom { |preset, settings = ""|
		var pairs = [];
		settings.split($;).reject(_.isEmpty).do { |item|
			var parts = item.split($=), value;
			if(parts.size != 2) { Error("--set takes name=value, not %".format(item.quote)).throw };
			value = parts[1].stripWhiteSpace;
			if(value.isEmpty or: { "^[-+]?([0-9]+[.]?[0-9]*|[.][0-9]+)([eE][-+]?[0-9]+)?$".matchRegexp(value).not }) {
				Error("--set %: % is not a number".format(parts[0], value.quote)).throw
			};
			pairs = pairs ++ [parts[0].stripWhiteSpace.asSymbol, value.asFloat];
		};
		BreathParams.checkStrictly(*pairs);
		^BreathParams.preset(preset, *pairs)
	}

	// The variation's seed (an Integer): the same seed, the same take.
	seed_ { |value| seed = BreathVariation.checkSeed(value) }

	// The in-breath recordings: a BreathSounds, or a folder of them (nil: the default set).
	breathSounds_ { |sounds| breathSounds = sounds !? { BreathSounds.from(sounds) } }

	lowLevel { ^params.lowLevel.put(\style, style).put(\seed, seed) }

	// Render a take offline into `path` ++ ".wav", "-frames.csv", "-breaths.json" and ".png".
	// `action` gets the paths, or nil and a message. Returns at once.
	*render { |text, path, params, action, sidecarPort, style, seed, breathSounds|
		var name, dir, work, render;
		if(path.isKindOf(String).not or: { path.isEmpty }) { Error("Breather.render: give a path, not %".format(path.asCompileString)).throw };
		path = path.standardizePath;
		name = PathName(path).fileName;
		dir = PathName(path).pathOnly;
		if(name.isEmpty) { Error("Breather.render: % names a folder, not a take".format(path.quote)).throw };
		work = Platform.defaultTempDir +/+ "breather-render-%-%".format(thisProcess.pid, UniqueID.next);
		render = this.new(text, work, params, sidecarPort);  // checks text and params
		style !? { render.style = style };
		seed !? { render.seed = seed };
		breathSounds !? { render.breathSounds = breathSounds };
		Routine {
			var why = render.run;
			if(why.notNil) {
				("rm -rf" + work.shellQuote).unixCmd(postOutput: false);
				action.value(nil, why);
			} {
				// Its output is posted: the paths, or what went wrong.
				[BreatherSidecar.command, "report", work, "--name", name, "--out", dir].unixCmd({ |code|
					("rm -rf" + work.shellQuote).unixCmd(postOutput: false);
					if(code == 0) {
						action.value([".wav", "-frames.csv", "-breaths.json", ".png"].collect { |suffix| path ++ suffix })
					} { action.value(nil, "breather report failed (status %)".format(code)) };
				}, true);
			};
		}.play(AppClock);
	}

	// Call from a Routine. Returns nil when the take, the frames and the timeline are
	// written, or a message saying what went wrong (a full disk, a sidecar that failed);
	// `failedToWrite` says whether it was the disk.
	run {
		var why, released = false;
		why = this.prWrite("text.txt", text);
		if(why.notNil) { ^why };
		why = this.fetchGroups;
		if(why.isNil) {
			this.plan(lead);
			// Let go of the sidecar (and stop watching it) before NRT, if asked: the files of
			// the groups stay in the cache, which only the sidecar evicts.
			if(releaseSidecarEarly) { sidecar.release; released = true };
			onPhase.value("rendering the sound (NRT)");
			why = this.prRender;
		};
		this.forget;
		if(released.not) { sidecar.release };
		^why
	}

	// Let the sidecar forget the text (after NRT has read its files).
	forget { textId !? { sidecar.forget(textId) }; textId = nil }

	stemsPath { ^dir +/+ "stems.wav" }

	takePath { ^dir +/+ "take.wav" }

	framesPath { ^dir +/+ "frames.wav" }

	timelinePath { ^dir +/+ "timeline.tsv" }

	infoPath { ^dir +/+ "info.tsv" }

	*quantize { |seconds| ^(seconds * sampleRate / blockSize).round * blockSize / sampleRate }

	// Call from a Routine: every group of the text, from the sidecar (retained until
	// `forget` and `sidecar.release`). Returns nil, or what went wrong.
	fetchGroups {
		var cond = CondVar.new, answered = false, failed, offset = 0;
		var low = this.lowLevel;
		textId = "render-%-%".format(thisProcess.pid, UniqueID.next);
		sidecar.retain;
		sidecar.ensureRunning({ answered = true; cond.signalAll }, { |why| failed = why; cond.signalAll });
		cond.waitFor(30, { answered or: { failed.notNil } });
		if(answered.not) { ^failed ? "the sidecar did not answer" };
		answered = false;
		sidecar.sendText(textId, text, { answered = true; cond.signalAll }, { |code, msg| failed = "%: %".format(code, msg); cond.signalAll });
		cond.waitFor(30, { answered or: { failed.notNil } });
		if(answered.not) { ^failed ? "the sidecar did not take the text" };
		groups = List.new;
		while { offset < text.size and: { failed.isNil } } {
			var reply;
			sidecar.request('/breather/group', BreathPlanner.groupRequestArgs(textId, offset, low, markers, lang, voice, style, serial),
				{ |msg| reply = msg; cond.signalAll },
				{ |code, msg| failed = "the sidecar refused a group: % %".format(code, msg); cond.signalAll }, 30);
			// No time-out of its own: the request times out (30 s), and a wait with one would
			// leave an item in sclang's scheduler queue for 31 s after each group, answered or not.
			cond.wait { reply.notNil or: { failed.notNil } };
			if(reply.notNil) {
				groups.add(reply);
				offset = reply[\end];
				onGroup.value(offset, text.size);
			} { failed = failed ? "no answer from the sidecar" };
		};
		^failed
	}

	// The real-time player's timeline from its first inspiration at `start`, each event on a
	// block; the breaths are counted from `index` (the variation's key) and begin with the air
	// `debt` of the breath before. Returns (next: when the next breath may begin, index:, debt:).
	plan { |start, index = 0, debt = 0|
		var low = this.lowLevel, t = start;
		timeline = List.new;
		groups.do { |g, i|
			var plan, step;
			if(g[\status] != "empty") {
				plan = BreathPlanner.groupPlan(g, low, index + i, debt);
				debt = BreathPlanner.debtAfter(plan);
				step = BreathPlanner.step(plan, t);
				timeline.add((group: g, plan: plan, index: i,
					inspiration: this.class.quantize(step[\inspiration]), expiration: this.class.quantize(step[\expiration]),
					end: this.class.quantize(step[\end])));
				t = step[\end] + BreathPlanner.pauseAfter(g, low);
			};
		};
		^(next: t, index: index + groups.size, debt: debt)
	}

	// The length of the first inspiration that `plan` with `index` and `debt` would give (0
	// when nothing is spoken).
	firstInspiration { |index = 0, debt = 0|
		var i = groups.detectIndex { |g| g[\status] != "empty" };
		^if(i.isNil) { 0 } { BreathPlanner.groupPlan(groups[i], this.lowLevel, index + i, debt)[\lengthInspiration] }
	}

	// When the speech of the last group ends (nil when nothing is spoken).
	speechEnd { ^timeline.notEmpty.if { timeline.last[\end] } }

	prRender {
		var nrt = this.class.nrtServer(if(stems) { 4 } { 2 }, timeline.size), why;
		why = try { this.prRecord(nrt) } { |error|
			failedToWrite = true;
			"the render failed (is the disk full?): %".format(error.errorString.replace("ERROR: ", ""))
		};
		nrt.remove;
		^why
	}

	// A Server that never boots, for a Score of `channels` outputs that reads `buffers`
	// buffers (the groups' speech, whose numbers stay taken after b_free) beyond a margin of
	// 16 (a character's breath takes, in the default set).
	*nrtServer { |channels, buffers|
		var nrt = Server(("breatherNRT" ++ UniqueID.next).asSymbol, NetAddr("127.0.0.1", 0));
		nrt.options.numOutputBusChannels = channels;
		nrt.options.numInputBusChannels = 0;
		nrt.options.sampleRate = sampleRate;
		nrt.options.blockSize = blockSize;
		nrt.options.numBuffers = (buffers + 16).nextPowerOfTwo.max(1024);
		nrt.options.memSize = 65536;
		nrt.options.verbosity = -1;
		nrt.newAllocators;  // after the options: the buses above the outputs
		^nrt
	}

	// A file of a group the sidecar no longer has: nil, or a message naming it.
	missingFile {
		var missing = timeline.detect { |e| e[\plan][\measured] and: { File.exists(e[\group][\path]).not } };
		^missing !? { "the sidecar's file % for group % is gone (is its cache too small?)".format(missing[\group][\path], missing[\index]) }
	}

	// The SynthDefs, at the start of a Score.
	*addSynthDefs { |score| BreatherSynthDefs.all.do { |def| score.add([0.0, [\d_recv, def.asBytes]]) } }

	// A character on `rig` (allocated on `nrt`) into `score`, `length` s long: its breath
	// takes, its nodes and the synth that writes its frames at `frameRate` into a buffer.
	// Returns the frames buffer, to write at the end with `framesMessage`.
	*addCharacter { |score, rig, low, nrt, length, frameRate, extra|
		var framesBuf = Buffer(nrt, (length * frameRate).ceil.asInteger + 1, BreatherMirror.valueNames.size);
		var framesSynth = Synth.basicNew(\breatherFrames, nrt);
		score.add([0.0] ++ rig.sampleMessages);
		score.add([0.0, framesBuf.allocMsg] ++ rig.nodeMessages(low, RootNode(nrt)) ++ [
			framesSynth.newMsg(rig.group, [\in, rig.controlBus.index, \buf, framesBuf.bufnum, \rate, frameRate], \addToTail)]
			++ (extra ? []));
		^framesBuf
	}

	// The last message of a Score `length` s long: write the frames of `framesBuf` to `path`.
	*framesMessage { |framesBuf, path, length| ^[length - (1 / sampleRate), framesBuf.writeMsg(path, "wav", "float")] }

	// Record `score` (`length` s, on `nrt`'s options) into `path` through scsynth NRT, from
	// a Routine; then check that each of `expected` (path -> frames at least) is whole.
	// Returns nil, or a message (a full disk).
	*recordScore { |score, nrt, dir, path, length, sampleFormat, expected|
		var cond = CondVar.new, done = false, short;
		score.add([length, [\c_set, 0, 0]]);
		score.sort;
		score.recordNRT(dir +/+ "score.osc", path, nil, sampleRate, "WAV", sampleFormat, nrt.options, "", length,
			{ done = true; cond.signalAll });
		cond.waitFor(3600, { done });
		File.delete(dir +/+ "score.osc");
		// NRT says nothing when the disk fills: a file cut short shows it.
		short = expected.detect { |pair| this.frames(pair.key) < pair.value };
		^short !? { "the NRT render could not write % whole (is the disk full?)".format(short.key) }
	}

	// Add this text's groups to `score`, played through `ids` (a rig's), their speech read
	// into buffers of `nrt` shortly before each group and freed after it, within `length`.
	addGroups { |score, low, ids, nrt, length|
		// Each group's speech is read shortly before its inspiration and freed once its player
		// has played the file to its end, so that scsynth holds a few groups' sounds at a
		// time however long the take (each its own bufnum, as before: the same take, byte for byte).
		timeline.do { |e|
			if(e[\plan][\measured]) {
				e[\buf] = Buffer(nrt);
				score.add([(e[\inspiration] - bufferLead).max(0), e[\buf].allocReadMsg(e[\group][\path])]);
				score.add([(e[\expiration] + (e[\group][\duration] - e[\group][\speechStart]).max(0) + bufferLead)
					.min(length - (2 / sampleRate)), [\b_free, e[\buf].bufnum]]);  // not freeMsg: its bufnum stays taken
			};
		};
		timeline.do { |e| this.prAddGroup(score, e, low, ids, nrt) };
	}

	prRecord { |nrt|
		var score = Score.new, low = this.lowLevel, length, rig, framesBuf, stemSynths, sound, why;
		why = this.missingFile;
		if(why.notNil) { ^why };
		length = (this.speechEnd ? lead) + tail;
		rig = BreatherRig(nrt).frameRate_(frameRate);
		rig.allocate(breathSounds);
		this.class.addSynthDefs(score);
		// With stems, the lung goes to output 2 and the speech to 3.
		stemSynths = if(stems) { [[rig.controlBus.index, 2], [rig.speechBus.index, 3]].collect { |io|
			Synth.basicNew(\breatherStem, nrt).newMsg(rig.group, [\in, io[0], \out, io[1]], \addToTail) } } { [] };
		framesBuf = this.class.addCharacter(score, rig, low, nrt, length, frameRate, stemSynths);
		this.addGroups(score, low, rig.ids, nrt, length);
		score.add(this.class.framesMessage(framesBuf, this.framesPath, length));
		sound = if(stems) { this.stemsPath } { this.takePath };
		why = this.class.recordScore(score, nrt, dir, sound, length, if(stems) { "float" } { "int16" },
			[this.framesPath -> framesBuf.numFrames, sound -> (length * sampleRate - blockSize)]);
		if(why.notNil) { failedToWrite = true; ^why };
		^this.prWrite("timeline.tsv", this.timelineText)
			?? { this.prWrite("info.tsv", this.class.infoText(frameRate)) }
	}

	*infoText { |frameRate| ^"frameRate\t%\nsampleRate\t%\n".format(frameRate, sampleRate) }

	*timelineHeader { ^"index\tstart\tend\tinspiration_start\tinspiration_end\tspeech_start\tspeech_end\tvolume\tstatus\n" }

	prAddGroup { |score, e, low, ids, nrt|
		var plan = e[\plan].copy, g = e[\group];
		plan[\lengthInspiration] = e[\expiration] - e[\inspiration];
		plan[\lengthSpeech] = e[\end] - e[\expiration];
		if(plan[\measured]) { plan[\speechFrame] = (g[\speechStart] * this.prFileRate(g[\path])).round.asInteger };
		score.add([e[\inspiration]] ++ BreathPlanner.inspirationMessages(plan, low, ids.copy.put(\breathNode, nrt.nextNodeID)));
		score.add([e[\expiration]] ++ BreathPlanner.expirationMessages(plan,
			ids.copy.put(\speechNode, if(plan[\measured]) { nrt.nextNodeID }).put(\speechBuf, e[\buf] !? _.bufnum)));
		score.add([e[\end]] ++ BreathPlanner.idleMessages(ids));
	}

	// timeline.tsv: its header and a row for each group, the byte offsets moved by `shift`.
	timelineText { |header = true, shift = 0|
		^(if(header) { this.class.timelineHeader } { "" })
		++ timeline.collect { |e|
			[e[\index], e[\group][\start] + shift, e[\group][\end] + shift, e[\inspiration], e[\expiration], e[\expiration],
				e[\end], e[\plan][\volumeLung], e[\group][\status]].collect { |x| if(x.isFloat) { x.asStringPrec(17) } { x.asString } }.join($\t) ++ "\n"
		}.join
	}

	// Write a file of the work folder; nil, or what went wrong (a full disk makes File fail).
	prWrite { |fileName, string|
		var why = this.class.write(dir, fileName, string);
		if(why.notNil) { failedToWrite = true };
		^why
	}

	*write { |dir, fileName, string|
		var path = dir +/+ fileName, file;
		^try {
			File.mkdir(dir);
			file = File(path, "w");
			if(file.isOpen.not) { Error("cannot open").throw };
			file.write(string);
			file.close;
			nil
		} { |error|
			file !? { try { file.close } };
			"cannot write % (is the disk full?): %".format(path, error.errorString.replace("ERROR: ", ""))
		}
	}

	// How many frames a sound file holds: 0 when it is missing or cannot be read.
	*frames { |path|
		var sf = SoundFile.openRead(path), frames;
		if(sf.isNil) { ^0 };
		frames = sf.numFrames;
		sf.close;
		^frames
	}

	prFileRate { |path|
		var sf = SoundFile.openRead(path), rate;
		if(sf.isNil) { Error("BreatherRender: cannot read %".format(path)).throw };
		rate = sf.sampleRate;
		sf.close;
		^rate
	}
}
