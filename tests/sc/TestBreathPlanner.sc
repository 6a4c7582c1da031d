/*
BreathPlanner's behaviour, without a server: the timeline both players follow, the lung
trajectories its messages ask for, and requests the sidecar can read.
*/
TestBreathPlanner : UnitTest {
	var low;

	setUp { low = BreathParams.new.lowLevel }

	at { |msg, key| ^msg[msg.indexOf(key) + 1] }

	plan { |seconds, index = 0|
		^BreathPlanner.groupPlan((status: "ok", speechStart: 0.05, speechEnd: 0.05 + seconds, duration: seconds + 0.3), low, index)
	}

	test_stepsChainIntoOneTimeline {
		var t = 0.5, plans = [2.1, 0.8, 4.4].collect { |s| this.plan(s) };
		var steps = plans.collect { |plan| var step = BreathPlanner.step(plan, t); t = step[\end]; step };
		steps.do { |step, i|
			this.assertFloatEquals(step[\expiration] - step[\inspiration], plans[i][\lengthInspiration], "group %: breathe in for the plan's inspiration".format(i));
		};
		steps.doAdjacentPairs { |a, b| this.assertFloatEquals(b[\inspiration], a[\end], "the next breath begins where the speech ends") };
		this.assertFloatEquals(steps.last[\end] - steps.last[\expiration], 4.4, "speech lasts from the first to the last voiced sample");
		this.assertFloatEquals(BreathPlanner.step(this.plan(1), 0, 3)[\end], 4, "a held breath moves the speech later");
	}

	test_theLungReachesItsTargetAndComesBackToRest {
		var plan = this.plan(2.5), inMsg = BreathPlanner.inspirationMessages(plan, low, (control: 9)).first;
		var outMsg = BreathPlanner.expirationMessages(plan, (control: 9)).first;
		// The control synth slews at `up` to `target`, then at `down` back to 0.
		this.assertFloatEquals(this.at(inMsg, \up) * plan[\lengthInspiration], this.at(inMsg, \target), "full at the end of the inspiration");
		this.assertFloatEquals(this.at(outMsg, \down) * plan[\lengthSpeech], this.at(inMsg, \target), "empty at the end of the speech");
		this.assertEquals(this.at(outMsg, \target), 0, "down to the rest level");
	}

	test_aCorrectedInspirationStillEndsOnTime {
		var estimate = BreathPlanner.estimatedPlan(low), measured = this.plan(6);
		[0.1, 0.3, 0.55].do { |elapsed|
			var msg = BreathPlanner.adjustMessages(estimate, measured, elapsed, (control: 9)).first;
			var now = estimate[\volumeLung] / estimate[\lengthInspiration] * elapsed;
			var reached = now + (this.at(msg, \up) * (measured[\lengthInspiration] - elapsed));
			this.assertFloatEquals(reached, measured[\volumeLung], "corrected % s in, the lung reaches the measured volume on time".format(elapsed), 1e-6);
		};
	}

	test_longerBreathsBeforeLongerSpeechButThePapersAreFixed {
		var lengths = [0.5, 1, 3.1, 6, 30].collect { |s| this.plan(s)[\lengthInspiration] };
		var paper = low.copy.put(\style, \paper);
		lengths.doAdjacentPairs { |a, b| this.assert(b >= a, "longer speech, no shorter breath (% then %)".format(a, b)) };
		this.assert(lengths.first < low[\lengthInspiration], "a catch-breath before a short group (% s)".format(lengths.first));
		this.assertFloatEquals(lengths[2], low[\lengthInspiration], "a typical group keeps lengthInspiration", 0.02);
		this.assert(lengths.last <= (1.6 * low[\lengthInspiration]) and: { lengths.last < 1.0 }, "within bounds (% s)".format(lengths.last));
		[0.5, 3.1, 30].do { |s|
			this.assertEquals(BreathPlanner.lengthInspiration(s, paper), low[\lengthInspiration], "the paper's style keeps Equation 1's");
		};
		this.assert(BreathPlanner.pauseAfter((break: "."), low) > 0, "a pause after a sentence");
		this.assert(BreathPlanner.pauseAfter((break: "\n"), low) > BreathPlanner.pauseAfter((break: "."), low), "a longer one after a paragraph");
		this.assertEquals(BreathPlanner.pauseAfter((break: "."), paper), 0, "none in the paper's style");
	}

	test_deeperBreathsBeforeLongerSpeech {
		var volumes = [0.5, 1, 3, 8, 30].collect { |s| this.plan(s)[\volumeLung] };
		volumes.doAdjacentPairs { |a, b| this.assert(b >= a, "longer speech, no shallower breath (% then %)".format(a, b)) };
		this.assert(volumes[2].inclusivelyBetween(0.1, 0.2), "3 s of speech takes 10-20% of vital capacity (%)".format(volumes[2]));
		this.assert(volumes.last <= 0.4, "never beyond 40% (%)".format(volumes.last));
		this.assert(this.plan(3)[\breathLoudness] < this.plan(8)[\breathLoudness], "deeper breaths sound louder");
	}

	test_consecutiveBreathsStartTheSamplesElsewhere {
		var offsets = (0..9).collect { |i| this.plan(2, i)[\breathOffset] };
		this.assertEquals(offsets.asSet.size, 10, "ten breaths, ten places in the samples");
		offsets.do { |o| this.assert(o >= 0 and: { o < BreathPlanner.breathOffsetRange }, "within the samples (%)".format(o)) };
	}

	test_groupRequestsAreWellFormed {
		var args = BreathPlanner.groupRequestArgs("t-1", 12, low, "._", "en", "");
		var msg = BreatherProtocol.message('/breather/group', 7, args);
		var fields = BreatherProtocol.requests['/breather/group'];
		this.assertEquals(msg.size, fields.size + 1, "every field of the request");
		fields.do { |field, i|
			var value = msg[i + 1];
			var ok = switch(field[1], \i, { value.isKindOf(Integer) }, \f, { value.isNumber }, \s, { value.isKindOf(String) });
			this.assert(ok, "% is % (%)".format(field[0], field[1], value.asCompileString));
		};
		this.assertException({ BreatherProtocol.message('/breather/group', 7, args.drop(1)) }, Error, "a missing field is refused");
	}

	test_stopFadesTheSoundsAndRestsTheLung {
		var msgs = BreathPlanner.stopMessages((players: 5, control: 9));
		var players = msgs.detect { |m| m[1] == 5 }, control = msgs.detect { |m| m[1] == 9 };
		this.assertEquals(this.at(players, \gate), 0, "the players are released");
		this.assert(this.at(players, \fade).inclusivelyBetween(0.002, 0.05), "over a few ms, not a click and not a tail");
		this.assertEquals(this.at(control, \target), 0, "the lung goes back to rest");
		this.assertEquals(this.at(control, \phase), BreatherProtocol.stateCode(\idle), "and the state is idle");
	}

	test_quietBreathingIsSlowerAndLongerOnTheInBreathThanSpeech {
		var tidal = BreathPlanner.tidalPlan(low), speech = this.plan(3);
		this.assert(tidal[\period] > 3, "a quiet breath takes seconds (% s)".format(tidal[\period]));
		this.assert(tidal[\inspiration] / tidal[\period] > (speech[\lengthInspiration] / (speech[\lengthInspiration] + speech[\lengthSpeech])),
			"a larger share of the cycle breathing in than in speech");
		this.assertFloatEquals(tidal[\inspiration] + tidal[\expiration], tidal[\period], "in and out fill the cycle");
	}
}
