/*
BreatherParentWatch without exiting: why it would end a take's sclang (a stop file, a parent
gone) and when it would not. Its exit is tested end to end in tests/python/test_signals.py.
*/
TestBreatherParentWatch : UnitTest {

	test_aProcessIsSeenWhileItRuns {
		var pid = ["sleep", "30"].unixCmd(postOutput: false), deadline;
		this.assert(BreatherParentWatch.processExists(thisProcess.pid), "sclang itself exists");
		this.assert(BreatherParentWatch.processExists(pid), "a process it started exists");
		thisProcess.platform.killProcessByID(pid);
		deadline = Main.elapsedTime + 5;
		while { BreatherParentWatch.processExists(pid) and: { Main.elapsedTime < deadline } } { 0.05.wait };
		this.assert(BreatherParentWatch.processExists(pid).not, "and not once it is gone");
	}

	test_whyATakeEnds {
		var file = Platform.defaultTempDir +/+ "breather-parent-watch-%".format(UniqueID.next);
		var watch = BreatherParentWatch(thisProcess.pid, file), orphan;
		this.assertEquals(watch.why, nil, "a living parent and no stop file: it goes on");
		File.use(file, "w", { |f| f.write("") });
		this.assertEquals(watch.why, "the take was stopped", "the stop file ends it");
		File.delete(file);
		watch.stop;
		orphan = BreatherParentWatch(2147483646, nil);
		this.assert(orphan.why.notNil and: { orphan.why.contains("2147483646") and: { orphan.why.contains("gone") } },
			"a parent gone ends it: %".format(orphan.why));
		orphan.stop;
		this.assert(BreatherParentWatch.fromEnvironment.isNil or: { "BREATHER_PARENT_PID".getenv.notNil },
			"no watch when the environment asks for none");
	}
}
