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
	classvar running;  // the streams whose scsynth runs: stopped if sclang quits first
	classvar <>openLimit = 10;  // seconds scsynth may take to start
	var <dir, <soundPath, <options, <sampleRate, <sampleFormat;
	var pending, file, fifo = false, pid, exitCode, cond;

	*initClass {
		running = IdentitySet.new;
		Class.initClassTree(ShutDown);
		ShutDown.add { running.copy.do(_.prKill) };
	}

	*new { |dir, soundPath, options, sampleRate, sampleFormat|
		^super.newCopyArgs(dir, soundPath, options, sampleRate, sampleFormat).prInit
	}

	prInit { pending = List.new; cond = CondVar.new }

	commandPath { ^dir +/+ "score.osc" }

	// Start scsynth on a FIFO (where there is mkfifo; else open a file for the bundles). scsynth
	// loads its plugins meanwhile: the FIFO is opened with the first bundles written.
	start {
		File.mkdir(dir);
		File.delete(this.commandPath);
		fifo = thisProcess.platform.name != \windows
			and: { ("mkfifo" + this.commandPath.shellQuote + "2>/dev/null").systemCmd == 0 };
		if(fifo.not) { ^this.prOpen };
		File.delete(soundPath);
		this.prLaunch;
		^nil
	}

	// Open the command file; on a FIFO, from a Routine, once scsynth is there (`openLimit` s at
	// most). Returns nil, or what went wrong.
	prOpen {
		var deadline = Main.elapsedTime + openLimit;
		if(fifo) {
			// A FIFO's writer waits in its open until the reader opens it, and the data of a FIFO
			// that both have closed is lost. scsynth opens the sound file (which writes its header),
			// then its command file: only once the header is there does this open (for an instant)
			// without waiting for good on a scsynth that failed before. (A sound file it could not
			// open may be there, empty.)
			while { this.prHeaderWritten.not and: { exitCode.isNil } and: { Main.elapsedTime < deadline } } {
				BreatherSync.poll.wait
			};
			if(this.prHeaderWritten.not) {
				^if(exitCode.notNil) { "scsynth quit before it rendered (status %)".format(exitCode) } {
					"scsynth did not start within % s".format(openLimit) }
			};
		};
		// "e": close-on-exec. scsynth ends at the FIFO's end, when every writer has closed it, and
		// a process sclang starts meanwhile (a sidecar) would hold it open for its whole life.
		file = File(this.commandPath, if(fifo) { "we" } { "w" });
		^if(file.isOpen.not) { file = nil; "cannot write %".format(this.commandPath) }
	}

	add { |bundle| pending.add(bundle) }

	addAll { |bundles| pending.addAll(bundles) }

	// From a Routine: write the bundles earlier than `time`, in time order. Returns nil, or what
	// went wrong.
	flushBefore { |time|
		var due = pending.select { |b| b[0] < time };
		if(due.isEmpty) { ^nil };
		pending = pending.reject { |b| b[0] < time };
		^this.prWrite(due)
	}

	// From a Routine: write the rest and the end of a Score `length` s long, and wait for scsynth
	// (`limit` s at most). Returns nil, or what went wrong.
	finish { |length, limit = 3600|
		var last = length - (2 / sampleRate), why;
		pending.do { |b| if(b[0] > last) { b[0] = last } };
		why = this.prWrite(pending ++ [[length, [\c_set, 0, 0]], [length, [0]]]);
		pending = List.new;
		if(why.notNil) { ^why };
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
			if(file.isNil) { this.prKill };
			cond.waitFor(10, { exitCode.notNil });
		};
		File.delete(this.commandPath);
	}

	prWrite { |bundles|
		if(exitCode.notNil) { ^nil };  // scsynth has gone (`finish` and the files say so): nothing reads them
		if(file.isNil) { this.prOpen !? { |why| ^why } };
		bundles.asArray.sort { |a, b| a[0] <= b[0] }.do { |b|
			var raw = b.asRawOSC;
			file.write(raw.size).write(raw)
		};
		file.flush;
		^nil
	}

	prHeaderWritten { ^File.exists(soundPath) and: { File.fileSize(soundPath) > 0 } }

	// An NRT scsynth that is given up on has nothing to finish: SIGKILL.
	prKill { if(exitCode.isNil and: { pid.notNil }) { thisProcess.platform.killProcessByID(pid) } }

	prLaunch {
		// Score.program execs scsynth ("exec scsynth"): the pid is scsynth's.
		pid = (Score.program + "-N" + this.commandPath.quote + "_" + soundPath.quote + sampleRate + "WAV" + sampleFormat
			++ options.asOptionsString).unixCmd({ |code| exitCode = code; running.remove(this); cond.signalAll });
		running.add(this);
	}
}
