/*
BreatherOSCQuery without a server: its JSON, its refusal of bad ports, the value ranges it
publishes (BreatherMapping.valueSpecs) against the constants that bound them, and its process
(for a stand-in character) killed from outside and started again. The live publication is
tested end to end in tests/python/test_oscquery_e2e.py.
*/
TestBreatherOSCQuery : UnitTest {

	test_jsonOfEventsArraysStringsAndNumbers {
		var json = BreatherJSON.write((b: [1, 2.5, inf, -inf, nil, true, false], a: "say \"hi\"\\", c: \sym));
		this.assertEquals(json, "{\"a\": \"say \\\"hi\\\"\\\\\", \"b\": [1, 2.5, null, null, null, true, false], \"c\": \"sym\"}",
			"keys sorted, strings escaped, infinities as null");
		this.assertEquals(BreatherJSON.write("tab\there"), "\"tab\\u0009here\"", "control characters escaped");
	}

	test_badPortsAreRefused {
		[0, 65536, -1, "9000", 9000.5, nil].do { |port|
			var error;
			try { BreatherOSCQuery.checkPort(port) } { |e| error = e };
			this.assert(error.notNil and: { error.errorString.contains("1..65535") }, "% is refused with the range".format(port.asCompileString));
		};
		this.assertEquals(BreatherOSCQuery.checkPort(9010), 9010, "a port is taken");
	}

	test_valueSpecsComeFromTheirBounds {
		var specs = BreatherMapping.valueSpecs, full = BreatherMapping.fullBreath;
		this.assertEquals(specs.keys.asArray.sort, BreatherMirror.valueNames.copy.sort, "one spec per value");
		this.assertFloatEquals(specs[\lung].minval, BreathPlanner.maxDebt.neg, "the lung down to the deepest debt");
		this.assertFloatEquals(specs[\lung].maxval, BreathPlanner.volumeRange[1], "and up to the largest breath");
		this.assertFloatEquals(specs[\neck].maxval, BreathPlanner.volumeRange[1] / full * BreathParams.specs[\amplitudeNeckMotion].maxval,
			"the neck: a full lung's worth of its largest amplitude");
		this.assertEquals(specs[\neck].units, "angle.degree", "in degrees");
		this.assertEquals(specs[\state].maxval, BreatherProtocol.stateNames.size - 1, "the state's codes");
	}

	test_aServerKilledFromOutsideIsReportedAndStartedAgainOnItsPort {
		// A stand-in for a Breather: what BreatherOSCQuery asks of its character.
		var character = (name: \oscquerytest, frameRate: 60, freed: false, removed: 0,
			addClient: {}, removeClient: { |self| self.removed = self.removed + 1 });
		var port = 47000 + 1000.rand, published, first, server, deadline;
		published = BreatherOSCQuery(character, port);
		first = published.pid;
		1.wait;  // it is serving
		// The Python process itself, below the shell that reports how it ended.
		server = "pgrep -P %".format(first).unixCmdGetStdOut.split($\n).reject(_.isEmpty);
		this.assertEquals(server.size, 1, "the server runs below its shell");
		["kill", "-KILL", server[0]].unixCmd(postOutput: false);
		deadline = SystemClock.seconds + 10;
		while { (published.restarts < 1 or: { published.pid.isNil }) and: { SystemClock.seconds < deadline } } {
			0.1.wait
		};
		this.assert(published.lastExit.notNil and: { published.lastExit.contains("killed by signal 9 (SIGKILL)") },
			"the kill is reported as what it was, not as a clean exit: %".format(published.lastExit));
		this.assertEquals(published.restarts, 1, "it is started again");
		this.assert(published.pid.notNil and: { published.pid != first }, "a new process");
		this.assertEquals(published.port, port, "on the same port");
		this.assertEquals(character.removed, 0, "its mirror client stays");
		published.free;
		this.assertEquals(BreatherOSCQuery.exitCause(2), "exit code 2; see its message above", "other codes as they are");
		this.assertEquals(BreatherOSCQuery.exitCause(128 + 15), "killed by signal 15 (SIGTERM)", "each signal by its name");
		this.assertEquals(BreatherOSCQuery.exitCause(128 + 30), "killed by signal 30", "or its number");
	}

	test_theShellPassesOnSIGTERMAndGivesTheStatusBack {
		var run = { |script, signal|
			var cond = CondVar.new, code, pid;
			pid = ["/bin/sh", "-c", BreatherOSCQuery.shellScript, "/bin/sh", "-c", script].unixCmd({ |c| code = c; cond.signalAll }, false);
			signal !? { 0.5.wait; ["kill", "-" ++ signal, pid.asString].unixCmd(postOutput: false) };
			cond.waitFor(10, { code.notNil });
			code
		};
		this.assertEquals(run.("exit 3"), 3, "a status as it is");
		this.assertEquals(run.("kill -9 $$"), 128 + 9, "a signal as 128 + its number");
		this.assertEquals(run.("sleep 20 & s=$!; trap 'kill $s; exit 4' TERM; wait", \TERM), 4,
			"SIGTERM reaches the process, whose own status comes back");
	}
}
