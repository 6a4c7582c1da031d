// Runs the UnitTest classes defined under BREATHER_TESTS_DIR, one method at a time, and
// exits 0 when all passed. A test method passes when it made no failed assertion and
// threw no error. A method that hangs past its limit ends the run with a failure.
(
var testsDir = "BREATHER_TESTS_DIR".getenv;
var wanted = "BREATHER_TEST_CLASSES".getenv.split($ ).reject(_.isEmpty).collect(_.asSymbol);
// BREATHER_TEST_METHODS: only these methods (names, space-separated), to repeat one test.
var wantedMethods = ("BREATHER_TEST_METHODS".getenv ? "").split($ ).reject(_.isEmpty).collect(_.asSymbol);
var methodLimit = ("BREATHER_TEST_METHOD_TIMEOUT".getenv ? "180").asFloat;
var passed = 0, failed = 0, failedNames = List.new;
var finish = { |extra|
	extra !? { extra.postln };
	failedNames.do { |n| "FAILED: %".format(n).postln };
	"\n% passed, % failed".format(passed, failed).postln;
	(if(failed == 0) { 0 } { 1 }).exit;
};
var classes;

if(\Breather.asClass.isNil) {
	"sclang tests: class Breather is missing: the class library did not compile".postln;
	"0 passed, 1 failed".postln;
	3.exit;
};

classes = UnitTest.allSubclasses.select { |c|
	c.filenameSymbol.asString.beginsWith(testsDir)
	and: { c.name.asString.beginsWith("Test") }
	and: { wanted.isEmpty or: { wanted.includes(c.name) } }
}.sort { |a, b| a.name < b.name };

if(classes.isEmpty) { finish.("sclang tests: no test class found in %".format(testsDir)); };

UnitTest.passVerbosity = UnitTest.brief;
Routine {
	UnitTest.reset;
	classes.do { |cls|
		var methods = cls.findTestMethods.sort { |a, b| a.name < b.name }
			.select { |m| wantedMethods.isEmpty or: { wantedMethods.includes(m.name) } };
		var setUpOk = true;
		"RUNNING UNIT TEST '%'".format(cls.name).postln;
		try { cls.setUpClass } { |err|
			setUpOk = false;
			"ERROR in %.setUpClass: %".format(cls.name, err.errorString).postln;
		};
		methods.do { |method|
			var name = "%:%".format(cls.name, method.name);
			var before = UnitTest.failures.size;
			var errored = false, done = false;
			var watchdog = Routine {
				methodLimit.wait;
				if(done.not) {
					failed = failed + 1;
					failedNames.add(name);
					finish.("TIMEOUT: % did not finish within % s".format(name, methodLimit));
				};
			}.play(SystemClock);
			if(setUpOk) {
				var test = cls.new;
				try { test.runTestMethod(method, false) } { |err|
					errored = true;
					"ERROR in %: %".format(name, err.errorString).postln;
					err.reportError;
					// runTestMethod skips tearDown when the test throws: free what it left.
					try { test.tearDown } { |err2| "ERROR in %:tearDown: %".format(name, err2.errorString).postln };
				};
			} { errored = true };
			done = true;
			watchdog.stop;
			if(errored or: { UnitTest.failures.size > before }) {
				failed = failed + 1; failedNames.add(name);
			} {
				passed = passed + 1;
			};
		};
		try { cls.tearDownClass } { |err|
			"ERROR in %.tearDownClass: %".format(cls.name, err.errorString).postln;
			failed = failed + 1; failedNames.add("%:tearDownClass".format(cls.name));
		};
	};
	finish.value;
}.play(AppClock);
)
