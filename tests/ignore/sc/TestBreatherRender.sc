/*
Breather.render from sclang: an offline take through NRT, with the real sidecar.
*/
TestBreatherRender : UnitTest {

	test_renderWritesATakeFromSclang {
		var port = BreatherTestSupport.freeUdpPort, dir = Platform.defaultTempDir +/+ "breather-test-render-%".format(port);
		var text = "Rendered offline, this line breathes where a person would. It has no server to play on_ "
			"and it needs no sound card at all. Every breath is planned as in real time.";
		var cond = CondVar.new, paths, why, done = false, breaths;
		File.mkdir(dir);
		Breather.render(text, dir +/+ "line", nil, { |p, w| paths = p; why = w; done = true; cond.signalAll }, port);
		cond.waitFor(120, { done });
		this.assert(done, "the render finished");
		this.assert(paths.notNil, "and worked (%)".format(why));
		if(paths.isNil) { ^this };
		paths.do { |p| this.assert(File.exists(p), "% exists".format(p)) };
		breaths = File.readAllString(dir +/+ "line-breaths.json").parseJSON;
		this.assert(breaths.size >= 2, "several breath groups (%)".format(breaths.size));
		this.assertEquals(breaths.collect { |b| b["text"] }.join, text, "the groups tile the text");
		this.assertException({ Breather.render(42, dir +/+ "x") }, Error, "a text is a String");
		this.assertException({ Breather.render("words", "") }, Error, "a path is needed");
		this.assertException({ Breather.render("words", dir +/+ "x", [\noSuchParameter, 1]) }, Error, "params are checked");
		BreatherSidecar.forPort(port).free;
		("rm -rf" + dir.shellQuote).unixCmd(postOutput: false);
	}

	// A dialogue from sclang: a rig per character on channels of its own, the answer
	// answerGap after the question (BreatherConversation.answerSpeech), bad turns refused.
	test_dialogueRendersACharacterOnEachPairOfChannels {
		var port = BreatherTestSupport.freeUdpPort, dir = Platform.defaultTempDir +/+ "breather-test-dialogue-%".format(port);
		var cast = Dictionary["ada" -> (params: BreathParams.preset(\calm), seed: 3), "bob" -> (params: nil, seed: 7)];
		var turns = [["ada", "Are you coming with us?"], ["bob", "In a minute, I think."]];
		var d = BreatherDialogue(turns, cast, dir, port), why, sf, gap;
		why = d.run;
		this.assert(why.isNil, "the dialogue rendered (%)".format(why));
		if(why.notNil) { BreatherSidecar.forPort(port).free; ^this };
		this.assertEquals(d.names, ["ada", "bob"], "the characters in the order they speak");
		sf = SoundFile.openRead(d.stemsPath);
		this.assertEquals(sf !? _.numChannels, 4, "two channels a character");
		sf !? _.close;
		gap = d.renders[1].timeline.first[\expiration] - d.renders[0].speechEnd;
		this.assert((gap - BreatherConversation.answerGap).abs <= (BreatherRender.blockSize / BreatherRender.sampleRate),
			"bob speaks answerGap after ada stops, to a block (% s)".format(gap));
		this.assert(d.renders[1].timeline.first[\inspiration] < d.renders[1].timeline.first[\expiration], "after a breath");
		d.names.do { |name| this.assert(File.exists(d.framesPath(name)), "% has its frames".format(name)) };
		this.assertException({ BreatherDialogue([], cast, dir) }, Error, "a dialogue has turns");
		this.assertException({ BreatherDialogue([["cy", "Hello."]], cast, dir) }, Error, "every speaker is cast");
		this.assertException({ BreatherDialogue([["ada", "  "]], cast, dir) }, Error, "every turn says something");
		BreatherSidecar.forPort(port).free;
		("rm -rf" + dir.shellQuote).unixCmd(postOutput: false);
	}

	// The sync measured in the rendered signals, not taken from the timeline: for every
	// group, the first voiced sample of the speech and the start of the lung's fall.
	test_speechStartsWhereTheLungStartsToFallInTheRenderedSignals {
		var port = BreatherTestSupport.freeUdpPort, dir = Platform.defaultTempDir +/+ "breather-test-stems-%".format(port);
		var render = BreatherRender("One breath first, then another one_ and a third to end the take.", dir, BreathParams(\lengthUtterance, 6), port);
		var why, sf, data, lung, speech, rate = BreatherRender.sampleRate, threshold;
		render.stems = true;
		why = render.run;
		this.assert(why.isNil, "the render worked (%)".format(why));
		if(why.notNil) { ^this };
		sf = SoundFile.openRead(render.stemsPath);
		this.assertEquals(sf.numChannels, 4, "the stems hold the sound, the lung and the speech");
		data = FloatArray.newClear(sf.numFrames * sf.numChannels);
		sf.readData(data);
		sf.close;
		lung = data[2, 6 ..];
		speech = data[3, 7 ..];
		threshold = 0.01 * BreathPlanner.speechAmp(render.params.lowLevel) * 0.999;
		this.assert(render.timeline.size >= 2, "several groups (%)".format(render.timeline.size));
		render.timeline.do { |e|
			var near = (e[\expiration] * rate).round.asInteger, window = (near - (0.05 * rate).asInteger .. near + (0.3 * rate).asInteger);
			var fall = window.detect { |i| lung[i] < lung[i - 1] }, voiced = window.detect { |i| speech[i].abs >= threshold };
			this.assert(fall.notNil and: { voiced.notNil }, "group %: the lung falls and speech starts".format(e[\index]));
			if(fall.notNil and: { voiced.notNil }) {
				"render sync: group %: fall at %, first voiced sample at %".format(e[\index], fall, voiced).postln;
				this.assertEquals(voiced div: BreatherRender.blockSize, fall div: BreatherRender.blockSize,
					"group %: the first voiced sample is in the block where the lung starts to fall".format(e[\index]));
				this.assert((fall - near).abs <= BreatherRender.blockSize, "group %: where the timeline says".format(e[\index]));
			};
		};
		BreatherSidecar.forPort(port).free;
		("rm -rf" + dir.shellQuote).unixCmd(postOutput: false);
	}
}
