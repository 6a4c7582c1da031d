/*
Live performance on a real scsynth (a private server on JACK) with the real sidecar:
interrupt (\now, \word, \group), skip, clear, quantized starts, the response of a `say`,
glides and morphs, and the bad calls of each, which throw and change nothing.
*/
TestBreatherLive : BreatherTest {
	classvar server, port;
	classvar long = "The lighthouse keeper climbed the stairs every evening, counting each of the steps aloud, "
		"and when he reached the lamp at the top he wiped the glass until it shone across the water.";

	*setUpClass {
		server = BreatherTestSupport.bootPrivateServer(\breatherTestLive);
		port = BreatherTestSupport.freeUdpPort;
	}

	*tearDownClass {
		BreatherSidecar.forPort(port).free;
		BreatherTestSupport.quitServer(server);
	}

	character { |name = \live, params| ^super.character(server, name, port, params) }

	// Wait until `test` holds, for at most `limit` s, waking on every change of `b`.
	waitFor { |b, limit, test|
		var cond = CondVar.new, watcher = { cond.signalAll };
		b.addDependant(watcher);
		cond.waitFor(limit, test);
		b.removeDependant(watcher);
		^test.value
	}

	// Record the lung, the state code and the speech bus of `b` for `seconds`, from a bundle
	// at this thread's logical time + `delay`; `action` gets [lung, phase, speech] arrays.
	record { |b, seconds, delay = 0.2, markerBus|
		var buf = Buffer.alloc(server, (server.sampleRate * seconds).asInteger, 4), def;
		var start;
		server.sync;
		def = SynthDef(\breatherLiveRecorder, { |bus, speechBus, buf|
			RecordBuf.ar([In.ar(bus), In.ar(bus + 6), In.ar(speechBus), In.ar(\marker.kr(0))], buf, loop: 0, doneAction: 2)
		}).add;
		server.sync;
		start = thisThread.seconds + delay;
		server.sendBundle(delay, [\s_new, \breatherLiveRecorder, -1, 1, server.defaultGroup.nodeID,
			\bus, b.controlBus.index, \speechBus, b.rig.speechBus.index, \buf, buf.bufnum,
			\marker, markerBus !? { markerBus.index } ? b.rig.speechBus.index]);
		^(buf: buf, start: start, seconds: seconds)
	}

	readBack { |rec|
		var cond = CondVar.new, data;
		rec[\buf].loadToFloatArray(action: { |array| data = array; cond.signalAll });
		cond.waitFor(30, { data.notNil });
		rec[\buf].free;
		^data !? { [data[0, 4 ..], data[1, 5 ..], data[2, 6 ..], data[3, 7 ..]] }
	}

	spokenOf { |b, textId| ^BreatherTestSupport.joinGroups(b.history.select { |g| g[\textId] == textId }) }

	test_interruptNowFadesWithoutAClickAndTheLungFallsToRest {
		var b = this.character(\cutNow), rec, data, report, lung, phase, speech, last, sr, peak, tail, after, cutAt, textId;
		if(b.isNil) { ^this };
		rec = this.record(b, 7);
		b.say(long);
		this.waitFor(b, 20, { b.state == \expiration });
		1.2.wait;
		report = b.interrupt(\now);
		cutAt = Main.elapsedTime;
		this.assert(report.notNil, "interrupt(\\now) reports the remainder");
		if(report.isNil) { b.free; ^this };
		textId = report[\textId];
		"interrupt now: remainder from byte % of %: %".format(report[\offset], long.size, report[\remainder].quote).postln;
		this.assert(report[\offset] > 0 and: { report[\offset] < long.size }, "the cut falls inside the text");
		this.assertEquals(this.spokenOf(b, textId) ++ report[\remainder], long, "what was spoken and the remainder tile the text");
		this.assert(report[\offset] == 0 or: { long[report[\offset] - 1].isSpace }, "the remainder begins with a word");
		this.assertEquals(b.state, \idle, "the character is idle at once");
		(rec[\start] + rec[\seconds] + 0.5 - thisThread.seconds).max(0).wait;
		data = this.readBack(rec);
		this.assert(data.notNil, "the recording came back");
		if(data.isNil) { b.free; ^this };
		#lung, phase, speech = data.keep(3);
		sr = server.sampleRate;
		last = speech.size - 1 - (speech.reverse.detectIndex { |x| x.abs > 0 } ? speech.size);
		this.assert(last > 0, "speech was recorded");
		peak = speech.copyRange(0, last).abs.maxItem;
		tail = speech.copyRange((last - (0.002 * sr)).asInteger, last).abs.maxItem;
		"interrupt now: speech peak %, last 2 ms of the fade %, fade % s".format(peak, tail, BreathPlanner.interruptFade).postln;
		this.assert(tail <= (0.2 * peak), "the speech fades out: the last 2 ms are at most 20% of its peak (%, %)".format(tail, peak));
		// After the fade the lung falls back to rest, within the rest rate's time.
		after = (last + (0.8 * sr)).asInteger.min(lung.size - 1);
		this.assert(lung[last] > 0.02, "the lungs were not empty at the cut (%)".format(lung[last]));
		this.assert(lung.copyRange(last, after).maxItem <= (lung[last] + 1e-4), "the lung does not rise after the cut");
		this.assert(lung[after] < (lung[last] * 0.5) or: { lung[after] < 0.03 },
			"the lung falls back towards rest after the cut (% -> %)".format(lung[last], lung[after]));
		this.assert(phase.copyRange(last + 64, after).every { |p| p == BreatherProtocol.stateCode(\idle) }, "the state on the bus is idle");
		1.wait;
		this.assert(b.history.select { |g| g[\textId] == textId }.size == 1, "no later group of the text was spoken");
		b.free;
	}

	test_interruptWordStopsAtAWordEndAndTheNextSayStartsCleanly {
		var b = this.character(\cutWord), report, textId, group, result, next = "And now for something else.";
		if(b.isNil) { ^this };
		b.say(long);
		this.waitFor(b, 20, { b.state == \expiration });
		0.6.wait;
		group = b.history.last;
		report = b.interrupt(\word);
		this.assert(report.notNil, "interrupt(\\word) reports the remainder");
		if(report.isNil) { b.free; ^this };
		textId = report[\textId];
		this.assert(report[\offset] == 0 or: { long[report[\offset] - 1].isSpace }, "it stops at the end of a word");
		this.assert(report[\offset] > group[\start] and: { report[\offset] <= group[\end] }, "within the group being spoken");
		this.waitFor(b, 10, { b.state == \idle });
		this.assertEquals(b.state, \idle, "and then rests");
		this.assertEquals(this.spokenOf(b, textId) ++ report[\remainder], long, "spoken and remainder tile the text");
		result = BreatherTestSupport.speak(b, next);
		this.assertEquals(BreatherTestSupport.joinGroups(result[\groups]), next, "the next say is spoken whole, and only it");
		this.assertEquals(result[\states].first, \inspiration, "it starts with a breath");
		b.free;
	}

	test_interruptGroupFinishesTheGroupAndTheQueueGoesOn {
		var b = this.character(\cutGroup), report, first, groups = List.new, watcher, after = "The queue goes on.";
		if(b.isNil) { ^this };
		watcher = { |who, what, g| if(what == \group) { groups.add(g) } };
		b.addDependant(watcher);
		b.say(long);
		b.say(after);
		this.waitFor(b, 20, { b.state == \expiration });
		first = b.history.last;
		report = b.interrupt(\group);
		this.assertEquals(report[\offset], first[\end], "the remainder begins where the group ends");
		this.assertEquals(first[\text] ++ report[\remainder], long, "the group and the remainder tile the text");
		this.waitFor(b, 40, { b.speaking.not });
		b.removeDependant(watcher);
		this.assertEquals(groups.select { |g| g[\textId] == report[\textId] }.size, 1, "no more of the interrupted text");
		this.assertEquals(BreatherTestSupport.joinGroups(groups.reject { |g| g[\textId] == report[\textId] }), after,
			"the text queued after it is spoken whole");
		b.free;
	}

	test_interruptWhileBreathingInRestsWithEverythingUnsaid {
		var b = this.character(\cutBreath), report;
		if(b.isNil) { ^this };
		b.say(long);
		this.waitFor(b, 20, { b.state == \inspiration });
		report = b.interrupt(\word);
		this.assertEquals(report[\remainder], long, "nothing was said: the remainder is the whole text");
		this.assertEquals(report[\offset], 0, "from its first byte");
		this.assertEquals(b.state, \idle, "the breath is let go at once");
		this.assert(b.speaking.not, "and nothing is left to say");
		this.assert(b.interrupt(\now).isNil, "a second interrupt has nothing to interrupt");
		b.free;
	}

	test_skipGoesOnWithTheNextGroupAndClearEmptiesTheQueue {
		var b = this.character(\skipper), skipped, groups = List.new, watcher, cleared, more = "Never said.", last = "Nor this.";
		if(b.isNil) { ^this };
		watcher = { |who, what, g| if(what == \group) { groups.add(g) } };
		b.addDependant(watcher);
		b.say(long);
		b.say(more);
		b.say(last);
		this.assertEquals(b.queue.size, 3, "three texts queued");
		cleared = b.clear;
		this.assertEquals(cleared, [more, last], "clear returns the texts not begun");
		this.assertEquals(b.queue, [long], "and leaves the one being said");
		this.waitFor(b, 20, { b.state == \expiration });
		0.5.wait;
		skipped = b.skip;
		this.assert(skipped.notNil, "skip returns what it skipped");
		if(skipped.isNil) { b.free; ^this };
		"skip: skipped %".format(skipped[\skipped].quote).postln;
		this.waitFor(b, 60, { b.speaking.not });
		b.removeDependant(watcher);
		this.assert(groups.size >= 2, "the text went on after the skip (% groups)".format(groups.size));
		this.assertEquals(groups[1][\start], groups[0][\end] + skipped[\skipped].size, "from the group after the skipped one");
		this.assertEquals(groups[0][\end], skipped[\offset], "the history's group ends where it was cut");
		this.assert(groups[0][\skipped] == true, "and says it was skipped");
		this.assertEquals(BreatherTestSupport.joinGroups(groups) , long.copyRange(0, skipped[\offset] - 1) ++
			long.copyToEnd(skipped[\offset] + skipped[\skipped].size), "everything but the skipped part, once");
		this.assert(groups.every { |g| g[\textId] == groups[0][\textId] }, "none of the cleared texts");
		this.assert(b.skip.isNil, "skip with nothing said does nothing");
		b.free;
	}

	// Until `test` holds, for at most `limit` s, looking every 10 ms: for what the character
	// does not announce (its ledger having the coming group).
	pollFor { |limit, test|
		var until = thisThread.seconds + limit;
		while { test.value.not and: { thisThread.seconds < until } } { 0.01.wait };
		^test.value
	}

	test_skipWhileBreathingInSkipsTheComingGroup {
		var b = this.character(\inhaler), skipped, groups = List.new, skips = List.new, watcher, alone = "Only this.";
		if(b.isNil) { ^this };
		watcher = { |who, what, g| case { what == \group } { groups.add(g) } { what == \skipped } { skips.add(g) } };
		b.addDependant(watcher);
		b.say(long);
		this.assert(this.pollFor(20, { b.state == \inspiration and: { b.ledger.ready } }), "breathing in for a measured group");
		skipped = b.skip;
		this.assert(skipped.notNil, "skip while breathing in returns what it skipped");
		if(skipped.isNil) { b.free; ^this };
		"skip while breathing in: skipped %".format(skipped[\skipped].quote).postln;
		this.assertEquals(skipped[\offset], 0, "the group breathed in for, from its start");
		this.assert(skipped[\skipped].notEmpty and: { long.beginsWith(skipped[\skipped]) }, "its text");
		this.assertEquals(skips.asArray, [skipped], "dependants hear of it");
		this.waitFor(b, 60, { b.speaking.not });
		this.assert(groups.notEmpty and: { groups[0][\start] == skipped[\skipped].size }, "the text goes on from the next group");
		this.assertEquals(BreatherTestSupport.joinGroups(groups), long.copyToEnd(skipped[\skipped].size),
			"every other word of the text, once");
		this.assert(groups.every { |g| g[\skipped] != true }, "no spoken group counts as skipped");
		// The last group of what there is to say: skipped, the character goes back to rest.
		groups.clear;
		b.say(alone);
		this.assert(this.pollFor(20, { b.state == \inspiration and: { b.ledger.ready } }), "breathing in for the only group");
		skipped = b.skip;
		this.assertEquals(skipped !? { skipped[\skipped] }, alone, "the whole of it skipped");
		this.waitFor(b, 5, { b.speaking.not });
		this.assertEquals(b.state, \idle, "back to quiet breathing");
		1.wait;
		this.assert(groups.isEmpty, "and nothing of it said");
		b.removeDependant(watcher);
		b.free;
	}

	test_quantizedSayBreathesInOnTheGrid {
		var b = this.character(\onBeat), clock = TempoClock(2.5), rec, data, phase, grid, first, serverTime, stateTime;
		var markerBus, marker, markerDef, mark;
		var watcher = { |who, what, state, time| if(what == \state and: { state == \inspiration } and: { stateTime.isNil }) { stateTime = time } };
		if(b.isNil) { clock.stop; ^this };
		b.addDependant(watcher);
		// A marker: a synth whose bundle has the time tag a Pattern's event on the grid would
		// have (grid + latency), recorded beside the state; the inspiration must be in its block.
		markerBus = Bus.audio(server, 1);
		markerDef = SynthDef(\breatherLiveMarker, { |out| Out.ar(out, DC.ar(1)) }).add;
		rec = this.record(b, 4, 0.1, markerBus);
		0.3.wait;
		grid = clock.beats2secs(4.asQuant.nextTimeOnGrid(clock));
		server.sendBundle(grid + b.latency - thisThread.seconds, [\s_new, \breatherLiveMarker, marker = server.nextNodeID, 0, 1, \out, markerBus.index]);
		b.say("On the beat.", 4, clock);
		this.waitFor(b, 10, { stateTime.notNil });
		(rec[\start] + rec[\seconds] + 0.5 - thisThread.seconds).max(0).wait;
		data = this.readBack(rec);
		b.removeDependant(watcher);
		clock.stop;
		this.assert(data.notNil, "the recording came back");
		if(data.isNil) { b.free; ^this };
		server.sendMsg(\n_free, marker);
		markerBus.free;
		phase = data[1];
		mark = data[3].detectIndex { |x| x > 0.5 };
		first = phase.detectIndex { |p| p == BreatherProtocol.stateCode(\inspiration) };
		this.assert(first.notNil, "the inspiration is on the bus");
		if(first.isNil) { b.free; ^this };
		serverTime = rec[\start] + (first / server.sampleRate);
		"quant: the inspiration starts %ms from the grid + latency on the server".format(((serverTime - grid - b.latency) * 1000).round(0.01)).postln;
		this.assertFloatEquals(stateTime, grid, "the state machine breathes in on the grid", 1e-6);
		// The server's clock, read back through a recorder started by a bundle, jitters by a few ms
		// on JACK's dummy driver under load; against a bundle of the same time tag it does not.
		this.assert((serverTime - (grid + b.latency)).abs <= 0.005,
			"the server breathes in on the grid, latency later, within 5 ms (% s off)".format(serverTime - grid - b.latency));
		this.assert(mark.notNil and: { (first - mark).abs <= 64 },
			"in the block of a bundle time-tagged grid + latency (% samples apart)".format(mark !? { first - mark }));
		this.assertException({ b.say("x", "four") }, Error, "a quant must be beats or a Quant");
		this.assertException({ b.say("x", 4, 3) }, Error, "a clock must be a TempoClock");
		b.free;
	}

	test_aFreshSayBreathesInAfterTheLatency {
		var b = this.character(\quick), said, stateTime;
		var watcher = { |who, what, state, time| if(what == \state and: { state == \inspiration } and: { stateTime.isNil }) { stateTime = time } };
		if(b.isNil) { ^this };
		b.addDependant(watcher);
		said = Main.elapsedTime;
		b.say("A fresh line, % times.".format(UniqueID.next));
		this.waitFor(b, 10, { stateTime.notNil });
		this.assert((stateTime - said) < 0.03, "the first inspiration is planned at once (% s)".format(stateTime - said));
		this.waitFor(b, 20, { b.speaking.not });
		this.assertEquals(b.holds, 0, "the group came back within the breath: no hold");
		this.assertException({ b.lead = -1 }, Error, "a lead is positive");
		this.assertException({ b.lead = \soon }, Error, "a lead is seconds");
		this.assertEquals(b.lead, 0, "and nothing changed");
		b.removeDependant(watcher);
		b.free;
	}

	test_glidesMoveTheLevelsOverTimeAndBadGlidesChangeNothing {
		var b = this.character(\glider), mid, neck, getNeck, cond = CondVar.new, reply;
		if(b.isNil) { ^this };
		getNeck = {
			var f;
			reply = nil;
			f = OSCFunc({ |msg| reply = msg[3]; cond.signalAll }, '/n_set', server.addr, argTemplate: [b.rig.control.nodeID, \neck]).oneShot;
			server.sendMsg(\s_get, b.rig.control.nodeID, \neck);
			cond.waitFor(2, { reply.notNil });
			f.free;
			reply
		};
		b.glide(\amplitudeNeckMotion, 12, 1.5);
		0.75.wait;
		mid = b.lowLevel[\amplitudeNeckMotion];
		this.assert(mid > 5 and: { mid < 10 }, "half-way, the neck amplitude is half-way (%)".format(mid));
		(b.latency + 0.05).wait;
		neck = getNeck.value;
		this.assert(neck.notNil and: { neck > 4 } and: { neck < 12 }, "and so is the server's (%)".format(neck));
		1.2.wait;
		this.assertEquals(b.lowLevel[\amplitudeNeckMotion], 12, "at the end it is there");
		this.assertFloatEquals(getNeck.value ? 0, 12, "on the server too", 1e-4);
		this.assert(b.gliding.not, "and the glide is over");
		b.glide(\speakingLoudness, 2, 1);
		0.5.wait;
		mid = b.lowLevel[\speakingLoudness];
		this.assert(mid > 1.1 and: { mid < 1.9 }, "loudness glides by ratios (% half-way)".format(mid));
		this.assertEquals(b.params.lowLevel[\lengthUtterance], (60 / 2).sqrt * 1.8, "the groups' budget is the new loudness's");
		this.assertException({ b.glide(\capacityLung, 80, 1) }, Error, "capacityLung does not glide");
		this.assertException({ b.glide(\amplitudeNeckMotion, "far", 1) }, Error, "a value is a number");
		this.assertException({ b.glide(\amplitudeNeckMotion, 2, -1) }, Error, "seconds are not negative");
		this.assertException({ b.glide(\amplitudeNeckMotion, 2, inf) }, Error, "nor infinite");
		this.assertEquals(b.params[\amplitudeNeckMotion], 12, "and nothing changed");
		this.assertEquals(b.params[\capacityLung], 60, "nothing at all");
		this.assertException({ b.interrupt(\later) }, Error, "interrupt takes \\now, \\word or \\group");
		b.free;
	}

	test_morphMovesFromOnePresetToAnother {
		var b = this.character(\morpher), calm = BreathParams.preset(\calm).lowLevel, anxious = BreathParams.preset(\anxious).lowLevel, mid;
		if(b.isNil) { ^this };
		b.morph(\calm, \anxious, 1);
		this.assertFloatEquals(b.lowLevel[\volumeThorax], calm[\volumeThorax], "it starts at the first preset", 0.05);
		0.5.wait;
		mid = b.lowLevel[\volumeThorax];
		this.assert(mid.inclusivelyBetween(anxious[\volumeThorax].min(calm[\volumeThorax]), anxious[\volumeThorax].max(calm[\volumeThorax]))
			and: { (mid - calm[\volumeThorax]).abs > 0.05 } and: { (mid - anxious[\volumeThorax]).abs > 0.05 },
			"half-way it is between them (% between % and %)".format(mid, calm[\volumeThorax], anxious[\volumeThorax]));
		0.7.wait;
		this.assertEquals(b.lowLevel[\volumeThorax], anxious[\volumeThorax], "and ends at the second");
		this.assertEquals(b.params[\capacityLung], 35, "whose parameters the character now has");
		this.assertException({ b.morph(\calm, \noSuchPreset, 1) }, Error, "an unknown preset is refused");
		this.assertException({ b.morph(\calm, 3, 1) }, Error, "a preset is a name or a BreathParams");
		this.assertException({ b.morph(\calm, \loud, \slowly) }, Error, "seconds are a number");
		this.assertEquals(b.params[\capacityLung], 35, "and nothing changed");
		this.assert(b.gliding.not, "nothing glides");
		BreatherTestSupport.speak(b, "And it still speaks.");
		this.assertEquals(b.history.last[\text], "And it still speaks.", "after the morph");
		b.free;
	}
}
