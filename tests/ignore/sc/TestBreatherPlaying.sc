/*
Playing a character on a real scsynth with the real sidecar: its sound routed to buses of
one's own (breath and speech apart), its control signals as buses, MIDI controllers and
keys (driven with MIDIIn.doControlAction and doNoteOnAction: there is no device here), and
Patterns through the Event type \breather.
*/
TestBreatherPlaying : BreatherTest {
	classvar server, port;

	*setUpClass {
		server = BreatherTestSupport.bootPrivateServer(\breatherTestPlaying);
		port = BreatherTestSupport.freeUdpPort;
	}

	*tearDownClass {
		BreatherSidecar.forPort(port).free;
		BreatherTestSupport.quitServer(server);
	}

	character { |name| ^super.character(server, name, port) }

	test_breathAndSpeechGoToBusesOfTheirOwn {
		var b = this.character(\routed), breathBus, speechBus, buf, cond = CondVar.new, data, frames = 48000 * 6;
		var breath, speech, own, speechAlone, breathDuringSpeech, voiced, lastVoiced;
		if(b.isNil) { ^this };
		breathBus = Bus.audio(server, 2);
		speechBus = Bus.audio(server, 2);
		b.breathOut = breathBus;
		b.speechOut = speechBus.index;
		this.assertEquals([b.breathOut, b.speechOut], [breathBus.index, speechBus.index], "the stems' buses are kept");
		buf = Buffer.alloc(server, frames, 3);
		server.sync;
		// The breath stem's left, the speech stem's left, and the character's own speech bus.
		{ RecordBuf.ar([In.ar(breathBus.index), In.ar(speechBus.index), In.ar(b.rig.speechBus.index)], buf, loop: 0, doneAction: 2) }
			.play(server.defaultGroup, addAction: \addToTail);
		server.sync;
		BreatherTestSupport.speak(b, "A line for the stems.");
		buf.loadToFloatArray(action: { |array| data = array; cond.signalAll });
		cond.waitFor(20, { data.notNil });
		if(data.isNil) { ^this.failed(thisMethod, "the recording did not come back") };
		breath = data[0, 3 ..]; speech = data[1, 4 ..]; own = data[2, 5 ..];
		this.assert(breath.maxItem(_.abs) > 0.001, "the breath stem holds the breath");
		this.assert(speech.maxItem(_.abs) > 0.01, "the speech stem holds the speech");
		// Centred, Pan2 gives each side sqrt(1/2) of the speech: the stem is the speech alone.
		speechAlone = speech.collect { |x, i| (x - (own[i] * 0.5.sqrt)).abs }.maxItem;
		this.assert(speechAlone < 1e-5, "and nothing else (% off)".format(speechAlone));
		// The breath's envelope ends where the speech starts, give or take the control block a
		// bundle's synth starts in; past that, the breath stem is silent while speaking.
		voiced = own.detectIndex { |x| x.abs > 0.01 };
		lastVoiced = own.size - 1 - own.reverse.detectIndex { |x| x.abs > 0.01 };
		breathDuringSpeech = (voiced + 128 .. lastVoiced).collect { |i| breath[i].abs }.maxItem;
		this.assertEquals(breathDuringSpeech, 0.0, "no breath sound while speaking");
		this.assertException({ b.out = -1 }, Error, "a negative bus is refused");
		this.assertException({ b.out = Bus.control(server, 2) }, Error, "a control bus is refused");
		this.assertException({ b.pan = 2 }, Error, "a pan beyond the sides is refused");
		this.assertEquals(b.out, 0, "and nothing changed");
		[breathBus, speechBus, buf].do(_.free);
	}

	test_controlSignalsAreBusesToReadOnTheServer {
		var b = this.character(\bussed), lung;
		if(b.isNil) { ^this };
		lung = b.bus(\lung);
		this.assertEquals([lung.rate, lung.numChannels, lung.index], [\audio, 1, b.controlBus.index], "lung is the first channel");
		this.assertEquals(b.bus(\mouth).index, b.controlBus.index + BreatherMirror.valueNames.indexOf(\mouth), "mouth, its own");
		this.assertException({ b.bus(\spleen) }, Error, "an unknown signal is refused");
	}

	test_midiControllersAndKeysPlayTheCharacter {
		var b = this.character(\played), learned, spoken = List.new, watcher;
		if(b.isNil) { ^this };
		b.mapMIDI(\capacityLung, 1, 0);
		MIDIIn.doControlAction(1, 0, 1, 127);
		(BreatherMIDI.setInterval * 3).wait;
		this.assertFloatEquals(b.params[\capacityLung], 200, "cc 1 at 127: the top of the spec");
		MIDIIn.doControlAction(1, 0, 1, 0);
		MIDIIn.doControlAction(1, 5, 1, 127);  // another channel: not mapped
		(BreatherMIDI.setInterval * 3).wait;
		this.assertFloatEquals(b.params[\capacityLung], 20, "at 0: the bottom, and only channel 0 counts");
		b.learnMIDI(\mouthVsNose, action: { |cc, chan| learned = [cc, chan] });
		MIDIIn.doControlAction(1, 3, 74, 64);
		0.05.wait;
		this.assertEquals(learned, [74, 3], "learn takes the next controller that moves");
		MIDIIn.doControlAction(1, 3, 74, 127);
		(BreatherMIDI.setInterval * 3).wait;
		this.assertFloatEquals(b.params[\mouthVsNose], 1, "and follows it");
		watcher = { |who, what, group| if(what == \group) { spoken.add(group[\text]) } };
		b.addDependant(watcher);
		b.mapLines(["First line.", "Second line."], chan: 0);
		MIDIIn.doNoteOnAction(1, 0, 60, 100);
		10.wait;
		b.removeDependant(watcher);
		this.assertEquals(spoken.join, "First line.", "a key says the next line");
		this.assertException({ b.mapMIDI(\noSuch, 1) }, Error, "an unknown parameter is refused");
		this.assertException({ b.mapMIDI(\capacityLung, 128) }, Error, "a cc beyond 127 is refused");
		this.assertException({ b.mapLines([]) }, Error, "an empty list is refused");
	}

	test_patternsPlayThroughTheEventTypeBreather {
		var b = this.character(\patterned), spoken = List.new, watcher, player;
		if(b.isNil) { ^this };
		watcher = { |who, what, group| if(what == \group) { spoken.add(group[\text]) } };
		b.addDependant(watcher);
		player = Pbind(\type, \breather, \who, b, \text, Pseq(["One.", "Two."]), \capacityLung, Pseq([80, 110]), \dur, 0.2).play;
		0.6.wait;
		this.assertFloatEquals(b.params[\capacityLung], 110, "each event sets the parameters it names");
		Pbind(\type, \breather, \who, 42, \dur, Pseq([0.1])).play;  // posts and plays on
		12.wait;
		b.removeDependant(watcher);
		this.assertEquals(spoken.join(" "), "One. Two.", "and says its text, in order, once");
	}

	test_charactersTakeTurnsAndTheAnswererBreathesInBeforeAnswering {
		var ada = this.character(\asking), bob = this.character(\answering), groups = List.new, watcher, talk, gap, cond = CondVar.new;
		if(ada.isNil or: { bob.isNil }) { ^this };
		watcher = { |who, what, group| if(what == \group) { groups.add([who, who.epoch + group[\time], group[\duration], group[\text]]); cond.signalAll } };
		[ada, bob].do(_.addDependant(watcher));
		talk = Breather.converse([[ada, "Are you coming with us tonight?"], [bob, "In a minute."], [ada, "Good."]]);
		cond.waitFor(30, { groups.size >= 3 and: { talk.finished } and: { ada.speaking.not } });
		[ada, bob].do(_.removeDependant(watcher));
		this.assertEquals(groups.collect { |g| g[0].name }, [\asking, \answering, \asking], "in turn");
		this.assertEquals(groups.collect(_[3]).join(" "), "Are you coming with us tonight? In a minute. Good.", "each line once");
		// Each answer's speech begins answerGap after the last speech ends, on the logical clock
		// that the server's bundles follow: exactly, whatever its breath's estimate (issue 24 item 15).
		groups.doAdjacentPairs { |question, answer, i|
			gap = answer[1] - (question[1] + question[2]);
			"converse: answer % begins % s after the question ends".format(i + 1, gap.round(0.0001)).postln;
			this.assertFloatEquals(gap, BreatherConversation.answerGap, "answer % % s after the question (% s)".format(i + 1, BreatherConversation.answerGap, gap), 1e-6);
		};
		this.assertException({ Breather.converse([[ada, 42]]) }, Error, "a turn must be a character and a text");
		this.assertException({ Breather.converse([]) }, Error, "a conversation has turns");
	}
}
