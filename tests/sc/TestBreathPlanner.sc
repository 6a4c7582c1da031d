/*
BreathPlanner: plans and messages, without a server.
*/
TestBreathPlanner : UnitTest {

	test_volumeFollowsTheComingSpeech {
		var low = BreathParams.new.lowLevel;
		var short = BreathPlanner.volumeLung(1, low), mean = BreathPlanner.volumeLung(3.1, low);
		var long = BreathPlanner.volumeLung(8, low);
		this.assert(short < mean and: { mean < long }, "longer speech, deeper breath");
		this.assert(mean >= 0.1 and: { mean <= 0.2 }, "a mean group takes 10-20% of vital capacity (%)".format(mean));
		this.assert(BreathPlanner.volumeLung(100, low) <= 0.4, "never beyond 40%");
		this.assert(BreathPlanner.volumeLung(3, BreathParams(\speakingLoudness, 3).lowLevel) > BreathPlanner.volumeLung(3, low),
			"louder speech starts from a higher volume");
	}

	test_groupPlanUsesTheMeasurement {
		var low = BreathParams.new.lowLevel;
		var plan = BreathPlanner.groupPlan((status: "ok", speechStart: 0.05, speechEnd: 3.05, duration: 3.4, syllables: 14), low);
		this.assertFloatEquals(plan[\lengthSpeech], 3.0, "speech lasts from the first to the last voiced sample");
		this.assertFloatEquals(plan[\lengthInspiration], 0.6, "the inspiration is the parameter's");
		this.assert(plan[\measured], "it is measured");
	}

	test_estimatedPlanUsesTheBudget {
		var low = BreathParams.new.lowLevel;
		var plan = BreathPlanner.estimatedPlan(low);
		this.assertFloatEquals(plan[\lengthSpeech], low[\lengthUtterance] * 0.215, "syllables at 0.215 s each");
		this.assert(plan[\measured].not, "it is not measured");
	}

	test_slopesAreThePapers {
		var low = BreathParams.new.lowLevel;
		var plan = BreathPlanner.groupPlan((status: "ok", speechStart: 0, speechEnd: 2, duration: 2.2), low);
		var ids = (control: 1000, group: 999, breathNode: 1001, speechNode: 1002, speechBuf: 3, noseBuf: 1, mouthBuf: 2, out: 0, speechBus: 20);
		var inMsg = BreathPlanner.inspirationMessages(plan, low, ids).first;
		var outMsg = BreathPlanner.expirationMessages(plan, ids);
		var at = { |msg, key| msg[msg.indexOf(key) + 1] };
		this.assertFloatEquals(at.(inMsg, \up), plan[\volumeLung] / 0.6, "inspiration slope volumeLung / lengthInspiration");
		this.assertFloatEquals(at.(outMsg.first, \down), plan[\volumeLung] / 2, "expiration slope volumeLung / lengthSpeech");
		this.assertEquals(outMsg.size, 2, "the expiration ramp and the speech start in one bundle");
		this.assertEquals(outMsg[1][0], \s_new, "the second message starts the speech");
	}

	test_tidalBreathingIsQuiet {
		var tidal = BreathPlanner.tidalPlan(BreathParams.new.lowLevel);
		this.assertFloatEquals(tidal[\period], 60 / 14, "14 breaths a minute");
		this.assertFloatEquals(tidal[\inspiration] / tidal[\period], 0.4, "40% of the cycle breathing in, at rest");
	}
}
