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
		[\paper, \reading].do { |style|
			var plan, inMsg, outMsg;
			low[\style] = style;
			plan = this.plan(2.5);
			inMsg = BreathPlanner.inspirationMessages(plan, low, (control: 9)).first;
			outMsg = BreathPlanner.expirationMessages(plan, (control: 9)).first;
			// The control synth draws a line to `target` over `rampTime` s, from wherever the lung is:
			// up in the inspiration, down over the speech to the debt this group leaves.
			this.assertFloatEquals(this.at(inMsg, \rampTime), plan[\lengthInspiration], "%: full at the end of the inspiration".format(style));
			this.assertFloatEquals(this.at(inMsg, \target), plan[\volumeLung], "%: up to the plan's volume".format(style));
			this.assertFloatEquals(this.at(outMsg, \rampTime), plan[\lengthSpeech], "%: at the debt level at the end of the speech".format(style));
			[inMsg, outMsg].do { |msg| this.assertEquals(this.at(msg, \t_ramp), 1, "%: each starts a new line".format(style)) };
			this.assertFloatEquals(this.at(outMsg, \target), plan[\debtAfter].neg, "%: down to rest, less the debt".format(style));
		};
		low[\style] = \paper;
		this.assertEquals(this.plan(2.5)[\debtAfter], 0, "the paper's style leaves no debt");
	}

	groupOf { |seconds, index = 0, debt = 0|
		^BreathPlanner.groupPlan((status: "ok", speechStart: 0, speechEnd: seconds, duration: seconds), low, index, debt)
	}

	test_longGroupsLeaveADebtThatTheNextBreathsRepay {
		var debt = 0, debts, deeper;
		low[\style] = \reading;
		debts = [8, 8, 8, 8, 1, 1, 1, 1].collect { |seconds, i|
			var plan = this.groupOf(seconds, i, debt);
			this.assert(plan[\volumeLung] <= BreathPlanner.maxOnset, "group %: starts at most % above rest (60% VC)".format(i, BreathPlanner.maxOnset));
			debt = BreathPlanner.debtAfter(plan);
			this.assert(debt.inclusivelyBetween(0, BreathPlanner.maxDebt), "group %: ends at most % below rest (35% VC): %".format(i, BreathPlanner.maxDebt, debt));
			debt
		};
		this.assert(debts[3] > 0.03, "over long groups the level drifts down (%)".format(debts[3]));
		this.assert(debts.last < (debts[3] / 2), "over short ones it recovers (% after %)".format(debts.last, debts[3]));
		deeper = [0, 0.05].collect { |d| this.groupOf(3, 0, d)[\inhaled] };
		this.assert(deeper[1] > deeper[0], "after a long group the next breath is deeper (% VC against %)".format(deeper[1], deeper[0]));
	}

	test_everyBreathIsVariedButTheSameSeedGivesTheSameBreath {
		var plans = { |seed| (0..9).collect { |i| BreathPlanner.groupPlan((status: "ok", speechStart: 0, speechEnd: 3, duration: 3), low.copy.put(\seed, seed), i) } };
		var keys = [\lengthInspiration, \volumeLung, \breathLoudness, \bright, \breathOffset, \take], one, again, other;
		low[\style] = \reading;
		one = plans.(1); again = plans.(1); other = plans.(2);
		keys.do { |key|
			this.assert(one.collect(_[key]).asSet.size > 5, "% varies from breath to breath".format(key));
			this.assertEquals(one.collect(_[key]), again.collect(_[key]), "% is the same for the same seed".format(key));
			this.assert(one.collect(_[key]) != other.collect(_[key]), "% differs for another seed".format(key));
		};
		one.do { |plan|
			this.assert((plan[\lengthInspiration] / BreathPlanner.lengthInspiration(3, low) - 1).abs <= (BreathVariation.durationSpread + 1e-9), "length within its spread");
			this.assert(plan[\breathOffset].inclusivelyBetween(0, 1), "an offset is a share of the take");
		};
		low[\style] = \paper;
		this.assertEquals(plans.(1).collect(_[\lengthInspiration]).asSet.size, 1, "the paper's style varies nothing");
		this.assertEquals(plans.(1).collect(_[\take]), (0..9), "and plays the takes in turn");
		this.assertEquals(BreathVariation.seedFor(\ada), BreathVariation.seedFor("ada"), "a name gives its seed");
		this.assert(BreathVariation.seedFor(\ada) != BreathVariation.seedFor(\bob), "two names, two seeds");
		this.assertException({ BreathVariation.checkSeed(-1) }, Error, "a negative seed is refused");
		this.assertException({ BreathVariation.checkSeed(1.5) }, Error, "a Float seed is refused");
	}

	test_aCorrectedInspirationStillEndsOnTime {
		var measured = this.plan(6);
		[0.1, 0.3, 0.55].do { |elapsed|
			var msg = BreathPlanner.adjustMessages(measured, elapsed, (control: 9)).first;
			this.assertFloatEquals(this.at(msg, \rampTime), measured[\lengthInspiration] - elapsed,
				"corrected % s in, the lung reaches the measured volume at the inspiration's end".format(elapsed));
			this.assertFloatEquals(this.at(msg, \target), measured[\volumeLung], "the measured volume");
		};
	}

	// The control synth itself, in an NRT render (no JACK): a breath begun on an estimate from
	// the middle of a quiet breath, corrected halfway, then 5.85 s of speech. Each line ends on
	// its sample whatever level it starts from (a slew limiter at the old messages' rates, from
	// a level guessed as the debt, filled the lung before the breath's end).
	test_theLungsLinesEndOnTheirSamplesOnTheServer {
		var dir = Platform.defaultTempDir +/+ "breather-test-lung-%".format(UniqueID.next), cond = CondVar.new, done = false;
		var nrt = BreatherRender.nrtServer(BreatherMirror.valueNames.size, 0), sr = 48000, block = 64;
		var at = { |k| (k * block + (block / 4)) / sr };  // a time in block k: its bundle runs at the block's first sample
		var ids = (control: 1000), estimate, measured, score, data, lung, inspire = 100, correct, expire, sf, tidal, end;
		low[\style] = \paper;
		tidal = BreathPlanner.tidalPlan(low);
		estimate = BreathPlanner.estimatedPlan(low).put(\lengthInspiration, 375 * block / sr);  // whole blocks
		measured = BreathPlanner.groupPlan((status: "ok", speechStart: 0, speechEnd: 5.85, duration: 5.85), low)
			.put(\lengthInspiration, estimate[\lengthInspiration]);
		correct = inspire + 150;
		expire = inspire + 375;
		end = (expire * block) + (measured[\lengthSpeech] * sr).round.asInteger;
		score = Score(BreatherSynthDefs.all.collect { |def| [0.0, [\d_recv, def.asBytes]] } ++ [
			[0.0, [\s_new, \breatherControl, 1000, 0, 0, \out, 0, \speechBus, 20, \mouthBus, 30]],
			[at.(10)] ++ BreathPlanner.tidalInMessages(tidal, ids),
			[at.(inspire)] ++ BreathPlanner.inspirationMessages(estimate, low, ids),
			[at.(correct)] ++ BreathPlanner.adjustMessages(measured, (correct - inspire) * block / sr, ids),
			[at.(expire)] ++ BreathPlanner.expirationMessages(measured, ids),
			[(end + 4800) / sr, [\c_set, 0, 0]]
		]);
		File.mkdir(dir);
		score.recordNRT(dir +/+ "lung.osc", dir +/+ "lung.wav", nil, sr, "WAV", "float", nrt.options, "",
			(end + 4800) / sr, { done = true; cond.signalAll });
		cond.waitFor(60, { done });
		sf = SoundFile.openRead(dir +/+ "lung.wav");
		this.assert(sf.notNil, "the render wrote the control channels");
		if(sf.isNil) { File.deleteAll(dir); ^this };
		data = FloatArray.newClear(sf.numFrames * sf.numChannels);
		sf.readData(data);
		lung = data[0, sf.numChannels ..];
		sf.close;
		File.deleteAll(dir);
		this.assert(lung[inspire * block] > 0, "the breath begins from the middle of a quiet breath (%)".format(lung[inspire * block]));
		this.assertEquals(lung[expire * block], FloatArray[measured[\volumeLung]][0], "the corrected breath is full at its end");
		this.assert(lung[expire * block - 1] < lung[expire * block], "and not before");
		this.assertEquals(lung[end], 0.0, "the ramp reaches rest on the speech's last sample");
		this.assert(lung[end - 1] > 0, "and not before (% samples early)".format(end - ((expire * block .. end).detect { |i| lung[i] <= 0 } ? end)));
	}

	test_aBreathIsFittedToEndWhereItsSpeechMustBegin {
		var plan = this.plan(3);
		var length = plan[\lengthInspiration];
		this.assertFloatEquals(BreathPlanner.fitInspiration(plan.copy, length + 0.04)[\lengthInspiration], length + 0.04, "a little longer");
		this.assertFloatEquals(BreathPlanner.fitInspiration(plan.copy, length * 0.6)[\lengthInspiration], length * 0.6, "or shorter");
		this.assertFloatEquals(BreathPlanner.fitInspiration(plan.copy, length * 0.4)[\lengthInspiration], length, "but not below half: it comes late");
	}

	test_longerBreathsBeforeLongerSpeechButThePapersAreFixed {
		var lengths = [0.5, 1, 3.1, 6, 30].collect { |s| BreathPlanner.lengthInspiration(s, low) };
		var paper = low.copy.put(\style, \paper);
		lengths.doAdjacentPairs { |a, b| this.assert(b >= a, "longer speech, no shorter breath (% then %)".format(a, b)) };
		this.assert(lengths.first < low[\lengthInspiration], "a catch-breath before a short group (% s)".format(lengths.first));
		this.assertFloatEquals(lengths[2], low[\lengthInspiration], "a typical group keeps lengthInspiration", 0.02);
		this.assert(lengths.last <= (1.6 * low[\lengthInspiration]) and: { lengths.last < 1.0 }, "within bounds (% s)".format(lengths.last));
		this.assert(this.plan(30)[\lengthInspiration] <= BreathPlanner.maxBreathSeconds, "no breath is longer than maxBreathSeconds");
		[0.5, 3.1, 30].do { |s|
			this.assertEquals(BreathPlanner.lengthInspiration(s, paper), low[\lengthInspiration], "the paper's style keeps Equation 1's");
		};
		this.assert(BreathPlanner.pauseAfter((break: "."), low) > 0, "a pause after a sentence");
		this.assert(BreathPlanner.pauseAfter((break: "\n"), low) > BreathPlanner.pauseAfter((break: "."), low), "a longer one after a paragraph");
		this.assertEquals(BreathPlanner.pauseAfter((break: "."), paper), 0, "none in the paper's style");
	}

	test_deeperBreathsBeforeLongerSpeech {
		var volumes = [0.5, 1, 3, 8, 30].collect { |s| BreathPlanner.volumeLung(s, low) };
		volumes.doAdjacentPairs { |a, b| this.assert(b >= a, "longer speech, no shallower breath (% then %)".format(a, b)) };
		this.assert(volumes[2].inclusivelyBetween(0.1, 0.2), "3 s of speech takes 10-20% of vital capacity (%)".format(volumes[2]));
		this.assert(volumes.last <= 0.4, "never beyond 40% (%)".format(volumes.last));
		low[\style] = \paper;
		[3, 8].do { |s| this.assertEquals(this.groupOf(s)[\volumeLung], BreathPlanner.volumeLung(s, low), "the paper's style breathes in what the speech needs") };
		this.assert(this.groupOf(3)[\breathLoudness] < this.groupOf(8)[\breathLoudness], "deeper breaths sound louder");
	}

	test_groupBudgetsVaryInTheNaturalStylesOnly {
		var budget = { |style, offset| BreathPlanner.groupRequestArgs("t", offset, low.copy.put(\style, style), "", "", "", style)[2] };
		var reading = (0, 40 .. 400).collect { |o| budget.(\reading, o) / low[\lengthUtterance] };
		this.assert(reading.asSet.size > 5, "each group's budget strays from the character's");
		reading.do { |f| this.assert(f.inclusivelyBetween(2 ** BreathVariation.budgetSpread.neg, 2 ** BreathVariation.budgetSpread), "by at most 2 ** budgetSpread (%)".format(f)) };
		this.assertEquals(budget.(\reading, 40), budget.(\reading, 40), "a group asked for again gets its budget again");
		this.assertEquals(budget.(\paper, 40), low[\lengthUtterance], "the paper's style asks for the budget itself");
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

	test_aSentenceEndsAtAnEllipsisAsAtAPeriod {
		var pause = { |break| BreathPlanner.pauseAfter((break: break), low) };
		low[\style] = \reading;
		[".", "!", "?", "…"].do { |break|
			this.assertEquals(pause.(break), BreathPlanner.sentencePause, "% ends a sentence".format(break))
		};
		this.assertEquals(pause.("\n"), BreathPlanner.paragraphPause, "a paragraph pauses longer");
		[",", ";", "—", "-", "word", "end"].do { |break| this.assertEquals(pause.(break), 0, "% does not pause".format(break)) };
		low[\style] = \paper;
		this.assertEquals(pause.("…"), 0, "the paper's style pauses nowhere");
	}

	test_quietBreathingIsSlowerAndLongerOnTheInBreathThanSpeech {
		var tidal = BreathPlanner.tidalPlan(low), speech = this.plan(3);
		this.assert(tidal[\period] > 3, "a quiet breath takes seconds (% s)".format(tidal[\period]));
		this.assert(tidal[\inspiration] / tidal[\period] > (speech[\lengthInspiration] / (speech[\lengthInspiration] + speech[\lengthSpeech])),
			"a larger share of the cycle breathing in than in speech");
		this.assertFloatEquals(tidal[\inspiration] + tidal[\expiration], tidal[\period], "in and out fill the cycle");
	}
}
