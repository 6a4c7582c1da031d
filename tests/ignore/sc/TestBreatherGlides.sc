/*
BreatherGlides and BreatherSettings alone, without a server or a character: how a glide
blends, ends and steps, and what the settings accept.
*/
TestBreatherGlides : UnitTest {

	test_aGlideBlendsByItsSpecAndEnds {
		var glides = BreatherGlides.new, low, t = 100;
		glides.glide([\speakingLoudness, \amplitudeNeckMotion], (speakingLoudness: 0.5, amplitudeNeckMotion: 0.2), 2, t);
		low = glides.apply((speakingLoudness: 2.0, amplitudeNeckMotion: 1.0), t + 1);
		// speakingLoudness has an exponential spec: halfway by ratio is the geometric mean.
		this.assertFloatEquals(low[\speakingLoudness], (0.5 * 2.0).sqrt, "an exponential parameter glides by ratios");
		this.assertFloatEquals(low[\amplitudeNeckMotion], 0.6, "a linear one linearly");
		low = glides.apply((speakingLoudness: 2.0, amplitudeNeckMotion: 1.0), t + 3);
		this.assertEquals(low[\speakingLoudness], 2.0, "past its end a glide is at its target");
		glides.end([\speakingLoudness]);
		low = glides.apply((speakingLoudness: 2.0, amplitudeNeckMotion: 1.0), t + 1);
		this.assertEquals(low[\speakingLoudness], 2.0, "a value set ends its glide");
		this.assert(low[\amplitudeNeckMotion] < 1.0, "and only its own");
		glides.clear;
		this.assert(glides.gliding.not, "clear ends them all");
	}

	test_amplitudeBreathingSoundGlidesBothSounds {
		this.assertEquals(BreatherGlides.keysOf(\amplitudeBreathingSound), [\amplitudeSoundNose, \amplitudeSoundMouth],
			"the nose's and the mouth's");
		this.assertException({ BreatherGlides.keysOf(\capacityLung) }, Error, "a parameter that does not glide is refused");
		this.assertException({ BreatherGlides.keysOf(3) }, Error, "so is a name that is no name");
		this.assertException({ BreatherGlides.checkSeconds("glide", inf) }, Error, "seconds are finite");
		this.assertException({ BreatherGlides.checkSeconds("glide", -1) }, Error, "and not below 0");
	}

	test_aGlideStepsInLogicalTimeUntilItEnds {
		var steps = List.new, cond = CondVar.new, glides, start = Main.elapsedTime;
		glides = BreatherGlides({ |t| steps.add(t); cond.signalAll });
		glides.glide([\speakingLoudness], (speakingLoudness: 1), BreathPlanner.glideStep * 3.5, start);
		cond.waitFor(2, { glides.gliding.not });
		this.assert(glides.gliding.not, "the glide ended by itself");
		this.assertEquals(steps.size, 5, "a step at the start and every glideStep to past the end");
		steps.doAdjacentPairs { |a, b| this.assertFloatEquals(b - a, BreathPlanner.glideStep, "steps a glideStep apart") };
	}

	test_settingsAreCheckedWhenSet {
		var settings = BreatherSettings(7), low;
		this.assertEquals(settings.seed, 7, "the seed given");
		this.assertEquals(settings.style, BreatherProtocol.defaultStyle, "the default style");
		this.assertException({ settings.voice = "en; rm -rf" }, Error, "a voice is a plain id");
		this.assertEquals(settings.voice, BreatherProtocol.voiceFor("", ""), "and stays as it was: the default");
		settings.lang = "de";
		this.assertEquals(settings.voice, "de", "espeak-ng's voice of the language in another");
		settings.lang = "";
		settings.voice = BreatherProtocol.neuralVoice;
		this.assertEquals(settings.voice, "piper:en_US-joe-medium", "the neural voice is taken");
		settings.voice = "en-gb";
		this.assertEquals(settings.voice, "en-gb", "a voice asked for is the one");
		settings.voice = "piper:/voices/my voice.onnx".replace(" ", "_");
		this.assert(settings.voice.beginsWith("piper:/"), "a Piper voice may be named by its file");
		settings.voice = "";
		this.assertEquals(settings.voice, BreatherProtocol.voiceFor("", ""), "\"\" is the default again");
		this.assertException({ settings.style = \shouting }, Error, "an unknown style is refused");
		this.assertException({ settings.seed = -1 }, Error, "so is a seed out of range");
		this.assertException({ settings.markers = "xyz" }, Error, "and unknown markers");
		settings.style = \paper;
		low = settings.lowLevel(BreathParams.new);
		this.assertEquals([low[\style], low[\seed]], [\paper, 7], "the planner's parameters carry style and seed");
		this.assertEquals(settings.groupRequestArgs("t", 0, low).keep(-2), ["paper", 7], "and so does the request");
	}
}
