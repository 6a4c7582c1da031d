/*
BreatherStateMachine without a character: its host is an Event that answers the small
interface the machine uses (ready, freed, lowLevel, lead, latency, epoch, announce).
*/
TestBreatherStateMachine : UnitTest {
	var announced, host;

	setUp {
		announced = List.new;
		host = (ready: false, freed: false, lowLevel: { BreathParams.new.lowLevel }, lead: 0, latency: 0.2, epoch: 10,
			announce: { |self, what, mirrorArgs, delay ... changedArgs| announced.add([what, mirrorArgs, delay, changedArgs]) });
		host.know = true;
	}

	test_aChangeOfStateIsAnnouncedThroughTheHost {
		var machine = BreatherStateMachine(nil, nil, nil, host);
		machine.setState(\inspiration, thisThread.seconds + 1);
		this.assertEquals(announced.size, 1, "one announcement");
		this.assertEquals(announced[0][0], \state, "of the state");
		this.assertFloatEquals(announced[0][1][1], thisThread.seconds + 1 - 10, "its time counted from the host's epoch");
		this.assertFloatEquals(announced[0][2], 1.2, "to the mirror a second ahead, plus the host's latency");
		this.assertEquals(announced[0][3][0], \inspiration, "and the new state to the dependants");
		machine.setState(\inspiration, thisThread.seconds + 2);
		this.assertEquals(announced.size, 1, "the same state is not announced again");
	}

	test_nothingStartsWhileTheHostIsNotReady {
		var machine = BreatherStateMachine(nil, nil, nil, host);
		machine.pump;
		machine.textDropped;
		this.assertEquals(machine.state, \idle, "still idle");
		this.assert(announced.isEmpty, "and nothing announced");
	}

	test_aTextsAtIsChecked {
		this.assertEquals(BreatherStateMachine.checkAt(nil, nil), nil, "no at");
		this.assertEquals(BreatherStateMachine.checkAt(12, nil), 12.0, "a time");
		[\soon, "12", inf, 0/0].do { |bad| this.assertException({ BreatherStateMachine.checkAt(bad, nil) }, Error, "% is no time".format(bad)) };
		this.assertException({ BreatherStateMachine.checkAt(12, 4.asQuant) }, Error, "not with a quant");
	}

	test_quantsAreCheckedAndGridded {
		var clock = TempoClock(2), q;
		this.assertEquals(BreatherStateMachine.checkQuant(nil), nil, "no quant");
		q = BreatherStateMachine.checkQuant([4, 1]);
		this.assertEquals([q.quant, q.phase], [4, 1], "quant and phase");
		this.assertException({ BreatherStateMachine.checkQuant("4") }, Error, "a String is no quant");
		this.assertException({ BreatherStateMachine.checkQuant(inf) }, Error, "nor is an infinite one");
		this.assertException({ BreatherStateMachine.checkClock(SystemClock) }, Error, "a quant's clock is a TempoClock");
		this.assertEquals(BreatherStateMachine.checkClock(nil), TempoClock.default, "TempoClock.default by default");
		this.assertFloatEquals(clock.secs2beats(BreatherStateMachine.gridTime(4.asQuant, clock, clock.beats2secs(5.5))), 8,
			"the next beat on a grid of 4 after beat 5.5 is 8");
		clock.stop;
	}
}
