/*
BreathSounds without a server: the default set, a folder of the user's own recordings at
other sample rates and levels (normalised by the gains), one kind serving both, and folders
that will not do.
*/
TestBreathSounds : UnitTest {
	var folder;

	setUp {
		folder = Platform.defaultTempDir +/+ "breather-sounds-%-%".format(thisProcess.pid, UniqueID.next);
		File.mkdir(folder);
	}

	tearDown { ("rm -rf" + folder.shellQuote).unixCmdGetStdOut }

	// A take of noise at `rate`, `channels` channels, RMS `db` dBFS in its first channel.
	writeTake { |name, rate, db, channels = 1, seconds = 2|
		var file = SoundFile.new.headerFormat_("WAV").sampleFormat_("float").numChannels_(channels).sampleRate_(rate);
		var frames = (rate * seconds).asInteger, amp = db.dbamp * 3.sqrt;  // uniform noise of RMS amp / sqrt(3)
		file.openWrite(folder +/+ name);
		file.writeData(FloatArray.fill(frames * channels, { amp.rand2 }));
		file.close;
	}

	test_theDefaultSetHasEightTakesOfEachKindAtTheReferenceLoudness {
		var sounds = BreathSounds.default;
		this.assertEquals(sounds.nose.size, 8, "eight nose takes");
		this.assertEquals(sounds.mouth.size, 8, "eight mouth takes");
		(sounds.nose ++ sounds.mouth).do { |take|
			// The takes are made at the reference RMS (sounds/make_breath_sounds.py): gains near 1.
			this.assertFloatEquals(take[\gain].ampdb, 0, "% needs no gain".format(take[\path].basename), 0.2);
			this.assert(take[\frames] / take[\sampleRate] >= 1.5, "% is long enough for a breath".format(take[\path].basename));
		};
	}

	test_ownRecordingsAreBroughtToOneLoudness {
		var sounds, loudness;
		this.writeTake("nose-quiet.wav", 22050, -40);
		this.writeTake("NOSE-loud.wav", 96000, -6, 2);
		this.writeTake("mouth.wav", 44100, -25);
		File.use(folder +/+ "readme.txt", "w", { |f| f.write("not a take") });
		sounds = BreathSounds(folder);
		this.assertEquals([sounds.nose.size, sounds.mouth.size], [2, 1], "names say the kind, in any case; others are ignored");
		this.assertEquals(sounds.nose.collect { |t| t[\sampleRate] }.asSet, Set[22050, 96000], "any sample rate");
		loudness = (sounds.nose ++ sounds.mouth).collect { |t|
			var db = if(t[\path].contains("quiet")) { -40 } { if(t[\path].contains("loud")) { -6 } { -25 } };
			db + t[\gain].ampdb
		};
		loudness.do { |db| this.assertFloatEquals(db, BreathSounds.referenceRms, "each take at the reference RMS after its gain", 0.3) };
	}

	test_oneKindServesForBoth {
		var sounds;
		this.writeTake("mouth-1.wav", 48000, -20);
		sounds = BreathSounds(folder);
		this.assertEquals(sounds.nose, sounds.mouth, "the mouth takes serve for the nose");
	}

	test_foldersThatWillNotDoAreRefused {
		this.assertException({ BreathSounds(folder +/+ "nowhere") }, Error, "a missing folder");
		this.assertException({ BreathSounds(folder) }, Error, "a folder with no takes");
		this.assertException({ BreathSounds(42) }, Error, "a number is not a folder");
		File.use(folder +/+ "nose.wav", "w", { |f| f.write("not sound") });
		this.assertException({ BreathSounds(folder) }, Error, "a file that is not sound");
		File.delete(folder +/+ "nose.wav");
		this.writeTake("nose.wav", 48000, -300);
		this.assertException({ BreathSounds(folder) }, Error, "a silent take");
	}

	// A take shorter than the longest breaths loops: it is loaded, with a warning (issue 24 item 12).
	test_aShortTakeIsLoadedWithAWarning {
		var sounds;
		this.writeTake("nose-short.wav", 48000, -20, 1, 0.05);
		this.writeTake("mouth.wav", 48000, -20, 1, 2);
		sounds = BreathSounds(folder);
		this.assertEquals(sounds.nose.size, 1, "the short take is loaded");
		this.assertEquals(sounds.warnings.size, 1, "with one warning: %".format(sounds.warnings));
		this.assert(sounds.warnings.first.contains("nose-short.wav") and: { sounds.warnings.first.contains(BreathSounds.shortSeconds.asString) },
			"that names the take and the length it falls short of: %".format(sounds.warnings.first));
	}

	// Breather.loadBreathSounds measures a folder in the background: a clock running meanwhile
	// is never held up for more than a small share of the load (issue 24 item 12: 300 takes
	// held the interpreter 3.2 s while a character played).
	test_loadingAFolderKeepsTheClocksRunning {
		var cond = CondVar.new, loaded, why, ticks = List.new, ticker, started, took, longest;
		40.do { |i| this.writeTake("nose-%.wav".format(i), 48000, -20, 1, 2) };
		ticker = Routine { loop { ticks.add(Main.elapsedTime); 0.01.wait } }.play(SystemClock);
		0.05.wait;
		started = Main.elapsedTime;
		Breather.loadBreathSounds(folder, { |s, w| loaded = s; why = w; cond.signalAll });
		cond.waitFor(60, { loaded.notNil or: { why.notNil } });
		took = Main.elapsedTime - started;
		ticker.stop;
		this.assert(loaded.notNil, "the folder loaded (%)".format(why));
		this.assertEquals(Breather.breathSounds, loaded, "and is the shared set");
		longest = ticks.select { |t| t >= started }.differentiate.drop(1).maxItem ? took;
		"loadBreathSounds: % takes in % s, the clock held up at most % s".format(loaded !? { loaded.nose.size }, took.round(0.001), longest.round(0.001)).postln;
		this.assert(took > 0.2, "the load takes a while (% s)".format(took.round(0.001)));
		this.assert(longest < (took / 4), "the clock kept running: held up at most % s of % s".format(longest.round(0.001), took.round(0.001)));
		this.assertException({ Breather.loadBreathSounds(folder +/+ "nowhere") }, Error, "a missing folder throws at once");
		Breather.loadBreathSounds(nil);
		this.assertEquals(Breather.breathSounds, BreathSounds.default, "nil brings the default set back");
	}
}
