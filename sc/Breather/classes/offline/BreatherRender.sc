/*
BreatherRender: a take rendered offline, through NRT (scsynth -N): no audio device, no JACK.

It asks the sidecar for every breath group of the text in turn and plans each with the same
BreathPlanner as the real-time Breather, as it comes: its bundles go at once to an NRT render
that began with the first group (BreatherNRTStream), so the server renders the sound of the
groups before while the sidecar speaks the ones after. The timeline is the one the real-time
player would follow from its first inspiration (BreathPlanner.step), with each event moved to
the nearest control block (the server acts on commands at block starts), so the take is
exact: speech starts on the first sample of its expiration. Buses, buffers and nodes come from
the allocators of a Server that never boots, and the character's nodes from BreatherRig's
messages, as in real time. The render writes the sound (`take.wav`, 16-bit stereo), the seven
control values at every frame time (the folder `frames`, a minute a file: BreatherFrameFiles),
and with `stems` a float WAV of the sound, the lung and the speech alone at audio rate;
`timeline.tsv` lists each group's offsets and times and `info.tsv` the frame and sample rates.
`onGroup` (offset, size) hears of every group as it comes back, `onPhase` (a String) of the
last group planned, the rest of NRT to come. With `releaseSidecarEarly` the render lets go of
the sidecar once it has its groups, so that `breather render` may stop the sidecar it started
and free its memory. `breather render` (or `*render`) turns these into the four files of a
take (WAV, frames CSV, breaths JSON, plot).

The sidecar keeps every WAV of the text until the render has read them: the text is
forgotten only after NRT. A file missing anyway fails the render, loudly.
*/
BreatherRender {
	classvar <lead = 0.5, <tail = 1.5, <sampleRate = 48000, <blockSize = 64, <bufferLead = 0.25;
	// Buffers for the groups' speech and mouth tracks, taken in turn (BreatherSpeechBuffers):
	// a group's are held from just before its inspiration to just after its speech, so a few
	// are ever in use.
	classvar <speechBuffers = 64;
	// The files of a take's work folder that `breather report` reads (python: takes.py).
	classvar <textFile = "text.txt", <timelineFile = "timeline.tsv", <infoFile = "info.tsv";
	var <text, <dir, <params, <sidecar, <settings, <>stems = false, <>frameRate;
	var <breathSounds, <>onGroup, <>onPhase, <>releaseSidecarEarly = false;
	// Which of a character's texts this is (the budget's variation is keyed by it): 0 for a
	// take of one text, the turn's number among the character's for BreatherDialogue.
	var <>serial = 0;
	var <groups, <timeline, <failedToWrite = false, textId, released = false;

	*new { |text, dir, params, sidecarPort|
		if(text.isKindOf(String).not) { Error("BreatherRender: give a String, not %".format(text.class.name)).throw };
		if(dir.isKindOf(String).not) { Error("BreatherRender: give a folder path").throw };
		^super.newCopyArgs(text, dir, BreathParams.from(params), BreatherSidecar.forPort(sidecarPort), BreatherSettings.new)
			.frameRate_(BreatherRig.defaultFrameRate)
	}

	// The settings (BreatherSettings), each checked as a character's are.
	voice { ^settings.voice }

	voice_ { |string| settings.voice = string }

	lang { ^settings.lang }

	lang_ { |string| settings.lang = string }

	markers { ^settings.markers }

	markers_ { |string| settings.markers = string }

	style { ^settings.style }

	style_ { |name| settings.style = name }

	// The variation's seed (an Integer): the same seed, the same take.
	seed { ^settings.seed }

	seed_ { |value| settings.seed = value }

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

	// The in-breath recordings: a BreathSounds, or a folder of them (nil: the default set).
	breathSounds_ { |sounds| breathSounds = sounds !? { BreathSounds.from(sounds) } }

	lowLevel { ^settings.lowLevel(params) }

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
				File.deleteAll(work);
				action.value(nil, why);
			} {
				// Its output is posted: the paths, or what went wrong.
				[BreatherSidecar.command, "report", work, "--name", name, "--out", dir].unixCmd({ |code|
					File.deleteAll(work);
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
		var why;
		released = false;
		why = this.prWrite(textFile, text);
		if(why.notNil) { ^why };
		why = this.prRender;
		this.forget;
		if(released.not) { sidecar.release };
		^why
	}

	// Let the sidecar forget the text (after NRT has read its files).
	forget { textId !? { sidecar.forget(textId) }; textId = nil }

	stemsPath { ^dir +/+ "stems.wav" }

	takePath { ^dir +/+ "take.wav" }

	framesPath { ^dir +/+ "frames" }

	*quantize { |seconds| ^(seconds * sampleRate / blockSize).round * blockSize / sampleRate }

	// Call from a Routine: every group of the text, from the sidecar (retained until
	// `forget` and `sidecar.release`), each passed on to `onEach` (group, index) as it comes,
	// which may stop the rest with a message. `whileFirstComes` is called once the first
	// group is asked for, before its answer: the sidecar speaks it meanwhile. Returns nil, or
	// what went wrong.
	fetchGroups { |onEach, whileFirstComes|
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
			sidecar.request('/breather/group', settings.groupRequestArgs(textId, offset, low, serial),
				{ |msg| reply = msg; cond.signalAll },
				{ |code, msg| failed = "the sidecar refused a group: % %".format(code, msg); cond.signalAll }, 30);
			whileFirstComes.value;
			whileFirstComes = nil;
			// No time-out of its own: the request times out (30 s), and a wait with one would
			// leave an item in sclang's scheduler queue for 31 s after each group, answered or not.
			cond.wait { reply.notNil or: { failed.notNil } };
			if(reply.notNil) {
				groups.add(reply);
				offset = reply[\end];
				onGroup.value(offset, text.size);
				failed = onEach.value(reply, groups.size - 1);
			} { failed = failed ? "no answer from the sidecar" };
		};
		whileFirstComes.value;  // a text with no group to ask for
		^failed
	}

	// The real-time player's timeline from its first inspiration at `start`, each event on a
	// block; the breaths are counted from `index` (the variation's key) and begin with the air
	// `debt` of the breath before. Returns (next: when the next breath may begin, index:, debt:).
	plan { |start, index = 0, debt = 0|
		var low = this.lowLevel, state = (next: start, index: index, debt: debt);
		timeline = List.new;
		groups.do { |g, i| this.prPlanGroup(g, i, state, low) };
		^state.put(\index, index + groups.size)
	}

	// Plan the `i`-th group from `state` (next:, index:, debt:), which it moves on; returns its
	// timeline entry (added to `timeline`), nil for an empty group.
	prPlanGroup { |g, i, state, low|
		var plan, step, entry;
		if(g[\status] == "empty") { ^nil };
		plan = BreathPlanner.groupPlan(g, low, state[\index] + i, state[\debt]);
		step = BreathPlanner.step(plan, state[\next]);
		entry = (group: g, plan: plan, index: i,
			inspiration: this.class.quantize(step[\inspiration]), expiration: this.class.quantize(step[\expiration]),
			end: this.class.quantize(step[\end]));
		timeline.add(entry);
		state[\debt] = BreathPlanner.debtAfter(plan);
		state[\next] = step[\end] + BreathPlanner.pauseAfter(g, low);
		^entry
	}

	// The length of the first inspiration that `plan` with `index` and `debt` would give (0
	// when nothing is spoken).
	firstInspiration { |index = 0, debt = 0|
		var i = groups.detectIndex { |g| g[\status] != "empty" };
		^if(i.isNil) { 0 } { BreathPlanner.groupPlan(groups[i], this.lowLevel, index + i, debt)[\lengthInspiration] }
	}

	// When the speech of the last group ends (nil when nothing is spoken).
	speechEnd { ^timeline.notEmpty.if { timeline.last[\end] } }

	// The NRT render, begun with the first group: each group's bundles go to scsynth as soon as
	// it is planned, so that the server renders while the sidecar speaks the groups after it.
	prRender {
		var nrt = this.class.nrtServer(if(stems) { 4 } { 2 }, speechBuffers), why;
		var stream = BreatherNRTStream(dir, this.soundPath, nrt.options, sampleRate, this.sampleFormat);
		why = stream.start;
		if(why.isNil) {
			why = try { this.prStream(stream, nrt) } { |error|
				failedToWrite = true;
				"the render failed (is the disk full?): %".format(error.errorString.replace("ERROR: ", ""))
			};
		};
		stream.abort;  // after finish, nothing to do
		nrt.remove;
		^why
	}

	prStream { |stream, nrt|
		var low = this.lowLevel, state = (next: lead, index: 0, debt: 0), length, rig, frames, ring, why;
		timeline = List.new;
		why = this.fetchGroups({ |g, i|
			var e = this.prPlanGroup(g, i, state, low);
			// Nothing of the groups to come is earlier than the next one's speech buffer.
			var bound = state[\next] - bufferLead - (blockSize / sampleRate);
			(e !? { this.prMissingFile(e) }) ?? {
				e !? { stream.addAll(this.groupBundles(e, low, rig.ids, nrt, ring)) };
				stream.addAll(frames.bundlesBefore(bound));
				stream.flushBefore(bound)
			}
		}, {
			// The character, while the sidecar speaks the first group (the default breath
			// sounds are measured on their first use: about 0.2 s).
			rig = BreatherRig(nrt).frameRate_(frameRate);
			rig.allocate(breathSounds);
			frames = BreatherFrameFiles(nrt, this.framesPath, frameRate);
			ring = BreatherSpeechBuffers(nrt, speechBuffers);
			this.class.addSynthDefs(stream);
			// With stems, the lung goes to output 2 and the speech to 3.
			this.class.addCharacter(stream, rig, low, nrt, frames, if(stems) { [[rig.controlBus.index, 2], [rig.speechBus.index, 3]].collect { |io|
				Synth.basicNew(\breatherStem, nrt).newMsg(rig.group, [\in, io[0], \out, io[1]], \addToTail) } });
		});
		if(why.notNil) { ^why };
		// Let go of the sidecar (and stop watching it) before the rest of NRT, if asked: the
		// files of the groups stay in the cache, which only the sidecar evicts.
		if(releaseSidecarEarly) { sidecar.release; released = true };
		onPhase.value("rendering the sound (NRT)");
		length = (this.speechEnd ? lead) + tail;
		stream.addAll(frames.finalBundles(length, length - (1 / sampleRate)));
		why = stream.finish(length);
		if(why.notNil) { ^why };
		why = this.class.checkWhole(frames.expected ++ [this.soundPath -> (length * sampleRate - blockSize)]);
		if(why.notNil) { failedToWrite = true; ^why };
		^this.prWrite(timelineFile, this.timelineText)
			?? { this.prWrite(infoFile, this.class.infoText(frameRate)) }
	}

	soundPath { ^if(stems) { this.stemsPath } { this.takePath } }

	sampleFormat { ^if(stems) { "float" } { "int16" } }

	// A Server that never boots, for a Score of `channels` outputs that reads `buffers`
	// buffers (the groups' speech) beyond a margin of 16 (a character's breath takes, in the
	// default set).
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

	// The ring's size for `groups` groups: two buffers a group (its speech, its mouth track),
	// at most speechBuffers.
	*buffersFor { |groups| ^(2 * groups).clip(2, speechBuffers) }

	// A file of a group the sidecar no longer has: nil, or a message naming it.
	missingFile { ^timeline.collect { |e| this.prMissingFile(e) }.detect(_.notNil) }

	prMissingFile { |e|
		^if(e[\plan][\measured] and: { File.exists(e[\group][\path]).not }) {
			"the sidecar's file % for group % is gone (is its cache too small?)".format(e[\group][\path], e[\index])
		}
	}

	// The SynthDefs, at the start of a Score (a BreatherNRTStream).
	*addSynthDefs { |stream| stream.addAll(BreatherSynthDefs.all.collect { |def| [0.0, [\d_recv, def.asBytes]] }) }

	// A character on `rig` (allocated on `nrt`) into `stream`: its breath takes, its nodes and
	// the synth that writes its frames into `frames` (a BreatherFrameFiles).
	*addCharacter { |stream, rig, low, nrt, frames, extra|
		stream.add([0.0] ++ rig.sampleMessages);
		stream.add([0.0] ++ frames.setupMessages ++ rig.nodeMessages(low, RootNode(nrt)) ++ [
			Synth.basicNew(\breatherFrames, nrt).newMsg(rig.group, [\in, rig.controlBus.index] ++ frames.synthArgs, \addToTail)]
			++ (extra ? []));
	}

	// nil when each of `expected` (path -> frames at least) is whole, or a message: NRT says
	// nothing when the disk fills, and a file cut short shows it.
	*checkWhole { |expected|
		var short = expected.detect { |pair| this.frames(pair.key) < pair.value };
		^short !? { "the NRT render could not write % whole (is the disk full?)".format(short.key) }
	}

	// The bundles of timeline entry `e`, played through `ids` (a rig's): its speech (and its
	// mouth track) read into buffers of `speech` (a BreatherSpeechBuffers) shortly before its
	// inspiration and freed once its players have played the files to their end, so that
	// scsynth holds a few groups' sounds at a time however long the take; its inspiration,
	// expiration and end.
	groupBundles { |e, low, ids, nrt, speech|
		var plan = e[\plan].copy, g = e[\group], bundles = [], read, free, track = g[\mouth] ? "";
		if(plan[\measured]) {
			read = (e[\inspiration] - bufferLead).max(0);
			free = e[\expiration] + (g[\duration] - g[\speechStart]).max(0) + bufferLead;
			e[\buf] = speech.take(read, free);
			bundles = [[read, e[\buf].allocReadMsg(g[\path])], [free, [\b_free, e[\buf].bufnum]]];
			plan[\speechFrame] = (g[\speechStart] * this.prFileRate(g[\path])).round.asInteger;
			if(track.notEmpty) {
				e[\track] = speech.take(read, free);
				bundles = bundles ++ [[read, e[\track].allocReadMsg(track)], [free, [\b_free, e[\track].bufnum]]];
				plan[\trackFrame] = (g[\speechStart] * this.prFileRate(track)).round.asInteger;
			};
		};
		plan[\lengthInspiration] = e[\expiration] - e[\inspiration];
		plan[\lengthSpeech] = e[\end] - e[\expiration];
		^bundles ++ [
			[e[\inspiration]] ++ BreathPlanner.inspirationMessages(plan, low, ids.copy.put(\breathNode, nrt.nextNodeID)),
			[e[\expiration]] ++ BreathPlanner.expirationMessages(plan,
				ids.copy.put(\speechNode, if(plan[\measured]) { nrt.nextNodeID }).put(\speechBuf, e[\buf] !? _.bufnum)
					.put(\trackNode, e[\track] !? { nrt.nextNodeID }).put(\trackBuf, e[\track] !? _.bufnum)),
			[e[\end]] ++ BreathPlanner.idleMessages(ids)]
	}

	// The take files the Python package reads (breather.report, with the same headers; held
	// together by tests/python/test_protocol_sc.py): info.tsv, timeline.tsv, and the frames.tsv
	// of a take in real time (demo.scd).
	*infoText { |frameRate| ^"frameRate\t%\nsampleRate\t%\n".format(frameRate, sampleRate) }

	*timelineHeader { ^"index\tstart\tend\tinspiration_start\tinspiration_end\tspeech_start\tspeech_end\tvolume\tstatus\n" }

	*framesTsvColumns { ^["frame", "time"] ++ BreatherMirror.valueNames }

	// timeline.tsv: its header and a row for each group, the byte offsets moved by `shift`.
	timelineText { |header = true, shift = 0|
		^(if(header) { this.class.timelineHeader } { "" })
		++ timeline.collect { |e|
			this.class.timelineRow([e[\index], e[\group][\start] + shift, e[\group][\end] + shift, e[\inspiration],
				e[\expiration], e[\expiration], e[\end], e[\plan][\volumeLung], e[\group][\status]])
		}.join
	}

	// A row of timeline.tsv, its columns in the header's order; Floats in full (17 digits).
	*timelineRow { |values| ^values.collect { |x| if(x.isFloat) { x.asStringPrec(17) } { x.asString } }.join($\t) ++ "\n" }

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
