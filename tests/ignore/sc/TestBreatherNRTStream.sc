/*
BreatherNRTStream against scsynth -N itself: a Score streamed in pieces, out of order, renders
the same samples as the whole Score through Score.recordNRT; a Score finished before scsynth is
up, and one with a process started meanwhile, still end; a scsynth that cannot render says so.
And BreatherFrameFiles' chunks, and BreatherSpeechBuffers' ring.
*/
TestBreatherNRTStream : UnitTest {
	var dir;

	setUp { dir = Platform.defaultTempDir +/+ "breather-test-nrt-%".format(UniqueID.next) }

	tearDown { File.deleteAll(dir) }

	// A sine's entries, with a buffer read and freed as a group's speech is.
	entries {
		var def = SynthDef(\breatherTestSine, { |freq = 440, out = 0| Out.ar(out, SinOsc.ar(freq, 0, 0.1) ! 2) });
		^[[0.0, [\d_recv, def.asBytes]]]
			++ 12.collect { |i| [0.1 + (0.15 * i), [\s_new, \breatherTestSine, 1000 + i, 0, 0, \freq, 200 + (50 * i)]] }
			++ 12.collect { |i| [0.2 + (0.15 * i), [\n_free, 1000 + i]] }
	}

	samples { |path|
		var sf = SoundFile.openRead(path), data;
		if(sf.isNil) { ^nil };
		data = FloatArray.newClear(sf.numFrames * sf.numChannels);
		sf.readData(data);
		sf.close;
		^data
	}

	stream { |name, format = "float"|
		var nrt = BreatherRender.nrtServer(2, 0);
		^BreatherNRTStream(dir, dir +/+ name, nrt.options, 48000, format)
	}

	test_aStreamedScoreRendersTheSameAsTheWholeScore {
		var length = 2.5, cond = CondVar.new, done = false, whole, streamed, stream, why, pieces;
		var score = Score(this.entries ++ [[length, [\c_set, 0, 0]]]);
		File.mkdir(dir);
		score.recordNRT(dir +/+ "whole.osc", dir +/+ "whole.wav", nil, 48000, "WAV", "float",
			BreatherRender.nrtServer(2, 0).options, "", length, { done = true; cond.signalAll });
		cond.waitFor(30, { done });
		stream = this.stream("streamed.wav");
		this.assert(stream.start.isNil, "the stream started");
		// In pieces of time, each out of order, flushed up to the next piece as a render flushes
		// its bundles up to the next group's.
		pieces = this.entries.sort { |a, b| a[0] <= b[0] }.clump(5);
		pieces.do { |piece, i|
			stream.addAll(piece.reverse);
			stream.flushBefore(pieces[i + 1] !? { |next| next[0][0] } ? 0);
			0.05.wait;
		};
		why = stream.finish(length);
		this.assert(why.isNil, "it finished (%)".format(why));
		whole = this.samples(dir +/+ "whole.wav");
		streamed = this.samples(dir +/+ "streamed.wav");
		this.assert(whole.notNil and: { whole.size > (2 * 48000) }, "the whole Score rendered");
		this.assert(streamed == whole, "the same samples (% and % of them)".format(streamed !? _.size, whole !? _.size));
		this.assert(File.exists(stream.commandPath).not, "the FIFO is gone");
	}

	test_aShortScoreFinishedAtOnceAndAProcessStartedMeanwhileStillEnd {
		var stream = this.stream("short.wav"), started = Main.elapsedTime, why, sleeper;
		this.assert(stream.start.isNil, "the stream started");
		sleeper = "exec sleep 30".unixCmd(postOutput: false);  // would hold an inherited FIFO open
		stream.addAll(this.entries);
		why = stream.finish(2.5, 20);
		this.assert(why.isNil, "it finished (%)".format(why));
		this.assert(Main.elapsedTime - started < 10, "at once (% s), not when the process ends".format(Main.elapsedTime - started));
		this.assert(BreatherRender.frames(dir +/+ "short.wav") >= (2.4 * 48000), "the whole sound");
		("kill" + sleeper).systemCmd;
	}

	test_aScsynthThatCannotRenderSaysSo {
		var stream = this.stream("bad.wav", "no-such-format"), why, started = Main.elapsedTime;
		why = stream.start;
		if(why.isNil) {
			stream.addAll(this.entries);
			why = stream.finish(2.5, 10) ?? { BreatherRender.checkWhole([(dir +/+ "bad.wav") -> 1000]) };
		};
		this.assert(why.notNil, "a message: %".format(why));
		this.assert(Main.elapsedTime - started < 12, "and no wait for good");
		stream.abort;
	}

	test_frameFilesTakeTurnsAMinuteAFile {
		var nrt = BreatherRender.nrtServer(2, 0), frames = BreatherFrameFiles(nrt, dir +/+ "frames", 60), bundles;
		this.assertEquals(frames.chunkFrames, 3600, "a minute of frames a chunk");
		this.assertEquals(frames.bundlesBefore(59.9), [], "nothing is full before a minute");
		bundles = frames.bundlesBefore(130);
		this.assertEquals(bundles.collect(_[0]), [60, 120], "the first two chunks, at their ends");
		this.assertEquals(bundles.collect { |b| b[1][1] }, [frames.buffers[0].bufnum, frames.buffers[1].bufnum], "in turn");
		bundles = frames.finalBundles(150, 149.99);
		this.assertEquals(bundles.size, 1, "then only the last, partly full");
		this.assertEquals(bundles[0][1][2], frames.path(2), "into the third file");
		this.assertEquals(frames.expected.collect(_.key), (0..2).collect { |k| frames.path(k) }, "three files to check");
		this.assert(File.exists(dir +/+ "frames"), "the folder is made");
	}

	test_speechBuffersTakeTurnsAndRefuseOneStillHeld {
		var nrt = BreatherRender.nrtServer(2, 0), ring = BreatherSpeechBuffers(nrt, 2), a, b, c;
		a = ring.take(0, 2);
		b = ring.take(1, 3);
		c = ring.take(2, 4);
		this.assertEquals(c.bufnum, a.bufnum, "the first is taken again once it is freed");
		this.assert(a.bufnum != b.bufnum, "two buffers");
		this.assertException({ ring.take(2.5, 5) }, Error, "the second is still held at 2.5 s");
	}
}
