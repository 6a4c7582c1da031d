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

	// A group of `entry` from `start` to `end`, spoken at logical time 100 for 2 s, in the
	// machine's `recent`.
	spokenGroupOf { |machine, entry, start, end|
		var text = entry[\string].copyRange(start, end - 1);
		var group = (group: (entry: entry, reply: (start: start, end: end)), time: 100, plan: (lengthSpeech: 2),
			words: BreathPlanner.wordEnds(entry[\string], start, end, 2), event: (start: start, end: end, text: text));
		machine.recent.add(group);
		^group
	}

	// A ledger that is not running, so its sidecar is asked for nothing.
	offlineLedger {
		var sidecar = (maxTextBytes: nil, forget: {}, cancel: {});
		sidecar.know = true;
		^BreatherLedger(nil, sidecar, \test)
	}

	test_aLostServersCutGroupIsSpokenAgainFromTheWordItCut {
		var ledger = this.offlineLedger, machine = BreatherStateMachine(nil, nil, ledger, host);
		var said = ledger.add("one two three four"), next = ledger.add("and then more"), spoken, reports, words;
		// Its one group was spoken, so the text was done (as BreatherLedger.spoken leaves it).
		said[\offset] = said[\size];
		said[\sent] = true;
		ledger.queue.remove(said);
		spoken = this.spokenGroupOf(machine, said, 0, said[\size]);
		words = spoken[\words];
		// Heard a little past the end of the second word: the third is said again whole.
		reports = machine.serverLost(100 + words[1][1] + 0.01);
		this.assertEquals(reports.size, 1, "one text cut");
		this.assertEquals(reports[0][\offset], 8, "from the third word");
		this.assertEquals(reports[0][\unsaid], "three four", "the group's words from there");
		this.assertFloatEquals(reports[0][\time], words[1][1] + 0.01 + 100 - 10, "heard until then, from the epoch");
		this.assertEquals(ledger.current, said, "the cut text comes first");
		this.assertEquals(ledger.queue.asArray, [next], "ahead of the next");
		this.assertEquals([said[\offset], said[\requested], said[\sent]], [8, 8, false],
			"from the cut on, handed over again (the sidecar forgot a finished text)");
		this.assertEquals([spoken[\event][\end], spoken[\event][\text], spoken[\event][\cut]], [8, "one two ", true],
			"the history's record ends at the cut");
		this.assert(machine.recent.isEmpty, "and nothing is cut twice");
	}

	test_aLostServerResumesNeitherAGroupHeardWholeNorADroppedText {
		var ledger = this.offlineLedger, machine = BreatherStateMachine(nil, nil, ledger, host);
		var heard = ledger.add("heard to the end"), dropped = ledger.add("interrupted before");
		this.spokenGroupOf(machine, heard, 0, heard[\size]);
		this.spokenGroupOf(machine, dropped, 0, dropped[\size])[\time] = 103;
		ledger.dropText(dropped);
		this.assertEquals(machine.serverLost(102.5), [], "nothing to say again");
		this.assertEquals(heard[\offset], 0, "the ledger is as it was");
		this.assertEquals(ledger.entries, [heard], "with the dropped text gone");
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
