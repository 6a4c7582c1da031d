/*
BreathParams: Equation 1 of the paper for several parameter sets, pins, specs, bad input.
*/
TestBreathParams : UnitTest {

	test_defaultsGiveTheEquation {
		var low = BreathParams.new.lowLevel;
		this.assertFloatEquals(low[\amplitudeSoundNose], 0.3 * 0.5, "nose = MouthVsNose * amplitude");
		this.assertFloatEquals(low[\amplitudeSoundMouth], 0.7 * 0.5, "mouth = (1 - MouthVsNose) * amplitude");
		this.assertFloatEquals(low[\amplitudeNostrilFlare], 0.3 * 0.6, "flare = MouthVsNose * opening");
		this.assertFloatEquals(low[\amplitudeMouthOpen], 0.7 * 0.6, "mouth open = (1 - MouthVsNose) * opening");
		this.assertFloatEquals(low[\volumeAbdomen], 0.5 * 60 / 100, "abdomen = T * capacity / 100");
		this.assertFloatEquals(low[\volumeThorax], 0.5 * 60 / 100, "thorax = (1 - T) * capacity / 100");
		this.assertFloatEquals(low[\lengthUtterance], (60 / 1).sqrt * 1.8, "utterance = sqrt(capacity / loudness) * norm");
		this.assertFloatEquals(low[\lengthInspiration], 0.6, "inspiration = capacity / 100");
		this.assertFloatEquals(low[\urgencyLimit], (60 / 1).sqrt * 1.8 * 2, "urgency = 2 * utterance");
	}

	test_otherParameterSetsGiveTheEquation {
		[
			[\thoraxVsAbdomen, 0.8, \mouthVsNose, 1.0, \capacityLung, 150, \amplitudeBreathingSound, 0.2,
				\openingInspirationChannels, 1.0, \speakingLoudness, 2.0, \normSyllables, 2.5],
			[\thoraxVsAbdomen, 0.0, \mouthVsNose, 0.0, \capacityLung, 25, \amplitudeBreathingSound, 1.0,
				\openingInspirationChannels, 0.1, \speakingLoudness, 0.5, \normSyllables, 1.0],
			[\thoraxVsAbdomen, 0.25, \mouthVsNose, 0.6, \capacityLung, 100, \amplitudeBreathingSound, 0.7,
				\openingInspirationChannels, 0.4, \speakingLoudness, 4, \normSyllables, 3.2]
		].do { |pairs|
			var e = ().putPairs(pairs), low = BreathParams(*pairs).lowLevel;
			var utterance = (e[\capacityLung] / e[\speakingLoudness]).sqrt * e[\normSyllables];
			this.assertArrayFloatEquals(
				[low[\amplitudeSoundNose], low[\amplitudeSoundMouth], low[\amplitudeNostrilFlare],
					low[\amplitudeMouthOpen], low[\volumeAbdomen], low[\volumeThorax],
					low[\lengthUtterance], low[\lengthInspiration], low[\urgencyLimit]],
				[e[\mouthVsNose] * e[\amplitudeBreathingSound], (1 - e[\mouthVsNose]) * e[\amplitudeBreathingSound],
					e[\mouthVsNose] * e[\openingInspirationChannels], (1 - e[\mouthVsNose]) * e[\openingInspirationChannels],
					e[\thoraxVsAbdomen] * e[\capacityLung] / 100, (1 - e[\thoraxVsAbdomen]) * e[\capacityLung] / 100,
					utterance, e[\capacityLung] / 100, utterance * 2],
				"Equation 1 for %".format(pairs));
		};
	}

	test_lowLevelValuesCanBePinned {
		var p = BreathParams(\capacityLung, 100);
		p.set(\lengthInspiration, 0.9, \volumeThorax, 0.05);
		this.assertFloatEquals(p.lowLevel[\lengthInspiration], 0.9, "a pinned inspiration stays");
		this.assertFloatEquals(p.lowLevel[\volumeThorax], 0.05, "a pinned thorax stays");
		this.assert(p.isPinned(\volumeThorax), "it says it is pinned");
		p.set(\capacityLung, 150);
		this.assertFloatEquals(p.lowLevel[\lengthInspiration], 0.9, "changing the capacity does not move a pin");
		this.assertFloatEquals(p.lowLevel[\volumeAbdomen], 0.75, "what is not pinned follows the equation");
		p.pin(\lengthUtterance, 20);
		this.assertFloatEquals(p.lowLevel[\urgencyLimit], 40, "the urgency limit follows a pinned utterance");
		p.unpin(\lengthInspiration, \volumeThorax, \lengthUtterance);
		this.assertFloatEquals(p.lowLevel[\lengthInspiration], 1.5, "unpinned, it follows the equation again");
		this.assertException({ p.pin(\capacityLung, 3) }, Error, "only low-level parameters are pinned");
	}

	test_everyParameterHasASpec {
		BreathParams.keys.do { |key|
			this.assert(BreathParams.specs[key].isKindOf(ControlSpec), "% has a ControlSpec".format(key));
		};
		this.assertEquals(BreathParams.keys.size, 20, "nine abstract, nine low-level, two for quiet breathing");
	}

	test_outOfRangeValuesAreClipped {
		var p = BreathParams.new;
		p.set(\capacityLung, 1000, \mouthVsNose, -3);
		this.assertEquals(p[\capacityLung], 200, "clipped to the top of its spec");
		this.assertEquals(p[\mouthVsNose], 0, "clipped to the bottom of its spec");
	}

	test_badInputChangesNothing {
		var p = BreathParams.new;
		this.assertException({ p.set(\capacityLung, 80, \noSuchThing, 1) }, Error, "an unknown name is refused");
		this.assertEquals(p[\capacityLung], 60, "and the good pair before it was not applied");
		this.assertException({ p.set(\capacityLung) }, Error, "an odd number of arguments is refused");
		this.assertException({ p.set(\capacityLung, "loud") }, Error, "a string is no value");
		this.assertException({ p.set(\capacityLung, nil) }, Error, "nil is no value");
		this.assertException({ p.set(\capacityLung, inf) }, Error, "inf is no value");
		this.assertException({ p.set(42, 1) }, Error, "a number is no name");
		this.assertEquals(p[\capacityLung], 60, "nothing changed");
	}
}
