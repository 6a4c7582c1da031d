/*
BreatherFrameFiles: the frames of an offline render (a character's seven control values at
each frame time), written by the NRT server a chunk at a time into a folder of WAVs.

The `\breatherFrames` synth writes each frame into one of two buffers, `chunkSeconds` of
frames each, taking turns; at the end of each chunk the full buffer is written to the next
file of the folder (0000.wav, 0001.wav, ...) and zeroed for the chunk after the next. So the
server holds two chunks whatever the length of the take, and the length need not be known
when the render begins: a streamed Score (BreatherNRTStream) asks for the chunks' messages as
its time goes on (`bundlesBefore`), and for the last chunk's at the end (`finalBundles`).
Each file is one float channel: the values of frame after frame, interleaved (`values`,
BreatherMirror.valueNames, a frame), which `breather.offline.takefiles.FramesFile` reads back.
*/
BreatherFrameFiles {
	// A minute of frames a chunk: about 100 kB a buffer at 60 frames a second.
	classvar <chunkSeconds = 60;
	var <dir, <rate, <values, <chunkFrames, <buffers, written = 0;

	*new { |nrt, dir, rate| ^super.newCopyArgs(dir, rate, BreatherMirror.valueNames.size).prInit(nrt) }

	prInit { |nrt|
		chunkFrames = (chunkSeconds * rate).round.asInteger.max(1);
		File.mkdir(dir);
		buffers = 2.collect { Buffer(nrt, chunkFrames * values, 1) };
	}

	// The messages at time 0: the two buffers.
	setupMessages { ^buffers.collect(_.allocMsg) }

	// The `\breatherFrames` synth's arguments besides its input.
	synthArgs { ^[\bufA, buffers[0].bufnum, \bufB, buffers[1].bufnum, \chunk, chunkFrames, \rate, rate] }

	path { |chunk| ^dir +/+ chunk.asStringToBase(10, 4) ++ ".wav" }

	// When chunk `chunk` is full.
	endOf { |chunk| ^(chunk + 1) * chunkFrames / rate }

	// The bundles of the chunks that are full before `time`, not given before: write each to
	// its file and zero its buffer for the chunk after the next.
	bundlesBefore { |time|
		var bundles = [];
		while { this.endOf(written) < time } {
			var buf = buffers[written % 2];
			bundles = bundles.add([this.endOf(written), buf.writeMsg(this.path(written), "wav", "float"), buf.zeroMsg]);
			written = written + 1;
		};
		^bundles
	}

	// The bundles of a take `length` s long that writes its last bundle at `at`: every chunk
	// left, the last one written at `at` (it holds zeros after the take's last frame).
	finalBundles { |length, at|
		var bundles = this.bundlesBefore(at);
		^bundles.add([at, buffers[written % 2].writeMsg(this.path(written), "wav", "float")])
	}

	// After `finalBundles`: path -> samples for each file, to check that all are whole.
	expected { ^(0 .. written).collect { |chunk| this.path(chunk) -> (chunkFrames * values) } }
}
