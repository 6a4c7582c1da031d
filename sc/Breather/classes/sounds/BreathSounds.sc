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
or one longer than `maxSeconds` is an Error that says which; nothing is half loaded.
*/
BreathSounds {
	// Every take is normalised to this RMS (dBFS); the breath level is calibrated for it.
	classvar <referenceRms = -20;
	// A breath take is seconds long; past this it is a mistake (a whole session?).
	classvar <maxSeconds = 60;
	// A take quieter than this (dBFS RMS) is silence, not a breath: no gain would make it one.
	classvar <silence = -90;
	classvar <kinds = #[\nose, \mouth], default;
	var <folder, takes;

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

	init { |argFolder|
		var files, found;
		if(argFolder.isKindOf(String).not or: { argFolder.isEmpty }) {
			Error("BreathSounds: give a folder path, not %".format(argFolder.asCompileString)).throw
		};
		folder = argFolder.standardizePath;
		if(File.type(folder) != \directory) { Error("BreathSounds: % is not a folder".format(folder.quote)).throw };
		files = PathName(folder).files.sort { |a, b| a.fileName < b.fileName };
		takes = IdentityDictionary.new;
		kinds.do { |kind|
			takes[kind] = files.select { |file| file.fileName.toLower.beginsWith(kind.asString) }
				.collect { |file| this.prTake(file.fullPath) }
		};
		if(kinds.every { |kind| takes[kind].isEmpty }) {
			Error("BreathSounds: % has no file named nose* or mouth*".format(folder.quote)).throw
		};
		kinds.do { |kind|
			if(takes[kind].isEmpty) {
				var other = kinds.detect { |k| k != kind };
				"BreathSounds: % has no % takes; its % takes serve for both".format(folder.quote, kind, other).warn;
				takes[kind] = takes[other];
			}
		};
	}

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
		^(path: path, frames: file.numFrames, sampleRate: file.sampleRate, gain: referenceRms.dbamp / rms)
	}

	// The RMS of the first channel, read in pieces.
	prRms { |file|
		var chunk = 65536 * file.numChannels, data = FloatArray.newClear(chunk), sum = 0, count = 0;
		while {
			file.readData(data);
			data.size > 0
		} {
			forBy(0, data.size - 1, file.numChannels) { |i| sum = sum + data[i].squared };
			count = count + (data.size div: file.numChannels);
			data = FloatArray.newClear(chunk);
		};
		^(sum / count.max(1)).sqrt
	}
}
