/*
BreatherDialogue: a dialogue rendered offline (NRT) as one take, with a stem for each character.

`turns` are [name, text] pairs in order; `cast` maps each name (a String) to its settings,
an Event of `params` (anything BreathParams.from takes), and optionally `style`, `seed`,
`voice` and `breathSounds`. Each turn is a BreatherRender of its own text with its
character's settings: its groups come from the sidecar and are planned by the same
BreathPlanner. All of them go into one Score, each character on a rig of its own playing
to two output channels of its own (2k and 2k + 1 for the k-th of `names`, in the order they
first speak), so that each channel pair is one character's stem: its speech and breaths
alone, and the stems add up to the mix.

The turns follow the live conversation's rule (BreatherConversation.answerSpeech): an
answer's first voiced sample comes `answerGap` after the last voiced sample of the turn
before (`overlap` s earlier, default 0), and the answerer breathes in just before it, in the
gap. Offline the answerer's first breath is known, so the gap is exact to a control block.
A character still speaking (two turns of its own in a row) goes on when it can, as a live
answerer not yet ready does. A character's breaths go on counting (the variation's key)
and carrying air debt from one of its turns to the next, as in real time.

`run` writes into `dir`: stems.wav (float, two channels a character), and for each
character a folder of its name with text.txt (its turns joined by line breaks), timeline.tsv
(byte offsets into that text), frames.wav and info.tsv, as BreatherRender writes them for a
text. `breather render --dialogue` turns them into the take's files.
*/
BreatherDialogue {
	var <turns, <cast, <dir, <sidecarPort, <>overlap = 0, <>frameRate;
	var <names, <renders, <>onGroup, <>onPhase, <>releaseSidecarEarly = false, <failedToWrite = false;

	*new { |turns, cast, dir, sidecarPort| ^super.newCopyArgs(turns, cast, dir, sidecarPort).frameRate_(BreatherRig.defaultFrameRate).init }

	init {
		var before = 0;
		frameRate = BreatherRig.defaultFrameRate;
		if(turns.isKindOf(SequenceableCollection).not or: { turns.isEmpty }) {
			Error("BreatherDialogue: give a list of [name, text] turns, not %".format(turns.asCompileString)).throw
		};
		if(cast.isKindOf(Dictionary).not) { Error("BreatherDialogue: give a cast: a Dictionary of names to settings").throw };
		if(dir.isKindOf(String).not) { Error("BreatherDialogue: give a folder path").throw };
		names = [];
		turns.do { |turn, i|
			if(turn.isKindOf(SequenceableCollection).not or: { turn.size != 2 } or: { turn[0].isKindOf(String).not }
				or: { turn[1].isKindOf(String).not } or: { turn[1].every(_.isSpace) }) {
				Error("BreatherDialogue: turn % must be [a name, a String to say], not %".format(i, turn.asCompileString)).throw
			};
			if(cast[turn[0]].isNil) { Error("BreatherDialogue: % (turn %) is not in the cast".format(turn[0], i)).throw };
			if(names.includesEqual(turn[0]).not) { names = names.add(turn[0]) };
		};
		renders = turns.collect { |turn, i|
			var who = cast[turn[0]], render;
			render = BreatherRender(turn[1], dir +/+ "turn-%".format(i), who[\params], sidecarPort)
				.voice_(who[\voice] ? "").serial_(turns.copyRange(0, i - 1).count { |t| t[0] == turn[0] });
			who[\style] !? { render.style = who[\style] };
			who[\seed] !? { render.seed = who[\seed] };
			render.breathSounds = who[\breathSounds];
			render.onGroup = { |offset| onGroup.value(before + offset) };
			before = before + turn[1].size;
			render
		};
	}

	stemsPath { ^dir +/+ "stems.wav" }

	characterDir { |name| ^dir +/+ name }

	framesPath { |name| ^this.characterDir(name) +/+ "frames" }

	// Call from a Routine. Returns nil when the stems, frames and timelines are written, or a
	// message saying what went wrong (`failedToWrite`: the disk).
	run {
		var why, released = false;
		renders.do { |render| why = why ?? { render.fetchGroups } };
		if(why.isNil) {
			this.prPlan;
			if(releaseSidecarEarly) { renders.do { |render| render.sidecar.release }; released = true };
			onPhase.value("rendering the dialogue (NRT)");
			why = this.prRender;
		};
		renders.do { |render| render.forget; if(released.not) { render.sidecar.release } };
		^why
	}

	// Each turn from the end of the one before, by the conversation's rule; each character's
	// breaths counted on and its air debt carried over from its own last turn.
	prPlan {
		var state = Dictionary.new, last;
		names.do { |name| state[name] = (next: BreatherRender.lead, index: 0, debt: 0) };
		renders.do { |render, i|
			var who = state[turns[i][0]], start = BreatherRender.lead;
			last !? {
				start = BreatherConversation.answerSpeech(last, overlap) - render.firstInspiration(who[\index], who[\debt])
			};
			who.putAll(render.plan(start.max(who[\next]), who[\index], who[\debt]));
			last = render.speechEnd ? last;
		};
	}

	prRender {
		var groups = renders.sum { |render| BreatherRender.buffersFor(render.timeline.size) };
		var takes = names.sum { |name| var sounds = this.prSounds(name); sounds.nose.size + sounds.mouth.size };
		var nrt = BreatherRender.nrtServer(2 * names.size, groups + takes), why;
		var stream = BreatherNRTStream(dir, this.stemsPath, nrt.options, BreatherRender.sampleRate, "float");
		why = renders.collect(_.missingFile).detect(_.notNil) ?? { stream.start };
		if(why.isNil) {
			why = try { this.prRecord(nrt, stream) } { |error|
				failedToWrite = true;
				"the render failed (is the disk full?): %".format(error.errorString.replace("ERROR: ", ""))
			};
		};
		stream.abort;
		nrt.remove;
		^why
	}

	prSounds { |name| ^cast[name][\breathSounds] !? { |s| BreathSounds.from(s) } ? BreathSounds.default }

	// The whole Score into `stream`, then NRT.
	prRecord { |nrt, stream|
		var rigs = Dictionary.new, frames, length, why;
		var low = names.collect { |name| renders[turns.detectIndex { |t| t[0] == name }].lowLevel };
		length = (renders.collect(_.speechEnd).select(_.notNil).maxItem ? BreatherRender.lead) + BreatherRender.tail;
		BreatherRender.addSynthDefs(stream);
		frames = names.collect { |name, k|
			var rig = BreatherRig(nrt).frameRate_(frameRate).out_(2 * k);
			var files = BreatherFrameFiles(nrt, this.framesPath(name), frameRate);
			rig.allocate(this.prSounds(name));
			rigs[name] = rig;
			BreatherRender.addCharacter(stream, rig, low[k], nrt, files);
			files
		};
		// Each turn's groups come in time order and take their speech buffers in turn.
		renders.do { |render, i|
			var speech = BreatherSpeechBuffers(nrt, BreatherRender.buffersFor(render.timeline.size));
			render.timeline.do { |e| stream.addAll(render.groupBundles(e, render.lowLevel, rigs[turns[i][0]].ids, nrt, speech)) }
		};
		frames.do { |files| stream.addAll(files.finalBundles(length, length - (1 / BreatherRender.sampleRate))) };
		why = stream.finish(length);
		if(why.notNil) { ^why };
		why = BreatherRender.checkWhole(frames.collect(_.expected).flatten(1)
			++ [this.stemsPath -> (length * BreatherRender.sampleRate - BreatherRender.blockSize)]);
		if(why.notNil) { failedToWrite = true; ^why };
		names.do { |name| why = why ?? { this.prWriteCharacter(name) } };
		if(why.notNil) { failedToWrite = true };
		^why
	}

	// A character's text.txt (its turns joined by line breaks), timeline.tsv and info.tsv.
	prWriteCharacter { |name|
		var shift = 0, texts = [], rows = BreatherRender.timelineHeader;
		renders.do { |render, i|
			if(turns[i][0] == name) {
				rows = rows ++ render.timelineText(false, shift);
				texts = texts.add(render.text);
				shift = shift + render.text.size + 1;
			}
		};
		^BreatherRender.write(this.characterDir(name), BreatherRender.textFile, texts.join($\n))
			?? { BreatherRender.write(this.characterDir(name), BreatherRender.timelineFile, rows) }
			?? { BreatherRender.write(this.characterDir(name), BreatherRender.infoFile, BreatherRender.infoText(frameRate)) }
	}
}
