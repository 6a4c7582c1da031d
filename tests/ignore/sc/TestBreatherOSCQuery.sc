/*
BreatherOSCQuery without a server or a process: its JSON, its refusal of bad ports, and the
value ranges it publishes (BreatherMapping.valueSpecs) against the constants that bound them.
The live publication is tested end to end in tests/python/test_oscquery_e2e.py.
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
}
