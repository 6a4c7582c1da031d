/*
BreatherNRTStream: an NRT render (scsynth -N) whose Score may still be growing while it renders.

scsynth reads its command file one bundle at a time: it renders up to a bundle's time, performs
it, and only then reads the next. So when that file is a FIFO, scsynth waits for each bundle
not yet written and never renders past it, and the sound is the same, sample for sample, as
from the whole Score written first. An offline render thus renders the sound of its first
groups while the sidecar still speaks the later ones.

Bundles (`[time, message, ...]`) may be added in any order; `flushBefore(t)` writes, in time
order (bundles of one time in the order they were added, as Score.sort keeps them), those
earlier than `t`, once the caller knows that nothing earlier will come. `finish(length)` writes
the rest and the Score's end, moving any bundle later than the end to just before it (they
free what the take used), and waits for scsynth. Where there is no mkfifo (Windows) the
bundles go into a file and scsynth starts at `finish`, as with Score.recordNRT.
*/
BreatherNRTStream {
	var <dir, <soundPath, <options, <sampleRate, <sampleFormat;
	var pending, file, fifo = false, pid, exitCode, cond;

	*new { |dir, soundPath, options, sampleRate, sampleFormat|
		^super.newCopyArgs(dir, soundPath, options, sampleRate, sampleFormat).prInit
	}

	prInit { pending = List.new; cond = CondVar.new }

	commandPath { ^dir +/+ "score.osc" }

	// From a Routine: start scsynth on a FIFO (where there is mkfifo), and open the command file
	// (waiting `limit` s at most for scsynth). Returns nil, or what went wrong.
	start { |limit = 10|
		var deadline = Main.elapsedTime + limit;
		File.mkdir(dir);
		File.delete(this.commandPath);
		fifo = thisProcess.platform.name != \windows
			and: { ("mkfifo" + this.commandPath.shellQuote + "2>/dev/null").systemCmd == 0 };
		if(fifo) {
			// A FIFO's writer waits in its open until the reader opens it, and the data of a FIFO
			// that both have closed is lost. scsynth makes the sound file, then opens its command
			// file: only once the sound file is there does this open (for an instant) without
			// waiting for good on a scsynth that failed before.
			File.delete(soundPath);
			this.prLaunch;
			while { File.exists(soundPath).not and: { exitCode.isNil } and: { Main.elapsedTime < deadline } } {
				BreatherSync.poll.wait
			};
			if(File.exists(soundPath).not) {
				^if(exitCode.notNil) { "scsynth quit before it rendered (status %)".format(exitCode) } {
					"scsynth did not start within % s".format(limit) }
			};
		};
		// "e": close-on-exec. scsynth ends at the FIFO's end, when every writer has closed it, and
		// a process sclang starts meanwhile (a sidecar) would hold it open for its whole life.
		file = File(this.commandPath, if(fifo) { "we" } { "w" });
		^if(file.isOpen.not) { "cannot write %".format(this.commandPath) }
	}

	add { |bundle| pending.add(bundle) }

	addAll { |bundles| pending.addAll(bundles) }

	// Write the bundles earlier than `time`, in time order.
	flushBefore { |time|
		var due = pending.select { |b| b[0] < time };
		if(due.isEmpty) { ^this };
		pending = pending.reject { |b| b[0] < time };
		this.prWrite(due);
	}

	// From a Routine: write the rest and the end of a Score `length` s long, and wait for scsynth
	// (`limit` s at most). Returns nil, or what went wrong.
	finish { |length, limit = 3600|
		var last = length - (2 / sampleRate);
		pending.do { |b| if(b[0] > last) { b[0] = last } };
		this.prWrite(pending ++ [[length, [\c_set, 0, 0]], [length, [0]]]);
		pending = List.new;
		file.close;
		if(fifo.not) { this.prLaunch };
		cond.waitFor(limit, { exitCode.notNil });
		File.delete(this.commandPath);
		^if(exitCode.isNil) { "the NRT render did not finish within % s".format(limit) }
	}

	// Stop: scsynth reads the end of its file and ends (or, still waiting for a FIFO that was
	// never opened, is stopped).
	abort {
		if(file.notNil and: { file.isOpen }) { file.close };
		if(pid.notNil and: { exitCode.isNil }) {
			if(file.isNil) { ("kill" + pid).unixCmd(postOutput: false) };
			cond.waitFor(10, { exitCode.notNil });
		};
		File.delete(this.commandPath);
	}

	// Whether scsynth has quit.
	hasQuit { ^exitCode.notNil }

	prWrite { |bundles|
		if(exitCode.notNil) { ^this };  // scsynth has gone: nothing reads them
		bundles.asArray.sort { |a, b| a[0] <= b[0] }.do { |b|
			var raw = b.asRawOSC;
			file.write(raw.size).write(raw)
		};
		file.flush;
	}

	prLaunch {
		// Score.program execs scsynth ("exec scsynth"): the pid is scsynth's.
		pid = (Score.program + "-N" + this.commandPath.quote + "_" + soundPath.quote + sampleRate + "WAV" + sampleFormat
			++ options.asOptionsString).unixCmd({ |code| exitCode = code; cond.signalAll });
	}
}
