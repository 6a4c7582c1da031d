/*
Breather on a real scsynth (a private server on JACK) with the real sidecar: states,
groups, sync read back from the server, resources, bad calls, several characters.
*/
TestBreather : BreatherTest {
	classvar server, port;

	*setUpClass {
		server = BreatherTestSupport.bootPrivateServer(\breatherTestBreather);
		port = BreatherTestSupport.freeUdpPort;
	}

	*tearDownClass {
		BreatherSidecar.forPort(port).free;
		BreatherTestSupport.quitServer(server);
	}

	character { |name = \ada, params| ^super.character(server, name, port, params) }

	test_privateServerBoots {
		this.assert(server.notNil and: { server.serverRunning }, "a private scsynth boots on JACK");
		this.assertEquals(server.sampleRate, 48000.0, "the server runs at JACK's rate");
	}

	test_stateSequence {
		var b = this.character, result;
		if(b.isNil) { ^this };
		this.assertEquals(b.state, \idle, "a new character breathes quietly");
		result = BreatherTestSupport.speak(b, "Hello there, my friend. I was wondering_ whether you could "
			"help me find the way to the railway station tonight.");
		this.assert(result[\finished], "it finished speaking");
		this.assert(result[\groups].size >= 2, "the text took more than one breath (%)".format(result[\groups].size));
		this.assertEquals(result[\states], ([\inspiration, \expiration] ! result[\groups].size).flat ++ [\idle],
			"idle, then in and out for each group, then idle: %".format(result[\states]));
		this.assertEquals(b.holds, 0, "no breath was held");
		b.free;
	}

	test_groupsTileTheText {
		var b = this.character(\tiler), result;
		var text = "Le café était calme. Dr. Smith paid $42.50 at 3.14 p.m._ and then he left, "
			"whistling a tune that nobody knew.\nThe end came quickly";
		if(b.isNil) { ^this };
		result = BreatherTestSupport.speak(b, text, 90);
		this.assert(result[\groups].size >= 3, "several groups (%)".format(result[\groups].size));
		this.assertEquals(BreatherTestSupport.joinGroups(result[\groups]), text, "joined, the groups are the text");
		result[\groups].doAdjacentPairs { |a, g| this.assertEquals(g[\start], a[\end], "each group starts where the last ended") };
		this.assertEquals(result[\groups].first[\start], 0, "from the first byte");
		this.assertEquals(result[\groups].last[\end], text.size, "to the last");
		result[\groups].do { |g| this.assert(g[\duration] > 0.2, "group % was measured (% s)".format(g[\spoken].quote, g[\duration])) };
		b.free;
	}

	test_speechStartsInTheBlockOfTheExpirationRamp {
		var b = this.character(\sync), cond = CondVar.new, buf, recorder, data, frames = 48000 * 9;
		var lung, speech, peak, rampStart, voiced, lastVoiced, rampEnd, bottom, group, threshold;
		if(b.isNil) { ^this };
		buf = Buffer.alloc(server, frames, 2);
		server.sync;
		// Record the lung channel and the speech bus, after the character's nodes.
		recorder = { RecordBuf.ar([In.ar(b.controlBus.index), In.ar(b.rig.speechBus.index)], buf, loop: 0, doneAction: 2) }
			.play(server.defaultGroup, addAction: \addToTail);
		server.sync;
		b.addDependant({ |who, what, g| if(what == \group) { group = g } });
		b.say("This sentence is spoken on one breath.");
		cond.waitFor(12, { b.speaking.not and: { group.notNil } });
		2.wait;
		buf.loadToFloatArray(action: { |array| data = array; cond.signalAll });
		cond.waitFor(20, { data.notNil });
		this.assert(data.notNil, "the recording came back");
		if(data.isNil) { b.free; buf.free; ^this };
		lung = data[0, 2 ..];
		speech = data[1, 3 ..];
		// Voiced: at or above -40 dBFS in the file, as the sidecar measures, times the gain.
		threshold = 0.01 * BreathPlanner.speechAmp(b.params.lowLevel) * 0.999;
		voiced = speech.detectIndex { |x| x.abs >= threshold };
		this.assert(voiced.notNil and: { voiced > 24000 }, "the recording holds speech, after an inspiration");
		if(voiced.isNil or: { voiced <= 24000 }) { b.free; buf.free; ^this };
		// The top of the inspiration just before the speech, and where the fall begins.
		peak = (voiced - 24000 .. voiced).maxItem { |i| lung[i] };
		rampStart = (peak + 1 .. lung.size - 1).detect { |i| lung[i] < lung[i - 1] };
		"sync: expiration ramp starts at sample %, first voiced sample at % (% samples apart)"
			.format(rampStart, voiced, voiced - rampStart).postln;
		this.assertEquals(voiced div: 64, rampStart div: 64, "the first voiced sample is in the control block of the ramp's start");
		// The ramp reaches its bottom (rest, less any air debt the group leaves) on the last
		// voiced sample, within a control block; quiet breathing never goes lower.
		lastVoiced = speech.size - 1 - speech.reverse.detectIndex { |x| x.abs >= threshold };
		bottom = lung.copyRange(rampStart, lung.size - 1).minItem;
		rampEnd = (rampStart .. lung.size - 1).detect { |i| lung[i] <= (bottom + 1e-6) };
		"sync: ramp ends at %, last voiced sample at %".format(rampEnd, lastVoiced).postln;
		// The ramp counts its samples (BreathPlanner.lungMessage): it ends on the speech's last
		// voiced sample, give or take the sample the last voiced one is found at.
		this.assert((rampEnd - lastVoiced).abs <= 64, "the ramp ends with the speech, within a block (% samples apart)".format(rampEnd - lastVoiced));
		this.assertFloatEquals(lung[peak], group[\volume], "the lung rose to the planned volume", 0.001);
		b.free;
		buf.free;
	}

	// MIRROR.md: `freed` is a client's last status event, and nothing follows it (issue 24 item 14).
	test_aClientHearsFreedLast {
		var b = this.character(\leaver), cond = CondVar.new, heard = List.new, listener;
		if(b.isNil) { ^this };
		listener = OSCFunc({ |msg| heard.add(msg[1].asSymbol); cond.signalAll }, '/breather/leaver/status');
		b.addClient(NetAddr("127.0.0.1", NetAddr.langPort));
		b.free;
		cond.waitFor(2, { heard.notEmpty });
		0.3.wait;  // anything sent after it would be here by now
		listener.free;
		this.assertEquals(heard.asArray, [\freed], "the client heard `freed`, and nothing after it");
	}

	test_aChangeOfParametersAppliesFromTheNextGroup {
		var b = this.character(\changer), cond = CondVar.new, groups = List.new, changed = false;
		var text = "The first breath group is spoken with the default budget of about fourteen syllables, "
			"and then every later one must be much shorter, since the budget drops to four syllables right away.";
		if(b.isNil) { ^this };
		b.style = \paper;  // its groups keep to the budget exactly; reading may go up to twice it
		b.addDependant({ |who, what, g|
			if(what == \group) {
				groups.add(g);
				if(changed.not) { changed = true; b.set(\lengthUtterance, 4, \urgencyLimit, 0) };
			};
			cond.signalAll;
		});
		b.say(text);
		cond.waitFor(90, { b.speaking.not and: { groups.notEmpty } });
		this.assert(groups.first[\syllables] >= 10, "the first group had the old budget (%)".format(groups.first[\syllables]));
		this.assert(groups.size > 5, "the rest came in many short groups (%)".format(groups.size));
		groups[1..].do { |g| this.assert(g[\syllables] <= 7, "% has the new budget".format(g[\spoken].quote)) };
		this.assertEquals(BreatherTestSupport.joinGroups(groups), text, "nothing lost or doubled by the re-request");
		b.free;
	}

	test_freeReturnsTheServerToWhereItWas {
		var before, after, b;
		if(server.isNil) { ^this.failed(thisMethod, "no server") };
		1.5.wait;  // what earlier tests freed is gone from the server by now
		before = BreatherTestSupport.counts(server);
		b = this.character(\counted);
		if(b.isNil) { ^this };
		BreatherTestSupport.speak(b, "A short line, to use a buffer or two.");
		b.free;
		1.5.wait;  // the server answers /status with what it holds then
		after = BreatherTestSupport.counts(server);
		this.assertEquals(after[\synths], before[\synths], "as many synths as before");
		this.assertEquals(after[\groups], before[\groups], "as many groups as before");
		this.assertEquals(after[\nextBus], before[\nextBus], "the buses are free again");
		this.assertEquals(after[\nextBuffer], before[\nextBuffer], "the buffers are free again");
	}

	test_breathSoundsChangeLiveAndTheOldBuffersGo {
		var b = this.character(\sounding), folder, before, result;
		if(b.isNil) { ^this };
		folder = Platform.defaultTempDir +/+ "breather-live-sounds-%".format(UniqueID.next);
		File.mkdir(folder);
		("cp" + (BreathSounds.default.folder +/+ "nose-01.wav").shellQuote + (folder +/+ "nose-a.wav").shellQuote).unixCmdGetStdOut;
		("cp" + (BreathSounds.default.folder +/+ "mouth-02.wav").shellQuote + (folder +/+ "mouth-a.wav").shellQuote).unixCmdGetStdOut;
		before = b.rig.buffers.collect(_.bufnum);
		this.assertEquals(before.size, 16, "the default set: 16 takes on the server");
		b.breathSounds = folder;
		2.wait;  // the character loads them in a Routine of its own
		this.assertEquals(b.rig.buffers.size, 2, "the new set: 2 takes");
		this.assert(b.rig.buffers.collect(_.bufnum).sect(before).isEmpty, "in new buffers");
		result = BreatherTestSupport.speak(b, "A breath from the new takes.");
		this.assert(result[\finished] and: { result[\groups].size >= 1 }, "and it speaks with them");
		this.assertException({ b.breathSounds = folder +/+ "nowhere" }, Error, "a folder that will not do throws");
		this.assertEquals(b.breathSounds.folder, folder.standardizePath, "and changes nothing");
		("rm -rf" + folder.shellQuote).unixCmdGetStdOut;
		b.free;
		// The old takes are freed after the longest breath that may read them.
		(BreathPlanner.maxBreathSeconds + 1).wait;
	}

	test_badCallsAreRefusedAndChangeNothing {
		var b = this.character(\careful);
		if(b.isNil) { ^this };
		this.assertException({ b.say(nil) }, Error, "say(nil) is refused");
		this.assertException({ b.say(42) }, Error, "say(42) is refused");
		this.assertException({ b.say(\hello) }, Error, "a Symbol is not a text");
		this.assertException({ b.set(\noSuchParameter, 1) }, Error, "an unknown parameter is refused");
		this.assertException({ b.set(\capacityLung, 80, \oops, 1) }, Error, "a bad pair refuses the whole call");
		this.assertEquals(b.params[\capacityLung], 60, "and nothing changed");
		b.set(\capacityLung, 900);
		this.assertEquals(b.params[\capacityLung], 200, "out of range is clipped");
		this.assertException({ b.addClient(42) }, Error, "a client is a NetAddr");
		this.assertException({ b.frameRate = -5 }, Error, "a frame rate is positive");
		this.assertException({ Breather(server, \careful, sidecarPort: port) }, Error, "two characters cannot share a name");
		this.assertException({ Breather(server, "no spaces") }, Error, "a name is OSC-safe");
		this.assertException({ Breather(server, \p, 42) }, Error, "params are a BreathParams");
		this.assert(b.ready and: { b.state == \idle }, "the character is unharmed");
		b.free;
		this.assertException({ b.say("too late") }, Error, "a freed character says so");
	}

	test_eachClientHasAFormatAndBadOnesChangeNothing {
		var b = this.character(\formats), a = NetAddr("127.0.0.1", 47001), vr;
		if(b.isNil) { ^this };
		b.addClient(a, \vmc, (blend: \arkit));
		this.assertEquals(b.mirror.formatOf(a).format, \vmc, "a client in the VMC format");
		this.assertEquals(b.mirror.formatOf(a).tables[\blend].first[\to], "jawOpen", "with its own blendshapes");
		this.assertException({ b.addClient(a, \midi) }, Error, "an unknown format is refused");
		this.assertException({ b.addClient(a, \vmc, (blend: [(from: \lungs, to: "A")])) }, Error, "a bad mapping is refused");
		this.assertException({ b.addClient(nil) }, Error, "the breather format has no default port");
		this.assertEquals(b.clients, [a], "and nothing changed");
		this.assertEquals(b.mirror.formatOf(a).tables[\blend].first[\to], "jawOpen", "not even the client's table");
		b.addClient(a);
		this.assertEquals(b.mirror.formatOf(a).format, \breather, "adding it again gives it another format");
		vr = b.addClient(nil, \vrchat);
		this.assertEquals([vr.ip, vr.port], ["127.0.0.1", 9000], "VRChat, by default to 127.0.0.1:9000");
		this.assertEquals(b.clients.size, 2, "two clients");
		b.removeClient(vr);
		this.assertEquals(b.clients, [a], "one removed");
		b.free;
	}

	test_severalCharactersShareServerAndSidecar {
		var ada = this.character(\ada2), bob = this.character(\bob2), cond = CondVar.new, done = 0, texts, results = ();
		if(ada.isNil or: { bob.isNil }) { ada !? _.free; bob !? _.free; ^this };
		this.assert(ada.controlBus.index != bob.controlBus.index, "each has its own buses");
		this.assert(ada.sidecar === bob.sidecar, "they share one sidecar");
		texts = (ada2: "I am Ada, and I speak first. Then I wait.", bob2: "I am Bob. I speak at the same time as Ada does.");
		[ada, bob].do { |b|
			Routine {
				results[b.name] = BreatherTestSupport.speak(b, texts[b.name]);
				done = done + 1;
				cond.signalAll;
			}.play(SystemClock);
		};
		cond.waitFor(60, { done == 2 });
		[ada, bob].do { |b|
			this.assertEquals(BreatherTestSupport.joinGroups(results[b.name][\groups]), texts[b.name],
				"% said all of its own text, and only that".format(b.name));
		};
		ada.free;
		bob.free;
	}
}
