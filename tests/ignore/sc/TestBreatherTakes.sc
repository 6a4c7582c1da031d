/*
Breath takes shared on one real scsynth (a private server on JACK) with the real sidecar:
characters that play the same set share one loaded copy (BreatherTakes), one with a folder
of its own loads it once for everyone who names that folder, and freeing one character
leaves the others' takes loaded and playing; the last one out frees them.
*/
TestBreatherTakes : BreatherTest {
	classvar server, port;

	*setUpClass {
		server = BreatherTestSupport.bootPrivateServer(\breatherTestTakes);
		port = BreatherTestSupport.freeUdpPort;
	}

	*tearDownClass {
		BreatherSidecar.forPort(port).free;
		BreatherTestSupport.quitServer(server);
	}

	character { |name| ^super.character(server, name, port) }

	// A folder of two takes copied from the default set.
	ownFolder {
		var folder = Platform.defaultTempDir +/+ "breather-takes-%".format(UniqueID.next);
		File.mkdir(folder);
		("cp" + (BreathSounds.default.folder +/+ "nose-01.wav").shellQuote + (folder +/+ "nose-a.wav").shellQuote).unixCmdGetStdOut;
		("cp" + (BreathSounds.default.folder +/+ "mouth-02.wav").shellQuote + (folder +/+ "mouth-a.wav").shellQuote).unixCmdGetStdOut;
		^folder
	}

	// The frames the server holds in each buffer now (0 for a freed one), asked with /b_query.
	framesOnServer { |bufnums|
		var cond = CondVar.new, got = IdentityDictionary.new, func;
		// One /b_info for them all: bufnum, frames, channels, sample rate for each.
		func = OSCFunc({ |msg| msg[1..].clump(4).do { |q| got[q[0]] = q[1] }; cond.signalAll }, '/b_info', server.addr);
		server.listSendMsg([\b_query] ++ bufnums);
		cond.waitFor(5, { got.size == bufnums.size });
		func.free;
		^bufnums.collect { |n| got[n] }
	}

	test_charactersOnOneServerShareOneSetOfTakes {
		var crowd, before, bufnums, sets;
		if(server.isNil) { ^this.failed(thisMethod, "no server") };
		before = BreatherTestSupport.counts(server);
		crowd = (1..6).collect { |i| this.character("crowd%".format(i).asSymbol) };
		if(crowd.any(_.isNil)) { ^this };
		sets = BreatherTakes.on(server);
		this.assertEquals(sets.size, 1, "six characters with the default sounds: one set on the server");
		this.assertEquals(sets.first.users, 6, "counted six times");
		bufnums = crowd.collect { |b| b.rig.buffers.collect(_.bufnum) };
		this.assert(bufnums.every(_ == bufnums.first), "every character plays the same buffers");
		this.assertEquals(BreatherTestSupport.counts(server)[\nextBuffer] - before[\nextBuffer], bufnums.first.size,
			"one set's buffers taken, not six");
		crowd.do(_.free);
		1.wait;
		this.assert(BreatherTakes.on(server).isEmpty, "the last one out forgets the set");
		this.assertEquals(this.framesOnServer(bufnums.first).asSet, Set[0], "and the server frees its buffers");
	}

	test_anOwnFolderIsLoadedOnceForAllWhoNameIt {
		var folder = this.ownFolder, a = this.character(\ownA), b = this.character(\ownB), c = this.character(\plain);
		var own;
		if([a, b, c].any(_.isNil)) { ^this };
		a.breathSounds = folder;
		b.breathSounds = folder;
		2.wait;  // each character loads in a Routine of its own
		own = BreatherTakes.on(server).detect { |set| set.sounds.folder == folder.standardizePath };
		this.assert(own.notNil and: { own.users == 2 }, "the folder is one set, with two users: %".format(own));
		this.assertEquals(a.rig.buffers.collect(_.bufnum), b.rig.buffers.collect(_.bufnum), "the two share its buffers");
		this.assert(c.rig.buffers.collect(_.bufnum).sect(a.rig.buffers.collect(_.bufnum)).isEmpty,
			"the character with the default sounds keeps the default set");
		this.assertEquals(BreatherTakes.on(server).size, 2, "two sets on the server");
		[a, b, c].do(_.free);
		("rm -rf" + folder.shellQuote).unixCmdGetStdOut;
		// The default takes a and b let go of are freed after the longest breath that may read them.
		(BreathPlanner.maxBreathSeconds + 1).wait;
		this.assert(BreatherTakes.on(server).isEmpty, "all sets gone once their users are");
	}

	test_freeingOneLeavesTheOthersPlaying {
		var a = this.character(\stays), b = this.character(\goes), cond = CondVar.new, groups = List.new, states = List.new;
		var bufnums, text = "The others go on breathing, each breath taken from the same takes as before, "
			"while one of them leaves the room, and then they go on talking for a while longer.";
		if([a, b].any(_.isNil)) { ^this };
		bufnums = a.rig.buffers.collect(_.bufnum);
		a.addDependant({ |who, what, arg1|
			if(what == \group) { groups.add(arg1) };
			if(what == \state) { states.add(arg1) };
			cond.signalAll
		});
		a.say(text);
		cond.waitFor(20, { groups.notEmpty });
		b.free;
		(BreathPlanner.maxBreathSeconds + 1).wait;
		this.assertEquals(BreatherTakes.on(server).first.users, 1, "the set is still held by the one that stays");
		this.assert(this.framesOnServer(bufnums).every { |n| n.notNil and: { n > 0 } }, "its buffers are still loaded");
		cond.waitFor(60, { a.speaking.not and: { a.state == \idle } });
		this.assertEquals(BreatherTestSupport.joinGroups(groups), text, "it spoke the whole text, every word once");
		this.assert(states.count(_ == \inspiration) >= 2, "breathing in after the other left (%)".format(states));
		this.assertEquals(a.holds, 0, "without a hold");
		a.free;
	}

	// And once per boot: the first after a boot sends the SynthDefs, the others wait for it.
	test_aCrowdStartingAtOnceSendsTheSynthDefsOnce {
		var fresh, before, crowd, cond = CondVar.new, booted = false;
		fresh = BreatherTestSupport.bootPrivateServer(\breatherTestTakesDefs);
		if(fresh.isNil) { ^this.failed(thisMethod, "the server did not boot") };
		before = BreatherSynthDefs.sends;
		crowd = 3.collect { |i| this.keep(Breather(fresh, "defs%".format(i).asSymbol, sidecarPort: port)) };
		crowd.do { |b| BreatherTestSupport.waitForStart(b) };
		this.assert(crowd.every(_.ready), "all three started: %".format(crowd.collect(_.status)));
		this.assertEquals(BreatherSynthDefs.sends - before, 1, "and the SynthDefs were sent once");
		this.tearDown;
		// The same Server, booted again: a new server process, which has none of them.
		fresh.quit({ cond.signalAll }, { cond.signalAll });
		cond.waitFor(10, { fresh.serverRunning.not });
		fresh.waitForBoot({ booted = true; cond.signalAll });
		cond.waitFor(20, { booted });
		if(booted.not) { BreatherTestSupport.quitServer(fresh); ^this.failed(thisMethod, "the server did not boot again") };
		before = BreatherSynthDefs.sends;
		crowd = [this.keep(Breather(fresh, \defsAgain, sidecarPort: port))];
		BreatherTestSupport.waitForStart(crowd[0]);
		this.assert(crowd[0].ready, "after a reboot a character starts");
		this.assertEquals(BreatherSynthDefs.sends - before, 1, "and sends them again, to the new server process");
		this.tearDown;
		BreatherTestSupport.quitServer(fresh);
	}

	test_aServerWithTooFewBusesSaysSo {
		var small, b;
		// Room for one character's buses (after the two outputs) and not a second's.
		small = BreatherTestSupport.bootPrivateServer(\breatherTestTakesSmall, configure: { |options|
			options.numAudioBusChannels = 2 + BreatherRig.audioChannels + 1
		});
		if(small.isNil) { ^this.failed(thisMethod, "the small server did not boot") };
		b = this.keep(BreatherTestSupport.character(small, \first, port));
		this.assert(b.notNil, "one character fits");
		b = Breather(small, \second, sidecarPort: port);
		this.keep(b);
		BreatherTestSupport.waitForStart(b);
		this.assertEquals(b.status, \failed, "a second does not");
		this.assert(b.failure.asString.contains("numAudioBusChannels"), "and says why: %".format(b.failure));
		this.tearDown;
		BreatherTestSupport.quitServer(small);
	}
}
