/*
Breather when things go wrong: a sidecar killed mid-text, a sidecar too slow for the
inspiration, Cmd-. while speaking.
*/
TestBreatherLifecycle : BreatherTest {
	classvar server;

	*setUpClass { server = BreatherTestSupport.bootPrivateServer(\breatherTestLifecycle) }

	*tearDownClass { BreatherTestSupport.quitServer(server) }

	test_sidecarKilledMidTextResumesAtTheRightWord {
		var port = BreatherTestSupport.freeUdpPort, b, sidecar, cond = CondVar.new, groups = List.new, killed = false;
		var text = "One morning the baker opened his shop. The street was empty_ and the bread was warm. "
			"A cat walked past the window. It stopped, looked in, and walked on. Then a girl came in "
			"and asked for two rolls. He gave her three. She laughed and ran out into the rain.";
		if(server.isNil) { ^this.failed(thisMethod, "no server") };
		b = this.keep(BreatherTestSupport.character(server, \survivor, port, BreathParams(\lengthUtterance, 7)));
		this.assert(b.notNil, "the character is ready");
		if(b.isNil) { ^this };
		sidecar = b.sidecar;
		this.assert(sidecar.pid.notNil, "the character started its own sidecar");
		b.addDependant({ |who, what, g|
			if(what == \group) {
				groups.add(g);
				if(groups.size == 2 and: { killed.not }) {
					killed = true;
					thisProcess.platform.killProcessByID(sidecar.pid);
				};
			};
			cond.signalAll;
		});
		b.say(text);
		cond.waitFor(120, { b.speaking.not and: { b.state == \idle } and: { groups.notEmpty } });
		this.assert(killed, "the sidecar was killed mid-text");
		this.assert(sidecar.restarts >= 1, "and started again (% restarts)".format(sidecar.restarts));
		this.assertEquals(BreatherTestSupport.joinGroups(groups), text, "no word was lost or spoken twice");
		"recovery: % groups, % held breaths, % late".format(groups.size, b.holds, b.lateGroups).postln;
		b.free;
		sidecar.free;
	}

	// A sidecar stopped (SIGSTOP) holds its port and takes no SIGTERM: the watcher kills it and
	// starts a new one, which binds the port, and the text goes on (issue 24, item 3).
	test_aStoppedSidecarIsKilledAndReplaced {
		var port = BreatherTestSupport.freeUdpPort, b, sidecar, stopped, cond = CondVar.new, groups = List.new;
		var text = "The first line is said before the stop. The second one comes after it, from a new sidecar.";
		if(server.isNil) { ^this.failed(thisMethod, "no server") };
		b = this.keep(BreatherTestSupport.character(server, \stopped, port, BreathParams(\lengthUtterance, 7)));
		this.assert(b.notNil, "the character is ready");
		if(b.isNil) { ^this };
		sidecar = b.sidecar;
		stopped = sidecar.pid;
		b.addDependant({ |who, what, g| if(what == \group) { groups.add(g) }; cond.signalAll });
		["kill", "-STOP", stopped.asString].unixCmd(postOutput: false);
		b.say(text);
		cond.waitFor(60, { b.speaking.not and: { b.state == \idle } and: { groups.notEmpty } });
		this.assert(sidecar.restarts >= 1, "the watcher replaced it (% restarts)".format(sidecar.restarts));
		this.assert(sidecar.pid.notNil and: { sidecar.pid != stopped }, "with a new process");
		this.assertEquals(("kill -0 % 2>/dev/null; echo $?".format(stopped)).unixCmdGetStdOut.stripWhiteSpace, "1",
			"the stopped one is gone");
		this.assertEquals(BreatherTestSupport.joinGroups(groups), text, "and the text was said whole");
		b.free;
		sidecar.free;
	}

	// A sidecar that answers again before it is replaced is kept: stopped for 1.5 s (two
	// missed pings), it is given dyingLimit more, and continues.
	test_aSidecarThatAnswersAgainIsKept {
		var port = BreatherTestSupport.freeUdpPort, b, sidecar, paused, result;
		if(server.isNil) { ^this.failed(thisMethod, "no server") };
		b = this.keep(BreatherTestSupport.character(server, \paused, port));
		this.assert(b.notNil, "the character is ready");
		if(b.isNil) { ^this };
		sidecar = b.sidecar;
		paused = sidecar.pid;
		["kill", "-STOP", paused.asString].unixCmd(postOutput: false);
		(sidecar.pingInterval * (sidecar.missesBeforeRestart + 0.5)).wait;
		["kill", "-CONT", paused.asString].unixCmd(postOutput: false);
		(BreatherSidecar.dyingLimit + 1).wait;
		this.assertEquals(sidecar.restarts, 0, "not replaced");
		this.assertEquals(sidecar.pid, paused, "the same process");
		result = BreatherTestSupport.speak(b, "Hello again. It answers.", 30);
		this.assert(result[\finished], "and it speaks");
		b.free;
		sidecar.free;
	}

	// The last character's free stops the sidecar it started; one made at once must not take
	// the pong of that process, still on its way out, for a living sidecar's (it then waited
	// for the watcher to restart it, about 3 s, and held its first breath).
	test_aCharacterMadeAsAnotherIsFreedStartsItsOwnSidecar {
		var port = BreatherTestSupport.freeUdpPort, first, second, firstPid, result;
		if(server.isNil) { ^this.failed(thisMethod, "no server") };
		first = BreatherTestSupport.character(server, \leaving, port);
		this.assert(first.notNil, "the first character is ready");
		if(first.isNil) { ^this };
		firstPid = first.sidecar.pid;
		first.free;
		second = this.keep(BreatherTestSupport.character(server, \arriving, port));
		this.assert(second.notNil, "one made at once starts");
		if(second.isNil) { ^this };
		this.assert(second.sidecar.pid.notNil and: { second.sidecar.pid != firstPid },
			"with a sidecar of its own (pid % after %)".format(second.sidecar.pid, firstPid));
		result = BreatherTestSupport.speak(second, "Hello there. A short line to say.", 30);
		this.assert(result[\finished], "it speaks");
		this.assertEquals(second.holds, 0, "without holding its first breath");
		this.assertEquals(second.sidecar.restarts, 0, "and without waiting for the watcher to restart the sidecar");
	}

	test_aSlowSidecarMakesTheCharacterHoldItsBreath {
		var port = BreatherTestSupport.freeUdpPort, b, result;
		var pythonPath = "BREATHER_ROOT".getenv +/+ "tests/python";
		var cache = Platform.defaultTempDir +/+ "breather-slow-%".format(port);
		if(server.isNil) { ^this.failed(thisMethod, "no server") };
		"PYTHONPATH".setenv(pythonPath);
		// A cache of its own, so that every render is slow.
		BreatherSidecar.extraArgs = ["--tts-engine", "fake_engines:SlowEngine", "--cache", cache];
		b = this.keep(BreatherTestSupport.character(server, \slow, port, BreathParams(\lengthUtterance, 6)));
		BreatherSidecar.extraArgs = [];
		this.assert(b.notNil, "the character is ready");
		if(b.isNil) { ^this };
		result = BreatherTestSupport.speak(b, "Slow answers come late. The second one is asked for in time, while the first is spoken.", 60);
		this.assert(result[\states].includes(\hold), "it held its breath: %".format(result[\states]));
		this.assert(b.holds >= 1, "and counted it (% holds)".format(b.holds));
		this.assert(b.lateGroups >= 1, "the first inspiration began on an estimate (% late)".format(b.lateGroups));
		this.assert(result[\groups].size >= 2, "the text took several breaths");
		this.assert(b.lateGroups < result[\groups].size, "later groups were fetched in time (% late of %: %)"
			.format(b.lateGroups, result[\groups].size, result[\groups].collect { |g| [g[\spoken], g[\duration]] }));
		this.assertEquals(BreatherTestSupport.joinGroups(result[\groups]),
			"Slow answers come late. The second one is asked for in time, while the first is spoken.", "all was said");
		b.free;
		b.sidecar.free;
		File.deleteAll(cache);
	}

	test_aServerRebootRebuildsTheCharacter {
		var port = BreatherTestSupport.freeUdpPort, b, cond = CondVar.new, quit = false, result;
		if(server.isNil) { ^this.failed(thisMethod, "no server") };
		b = this.keep(BreatherTestSupport.character(server, \phoenix, port));
		this.assert(b.notNil, "the character is ready");
		if(b.isNil) { ^this };
		server.quit({ quit = true; cond.signalAll });
		cond.waitFor(10, { quit });
		cond.waitFor(1);
		this.assertEquals(b.status, \offline, "with the server gone, the character is offline");
		this.assert(b.ready.not, "and not ready");
		server.boot;
		cond.waitFor(40, { b.ready });
		this.assert(b.ready, "after the boot it is ready again");
		this.assert(b.rig.control.notNil, "with its nodes built anew");
		result = BreatherTestSupport.speak(b, "I am back, after a reboot.");
		this.assertEquals(BreatherTestSupport.joinGroups(result[\groups]), "I am back, after a reboot.", "and it speaks");
		b.free;
		b.sidecar.free;
	}

	test_cmdPeriodRebuildsTheCharacter {
		var port = BreatherTestSupport.freeUdpPort, b, cond = CondVar.new, result, frames = 0, watcher;
		if(server.isNil) { ^this.failed(thisMethod, "no server") };
		b = this.keep(BreatherTestSupport.character(server, \sturdy, port));
		this.assert(b.notNil, "the character is ready");
		if(b.isNil) { ^this };
		b.say("This will be cut short by Cmd-period, as a performer would do it.");
		cond.waitFor(1.5);
		CmdPeriod.run;
		cond.waitFor(1.5);
		this.assertEquals(b.state, \idle, "after Cmd-. it breathes quietly");
		this.assert(b.speaking.not, "and has nothing left to say");
		this.assert(b.rig.control.notNil and: { b.rig.group.notNil }, "its nodes were built again");
		watcher = { |who, what| if(what == \frame) { frames = frames + 1 } };
		b.mirror.addDependant(watcher);
		cond.waitFor(1);
		b.mirror.removeDependant(watcher);
		this.assert(frames > 30, "the mirror runs again (% frames in 1 s)".format(frames));
		result = BreatherTestSupport.speak(b, "And now it speaks again.");
		this.assertEquals(BreatherTestSupport.joinGroups(result[\groups]), "And now it speaks again.", "it speaks again");
		b.free;
		b.sidecar.free;
	}
}
