/*
BreathSounds: the recordings a character's in-breaths are played from.

A folder of sound files, each a steady stretch of in-breath noise: files whose names start
with "nose" are breaths through the nose, "mouth" through the mouth (nose-01.wav,
mouth_soft.flac...). Any format and sample rate libsndfile reads; only the first channel is
used. Each file is one take: every inspiration plays one take of each kind, chosen by the
character's seed (BreathVariation), from a point within it, shaped by the breath's
envelope, looping if the breath outlasts it. The default set is the checkout's
sounds/breaths (eight synthetic takes of each kind, made by sounds/make_breath_sounds.py).

On load every take is brought to the same loudness, `referenceRms` dBFS, by a gain measured
here from its samples, so that the breath level (BreathPlanner.breathLevel, calibrated
against the speech for this RMS) holds whatever the recordings' own levels. A folder with
only one kind serves it for both. A missing folder, a file that cannot be read, a silent one
or one longer than `maxSeconds` is an Error that says which; nothing is half loaded. A take
shorter than `shortSeconds` loops within the longest breaths: it is loaded, with a warning.

Measuring takes the interpreter about 10 ms a second of sound, 3 s for a folder of 300
takes: `read` measures in a Routine that lets the clocks and OSC in between its pieces, so a
character playing meanwhile keeps its time (Breather.loadBreathSounds uses it).
*/
BreathSounds {
	// Every take is normalised to this RMS (dBFS); the breath level is calibrated for it.
	classvar <referenceRms = -20;
	// A breath take is seconds long; past this it is a mistake (a whole session?).
	classvar <maxSeconds = 60;
	// A take quieter than this (dBFS RMS) is silence, not a breath: no gain would make it one.
	classvar <silence = -90;
	// A take at least this long (seconds) plays the longest breaths without looping (the help's
	// "about 1.5 s"); a shorter one is loaded with a warning.
	classvar <shortSeconds = 1.5;
	classvar <kinds = #[\nose, \mouth], default;
	var <folder, takes, files, yielding = false, <warnings;

	// The checkout's own sounds/breaths, loaded once.
	*default { ^default ?? { default = this.new(Breather.rootDir +/+ "sounds" +/+ "breaths") } }

	*new { |folder| ^super.new.init(folder) }

	// A BreathSounds from what a user gives: one, or a folder path.
	*from { |sounds|
		^case
		{ sounds.isKindOf(BreathSounds) } { sounds }
		{ sounds.isKindOf(String) } { this.new(sounds) }
		{ Error("BreathSounds: give a folder path or a BreathSounds, not %".format(sounds.asCompileString)).throw }
	}

	// A BreathSounds of `folder`, measured without holding up the interpreter (from a Routine
	// that yields between pieces of the files); then `action` gets it, or nil and what was
	// wrong (also posted). A folder that will not do throws at once.
	*read { |folder, action|
		var sounds = super.new.prFind(folder);
		Routine {
			var why;
			try { sounds.prMeasure(true) } { |error| why = error.errorString };
			why !? { why.postln };
			if(why.isNil) { action.value(sounds) } { action.value(nil, why) };
		}.play(SystemClock);
		^nil
	}

	init { |argFolder| this.prFind(argFolder).prMeasure(false) }

	prFind { |argFolder|
		if(argFolder.isKindOf(String).not or: { argFolder.isEmpty }) {
			Error("BreathSounds: give a folder path, not %".format(argFolder.asCompileString)).throw
		};
		folder = argFolder.standardizePath;
		if(File.type(folder) != \directory) { Error("BreathSounds: % is not a folder".format(folder.quote)).throw };
		files = PathName(folder).files.sort { |a, b| a.fileName < b.fileName };
		files = kinds.collect { |kind| kind -> files.select { |file| file.fileName.toLower.beginsWith(kind.asString) } }.asEvent;
		if(kinds.every { |kind| files[kind].isEmpty }) {
			Error("BreathSounds: % has no file named nose* or mouth*".format(folder.quote)).throw
		};
	}

	// `yield`: from a Routine, give the clocks their turn after each piece of a file.
	prMeasure { |yield|
		var measured = IdentityDictionary.new;
		yielding = yield;
		warnings = List.new;
		kinds.do { |kind| measured[kind] = files[kind].collect { |file| this.prTake(file.fullPath) } };
		kinds.do { |kind|
			if(measured[kind].isEmpty) {
				var other = kinds.detect { |k| k != kind };
				this.prWarn("BreathSounds: % has no % takes; its % takes serve for both".format(folder.quote, kind, other));
				measured[kind] = measured[other];
			}
		};
		takes = measured;
	}

	prWarn { |text| warnings.add(text); text.warn }

	nose { ^takes[\nose] }

	mouth { ^takes[\mouth] }

	printOn { |stream| stream << "BreathSounds(" << folder.quote << ", " << this.nose.size << " nose, " << this.mouth.size << " mouth)" }

	// One take: its path, frames, sample rate and the gain that brings it to referenceRms.
	prTake { |path|
		var file = SoundFile.openRead(path), rms;
		if(file.isNil) { Error("BreathSounds: cannot read % as a sound file".format(path.quote)).throw };
		protect {
			if(file.numFrames == 0) { Error("BreathSounds: % holds no sound".format(path.quote)).throw };
			if(file.duration > maxSeconds) {
				Error("BreathSounds: % lasts % s; a take is a breath, at most % s".format(path.quote, file.duration.round(0.1), maxSeconds)).throw
			};
			rms = this.prRms(file);
		} { file.close };
		if(rms.ampdb < silence) { Error("BreathSounds: % is silent".format(path.quote)).throw };
		if(file.duration < shortSeconds) {
			this.prWarn("BreathSounds: % lasts % s, less than the longest breaths (% s): it loops within them"
				.format(path.quote, file.duration.round(0.01), shortSeconds));
		};
		^(path: path, frames: file.numFrames, sampleRate: file.sampleRate, gain: referenceRms.dbamp / rms)
	}

	// The RMS of the first channel, read in pieces.
	prRms { |file|
		var chunk = 16384 * file.numChannels, data = FloatArray.newClear(chunk), sum = 0, count = 0;
		while {
			file.readData(data);
			data.size > 0
		} {
			forBy(0, data.size - 1, file.numChannels) { |i| sum = sum + data[i].squared };
			count = count + (data.size div: file.numChannels);
			data = FloatArray.newClear(chunk);
			if(yielding) { (Main.elapsedTime - thisThread.seconds).max(0).wait };  // after what is due by now
		};
		^(sum / count.max(1)).sqrt
	}
}
