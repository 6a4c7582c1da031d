/*
The faults found when Breather was tried as a user would try it, each held by a test that
failed before its fix: `say` before the character is ready, long texts, refused groups, a
server crash, a click on `stop`, a preset on a live character.
*/
TestBreatherFaults : BreatherTest {
	classvar server, port;

	*setUpClass {
		server = BreatherTestSupport.bootPrivateServer(\breatherTestFaults);
		port = BreatherTestSupport.freeUdpPort;
	}

	*tearDownClass {
		BreatherSidecar.forPort(port).free;
		BreatherTestSupport.quitServer(server);
	}

	// Collects the groups, statuses and texts handed over that a character announces, and
	// wakes `cond` at each.
	watch { |b, cond|
		var seen = (groups: List.new, statuses: List.new, sent: List.new);
		b.addDependant({ |who, what, arg1|
			if(what == \group) { seen[\groups].add(arg1) };
			if(what == \status) { seen[\statuses].add(arg1) };
			cond !? { cond.signalAll };
		});
		b.ledger.addDependant({ |who, what, arg1| if(what == \sent) { seen[\sent].add(arg1) }; cond !? { cond.signalAll } });
		^seen
	}

	// On a warm sidecar, as it is after its first group: a cold one's first group may come
	// after the first breath has ended, and a hold for it is what should happen then.
	test_sayRightAfterNewIsSpoken {
		var text = "Said in the same breath as the character was made.", b, seen, cond = CondVar.new, warm;
		warm = this.character(server, \warmer, port);
		if(warm.isNil) { ^this };
		BreatherTestSupport.speak(warm, "Warm.");
		warm.free;
		b = this.keep(Breather(server, \eager, sidecarPort: port));
		seen = this.watch(b, cond);
		b.say(text);
		cond.waitFor(40, { seen[\groups].notEmpty and: { b.speaking.not } and: { b.state == \idle } });
		this.assertEquals(BreatherTestSupport.joinGroups(seen[\groups]), text, "the text was spoken, all of it");
		this.assertEquals(b.holds, 0, "without holding its breath");
	}

	test_sayWhileTheServerBootsIsSpoken {
		var text = "Said while the server was still booting.", other, b, seen, cond = CondVar.new;
		other = Server(\breatherTestBooting, NetAddr("127.0.0.1", BreatherTestSupport.freeUdpPort));
		other.options.numInputBusChannels = 0;
		other.boot;
		b = this.keep(Breather(other, \early, sidecarPort: port));
		seen = this.watch(b, cond);
		b.say(text);
		cond.waitFor(60, { seen[\groups].notEmpty and: { b.speaking.not } and: { b.state == \idle } });
		this.assertEquals(BreatherTestSupport.joinGroups(seen[\groups]), text, "the text was spoken, all of it");
		b.free;
		BreatherTestSupport.quitServer(other);
	}

	// Sent whole and at once, over the size at which UDP pieces used to be lost (about 4 MB),
	// with the clock never held up. How soon its first group comes is the parser's matter.
	test_aLongTextArrivesWholeWithoutBlockingTheClock {
		var b = this.character(server, \reader, port), cond = CondVar.new, late = 0, ticker, started, took;
		var text = "A long text, read for a long time, with a comma here and a full stop there. ", seen;
		if(b.isNil) { ^this };
		while { text.size < (8 * 1024 * 1024) } { text = text ++ text };
		seen = this.watch(b, cond);
		ticker = Routine { loop { late = late.max(Main.elapsedTime - thisThread.seconds); 0.01.wait } }.play(SystemClock);
		started = Main.elapsedTime;
		b.say(text);
		cond.waitFor(20, { seen[\sent].notEmpty });
		took = Main.elapsedTime - started;
		ticker.stop;
		this.assertEquals(seen[\sent].size, 1, "the sidecar took the text, once");
		"long text: % bytes handed over in % s, the clock at most % s late".format(text.size, took.round(0.001), late.round(0.001)).postln;
		this.assert(late < 0.1, "the clock was never held up (at most % s late)".format(late.round(0.001)));
		b.stop;
		this.assert(b.ledger.hasText.not, "stop drops it");
	}

	test_aTextOverTheLimitIsRefusedClearly {
		var b = this.character(server, \verbose, port), text = "x", error;
		if(b.isNil) { ^this };
		this.assert(b.sidecar.maxTextBytes.isKindOf(Integer), "the sidecar said its limit (%)".format(b.sidecar.maxTextBytes));
		while { text.size <= b.sidecar.maxTextBytes } { text = text ++ text };
		try { b.say(text) } { |e| error = e };
		this.assert(error.notNil, "say refuses a text over the limit");
		this.assert(error.notNil and: { error.errorString.contains("at most") }, "and says what the limit is: %".format(error !? _.errorString));
		this.assert(b.speaking.not, "and has nothing to say");
		text = nil;
	}

	test_badMarkersAreRefusedWhenSet {
		var b = this.character(server, \marker, port);
		if(b.isNil) { ^this };
		this.assertException({ b.markers = "xyz" }, Error, "unknown markers are refused");
		this.assertEquals(b.markers, "", "and the markers stay as they were");
		b.markers = "._—";
		this.assertEquals(b.markers, "._—", "known ones, also beyond ASCII, are taken");
		this.assertException({ b.voice = "en; rm -rf" }, Error, "a voice is a plain id");
		this.assertException({ b.style = \mumbling }, Error, "an unknown placement style is refused");
		this.assertEquals(b.style, \reading, "and the style stays the default");
		b.style = "paper";
		this.assertEquals(b.style, \paper, "the paper's own is one word away");
	}

	test_aRefusedTextLeavesTheCharacterBreathingQuietly {
		var b = this.character(server, \refused, port), cond = CondVar.new, states = List.new, seen;
		if(b.isNil) { ^this };
		b.addDependant({ |who, what, s| if(what == \state) { states.add(s); cond.signalAll } });
		b.lang = "zz";  // no such language: the sidecar refuses every group
		b.say("This cannot be parsed in a language that does not exist.");
		cond.waitFor(10, { b.speaking.not and: { b.state == \idle } and: { states.notEmpty } });
		this.assertEquals(b.state, \idle, "back to quiet breathing, not holding its breath (%)".format(states));
		this.assert(b.speaking.not, "with nothing left to say");
		b.lang = "";
		seen = BreatherTestSupport.speak(b, "And then it speaks again.");
		this.assertEquals(BreatherTestSupport.joinGroups(seen[\groups]), "And then it speaks again.", "the next text is spoken");
	}

	test_aServerCrashLosesNoGroup {
		var other, b, seen, cond = CondVar.new, killed = false, framesBefore = 0, lastTime = 0, timeAfter, frameWatch;
		var text = "The server will crash in the middle of this text. The first group is spoken, "
			"and the second one too. Then the server dies_ and comes back. Every group that was not "
			"played is asked for again, and nothing is skipped.";
		other = BreatherTestSupport.bootPrivateServer(\breatherTestCrash);
		if(other.isNil) { ^this.failed(thisMethod, "no server") };
		b = this.character(other, \crash, port, BreathParams(\lengthUtterance, 8));
		if(b.isNil) { ^BreatherTestSupport.quitServer(other) };
		seen = this.watch(b, cond);
		frameWatch = { |who, what, counter, time| if(what == \frame) { if(killed) { timeAfter = timeAfter ? time } { lastTime = time } } };
		b.mirror.addDependant(frameWatch);
		b.addDependant({ |who, what| if(what == \group and: { seen[\groups].size == 2 } and: { killed.not }) {
			killed = true;
			thisProcess.platform.killProcessByID(other.pid);
		}; cond.signalAll });
		b.say(text);
		cond.waitFor(40, { killed });
		this.assert(killed, "the server was killed mid-text");
		cond.waitFor(15, { b.status == \offline });
		this.assertEquals(b.status, \offline, "the character knows");
		this.assert(seen[\statuses].includes(\offline), "and said so to its dependants (%)".format(seen[\statuses]));
		other.boot;
		cond.waitFor(90, { b.ready and: { b.speaking.not } and: { b.state == \idle } });
		b.mirror.removeDependant(frameWatch);
		this.assertEquals(BreatherTestSupport.joinGroups(seen[\groups]), text, "every group spoken once, none skipped");
		this.assert(timeAfter.notNil and: { timeAfter > lastTime }, "frame times go on after the crash (% then %)".format(lastTime, timeAfter));
		b.free;
		BreatherTestSupport.quitServer(other);
	}

	// Killed (SIGKILL) most of the way through a long group, the server takes the group's
	// buffer with it: after the boot the text goes on from the first word it had not played
	// whole when it was last heard (its mirror's last frame), and the cut is reported.
	test_aServerCrashMidGroupSpeaksItsRestAgain {
		var other, b, seen, cond = CondVar.new, cuts = List.new, first, killed = false, lastFrame, frameWatch, heard, atBoot;
		var after, words, expected;
		var text = "This first breath group runs on for a good five seconds with many short words in it "
			"so that the server dies in the middle of it. Then a second one ends the text.";
		other = BreatherTestSupport.bootPrivateServer(\breatherTestCut);
		if(other.isNil) { ^this.failed(thisMethod, "no server") };
		b = this.character(other, \cutter, port, BreathParams(\lengthUtterance, 40));
		if(b.isNil) { ^BreatherTestSupport.quitServer(other) };
		seen = this.watch(b, cond);
		// The frames' times (since the epoch) say how far the server played.
		frameWatch = { |who, what, counter, time| if(what == \frame) { lastFrame = time } };
		b.mirror.addDependant(frameWatch);
		b.addDependant({ |who, what, report|
			if(what == \cut) { cuts.add(report) };
			if(what == \group and: { first.isNil }) {
				first = report.copy;
				// 70% of the speech heard: the server plays the group from its time + latency.
				SystemClock.schedAbs(b.epoch + first[\time] + b.latency + (0.7 * first[\duration]), {
					killed = true;
					thisProcess.platform.killProcessByID(other.pid);
					cond.signalAll;
					nil
				});
			};
		});
		b.say(text);
		cond.waitFor(40, { killed });
		this.assert(killed, "the server was killed mid-group");
		if(killed.not) { b.free; ^BreatherTestSupport.quitServer(other) };
		cond.waitFor(15, { b.status == \offline });
		this.assertEquals(b.status, \offline, "the character knows");
		heard = lastFrame;
		b.mirror.removeDependant(frameWatch);
		atBoot = seen[\groups].size;
		other.boot;
		cond.waitFor(90, { b.ready and: { b.speaking.not } and: { b.state == \idle } });
		after = seen[\groups].copyToEnd(atBoot);
		words = BreathPlanner.wordEnds(text, first[\start], first[\end], first[\duration]);
		expected = (words.reverse.detect { |w| w[1] <= (heard - first[\time]) } ?? { [first[\start]] })[0];
		"crash mid-group: group % to %, heard to % s of % s, cut at %".format(first[\start], first[\end],
			(heard - first[\time]).round(0.01), first[\duration].round(0.01), cuts.collect(_[\offset])).postln;
		this.assert(expected > first[\start] and: { expected < first[\end] }, "the server died with words of the group heard and unheard");
		this.assertEquals(cuts.size, 1, "the cut was reported, once");
		cuts.first !? { |cut|
			this.assertEquals(cut[\textId], first[\textId], "for the text being spoken");
			this.assertEquals(cut[\offset], expected, "from the first word not heard whole");
			this.assertEquals(cut[\unsaid], text.copyRange(expected, first[\end] - 1), "with the group's unsaid words");
		};
		this.assert(after.notEmpty and: { after.first[\start] == expected },
			"after the boot the text goes on from that word (%)".format(after.collect(_[\start])));
		this.assertEquals(b.history.first[\end], expected, "the record of the cut group ends there");
		this.assertEquals(BreatherTestSupport.joinGroups(seen[\groups]), text, "no word lost or said twice");
		b.free;
		BreatherTestSupport.quitServer(other);
	}

	test_stopFadesInsteadOfClicking {
		var b = this.character(server, \stopper, port), cond = CondVar.new, buf, recorder, data, end, peak, playing, worst;
		var fade = (BreathPlanner.stopFade * server.sampleRate).asInteger;
		if(b.isNil) { ^this };
		buf = Buffer.alloc(server, 48000 * 6, 1);
		server.sync;
		recorder = { RecordBuf.ar(In.ar(0), buf, loop: 0, doneAction: 2) }.play(server.defaultGroup, addAction: \addToTail);
		server.sync;
		b.addDependant({ cond.signalAll });
		b.say("This sentence is cut off by stop while it is being spoken, halfway through its words.");
		cond.waitFor(10, { b.state == \expiration });
		this.assertEquals(b.state, \expiration, "it speaks");
		cond.waitFor(0.8);
		b.stop;
		cond.waitFor(1.5);
		buf.loadToFloatArray(action: { |array| data = array; cond.signalAll });
		cond.waitFor(20, { data.notNil });
		buf.free;
		if(data.isNil) { ^this.failed(thisMethod, "the recording did not come back") };
		end = data.size - 1 - data.reverse.detectIndex { |x| x.abs > 1e-5 };
		// The players fade linearly (Env.cutoff) over `fade` samples, so k samples before the
		// end no sample can be louder than k / fade of the loudest the take was before: however
		// the speech itself moves in those 10 ms, a fade keeps under that line and a cut, at
		// whatever level the speech had, does not. The last quarter millisecond is checked.
		peak = data[0 .. end - fade].abs.maxItem;
		playing = data[end - fade .. end].abs.maxItem;
		worst = (0 .. 11).collect { |k| data[end - k].abs / ((k + 2) / fade * peak) }.maxItem;
		"stop: level % as the fade began (peak %), its last quarter millisecond at % of a linear fade's bound".format(
			playing.round(0.0001), peak.round(0.0001), worst.round(0.001)).postln;
		this.assert(playing > 0.005, "speech was playing when it stopped (%)".format(playing));
		this.assert(worst <= 1, "the sound fades out instead of dropping to zero (% of the bound)".format(worst.round(0.001)));
	}

	test_aLiveCharacterTakesAPreset {
		var b = this.character(server, \moody, port), result;
		if(b.isNil) { ^this };
		b.preset(\calm);
		this.assertEquals(b.params[\capacityLung], 110, "the preset's values");
		b.params = BreathParams(\capacityLung, 35);
		this.assertEquals(b.params[\capacityLung], 35, "a BreathParams");
		this.assertException({ b.preset(\noSuchMood) }, Error, "an unknown preset is refused");
		this.assertException({ b.params = 42 }, Error, "so is what is not a BreathParams");
		this.assertEquals(b.params[\capacityLung], 35, "and nothing changed");
		b.set(\capacityLung, 50);
		this.assertEquals(b.params[\capacityLung], 50, "set reaches the new parameters");
		result = BreatherTestSupport.speak(b, "And it speaks with them.");
		this.assertEquals(BreatherTestSupport.joinGroups(result[\groups]), "And it speaks with them.", "it speaks");
	}

	test_voicesAreListedAndABareIdIsTaken {
		var voices = Breather.voices, b, result;
		this.assert(voices.size > 10, "espeak-ng's voices are listed (%)".format(voices.size));
		this.assert(voices.every { |v| v[\id].notEmpty and: { v[\languages].notEmpty } }, "each with an id and its languages");
		this.assert(voices.any { |v| v[\id].endsWith("cmn") }, "Mandarin among them");
		this.assert(voices.any { |v| v[\id] == BreatherProtocol.neuralVoice and: { v[\engine] == "piper" } }, "and the neural voice, its engine named");
		b = this.character(server, \mandarin, port);
		if(b.isNil) { ^this };
		b.voice = "cmn";  // espeak-ng knows it as sit/cmn
		result = BreatherTestSupport.speak(b, "Ni hao.");
		this.assertEquals(result[\groups].collect(_[\status]), ["ok"], "spoken in that voice, not on an estimate");
	}

	// Sequential ids let any local process guess one and reflect its datagrams into sclang.
	test_requestIdsCannotBeGuessed {
		var sidecar = BreatherSidecar.forPort(BreatherTestSupport.freeUdpPort);
		var ids = { sidecar.request('/breather/ping', [], nil, nil, 0.2) } ! 50;
		var steps = ids.differentiate.drop(1);
		ids.do { |id| sidecar.cancel(id) };
		sidecar.free;
		this.assert(ids.every { |id| id.isKindOf(Integer) and: { id > 0 } }, "positive int32 ids");
		this.assertEquals(ids.asSet.size, ids.size, "no id twice");
		this.assert(steps.count { |d| d.abs <= 1 } < 3, "not one after another (% of 49 steps of one)".format(steps.count { |d| d.abs <= 1 }));
	}
}
