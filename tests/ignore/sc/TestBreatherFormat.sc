/*
BreatherFormat and BreatherMapping, without a server: what each format makes of a frame, the
tables a client can give, and the bad ones refused with a clear Error.
*/
TestBreatherFormat : UnitTest {
	var values;

	// lung thorax abdomen neck nostril mouth state, then jaw viseme visemeNext visemeBlend: a
	// quarter of the way from an "ah" (aa, 10) to an "oo" (ou, 14), the jaw half open.
	setUp { values = [0.2, 0.4, 0.3, 2.0, 0.1, 0.5, 1.0, 0.5, 10, 14, 0.25] }

	// A frame of `values` with the mouth in `viseme` (a name), blending into nothing.
	shaped { |viseme, jaw = 0.5|
		^values.copy.putEach([7, 8, 9, 10], [jaw, BreatherProtocol.visemes.indexOf(viseme), 0, 0])
	}

	refused { |func, words, what|
		var error;
		try { func.value } { |e| error = e };
		this.assert(error.isKindOf(Error), "% is refused".format(what));
		error !? {
			words.do { |w| this.assert(error.errorString.contains(w), "and the message says % (%)".format(w.quote, error.errorString)) }
		};
	}

	test_breatherSendsTheFrameAsItIs {
		var msgs = BreatherFormat(\breather, nil, \ada).frameMessages(7, 1.5, values);
		this.assertEquals(msgs, [['/breather/ada/frame', 7, 1.5] ++ values], "one message, counter, time, values");
		this.assert(BreatherFormat(\breather).sendsEvent(\state), "with the state events");
	}

	test_valuesSendsOneAddressEach {
		var msgs = BreatherFormat(\values, nil, \ada).frameMessages(7, 1.5, values);
		this.assertEquals(msgs.collect(_.first), BreatherMirror.valueNames.collect { |v| "/breather/ada/%".format(v).asSymbol },
			"one address per value");
		this.assertEquals(msgs.collect(_.last), values, "each value as it is");
		this.assert(BreatherFormat(\values).sendsEvent(\group) and: { BreatherFormat(\values).sendsEvent(\state).not },
			"groups go too; the state is a value");
	}

	test_vmcSendsBlendshapesApplyAndBones {
		var msgs = BreatherFormat(\vmc, nil, \ada).frameMessages(7, 1.5, values), chest, q;
		this.assertEquals(msgs.collect(_.first), ('/VMC/Ext/Blend/Val' ! 6) ++ ['/VMC/Ext/Blend/Apply',
			'/VMC/Ext/Bone/Pos', '/VMC/Ext/Bone/Pos'], "blendshapes, apply, bones");
		this.assertEquals(msgs[0..4].collect { |m| m[1] }, ["A", "I", "U", "E", "O"], "the VRM mouth presets");
		// A: the jaw (0.5) times aa's 1.3 and ou's 0.5, blended a quarter: 0.5 × (0.75 × 1.3 + 0.25 × 0.5).
		this.assertFloatEquals(msgs[0][2], 0.55, "A opens with the jaw, blended from aa into ou");
		this.assertFloatEquals(msgs[2][2], 0.225, "U: a quarter of ou's 0.9");
		this.assertFloatEquals(msgs[5][2], 0.5, "Breath is the lung over 0.4");
		this.assertEquals(msgs[5][1], "Breath");
		chest = msgs[7];
		this.assertEquals(chest[1], "Chest", "the chest");
		q = chest[5..8];
		this.assertFloatEquals(q.squared.sum, 1, "a unit quaternion");
		this.assertFloatEquals(2 * atan2(q[0], q[3]).raddeg, -0.8, "turned back 2 degrees a unit of thorax");
		this.assertFloatEquals(2 * atan2(msgs[8][5], msgs[8][8]).raddeg, -2, "the neck by its own degrees");
		this.assert(msgs.flat.select(_.isNumber).every(_.isFloat), "every number a float");
		this.assert(BreatherFormat(\vmc).sendsEvent(\state).not and: { BreatherFormat(\vmc).sendsEvent(\group).not }, "no events");
	}

	test_vrchatParametersStayWithinMinusOneAndOne {
		var msgs = BreatherFormat(\vrchat, nil, \ada).frameMessages(7, 1.5, [9, 9, -9, 99, 9, 9, 3, 9, 99, -9, 9]);
		this.assertEquals(msgs.first.first, '/avatar/parameters/BreatherLung', "avatar parameters");
		this.assert(msgs.every { |m| m[1] >= -1 and: { m[1] <= 1 } }, "clipped to -1..1: %".format(msgs));
		this.assertEquals(BreatherFormat(\vrchat).defaultPort, 9000, "to port 9000 by default");
		this.assertEquals(BreatherFormat(\vmc).defaultPort, 39539, "VMC to 39539");
		this.assertEquals(BreatherFormat(\values).defaultPort, nil, "values has none");
	}

	// The deepest air debt: below rest, the lung, thorax, abdomen and neck are a little below 0.
	// \breather and \values send them as they are, within the ranges MIRROR.md gives
	// (valueSpecs); an avatar's parameters and blendshapes stay within 0..1 (issue 24 item 14).
	test_anAirDebtStaysWithinEachFormatsRanges {
		var specs = BreatherMapping.valueSpecs, names = BreatherMirror.valueNames;
		var low = BreathParams(\amplitudeNeckMotion, BreathParams.specs[\amplitudeNeckMotion].maxval).lowLevel, debt;
		debt = [BreathPlanner.maxDebt.neg, 0, 0, 0, 0, 0, 2, 0, 0, 0, 0];
		debt[1] = debt[0] / BreatherMapping.fullBreath * low[\volumeThorax];
		debt[2] = debt[0] / BreatherMapping.fullBreath * low[\volumeAbdomen];
		debt[3] = debt[0] / BreatherMapping.fullBreath * low[\amplitudeNeckMotion];
		this.assert(debt[0..3].every(_ < 0), "the frame is below rest: %".format(debt[0..3]));
		names.do { |name, i| this.assert(specs[name].minval <= debt[i] and: { debt[i] <= specs[name].maxval },
			"% % within its documented range %..%".format(name, debt[i], specs[name].minval, specs[name].maxval)) };
		this.assertEquals(BreatherFormat(\breather, nil, \ada).frameMessages(1, 0, debt).first[3..], debt, "\\breather: as it is");
		BreatherFormat(\vrchat, nil, \ada).frameMessages(1, 0, debt).do { |m|
			this.assert(m[1].inclusivelyBetween(0, 1), "% is % (0..1)".format(m[0], m[1]))
		};
		BreatherFormat(\vmc, nil, \ada).frameMessages(1, 0, debt).select { |m| m[0] == '/VMC/Ext/Blend/Val' }.do { |m|
			this.assert(m[2].inclusivelyBetween(0, 1), "blendshape % is % (0..1)".format(m[1], m[2]))
		};
	}

	test_aClientsTableReplacesTheDefaultOne {
		var f = BreatherFormat(\vmc, (blend: [(from: \nostril, to: "Flare", scale: 2, offset: 0.1, max: 0.2)]), \ada);
		var msgs = f.frameMessages(1, 0, values);
		this.assertEquals(msgs[0], ['/VMC/Ext/Blend/Val', "Flare", 0.2], "scaled, offset and held at max");
		this.assertEquals(msgs.size, 4, "one blendshape, apply and the default bones");
		f = BreatherFormat(\vmc, (bones: [(from: \thorax, to: "Spine", degrees: 10, axis: [0, 0, 2], rise: [0, 0.1, 0], rest: [0, 1, 0]),
			(from: \abdomen, to: "Spine", degrees: 10, axis: [0, 0, 1])]), \ada);
		msgs = f.frameMessages(1, 0, values);
		this.assertEquals(msgs.size, BreatherMapping.defaults[\blend].size + 2, "the default blendshapes, apply, and two entries on one bone make one message");
		this.assertFloatEquals(msgs.last[3], 1.04, "its position: rest + value × rise");
		this.assertFloatEquals(2 * atan2(msgs.last[7], msgs.last[8]).raddeg, 7, "its turns compose: 4 + 3 degrees about z");
	}

	test_theArkitTable {
		var names = BreatherMapping.arkit.collect { |e| e[\to].asSymbol };
		this.assertEquals(BreatherMapping.arkitNames.size, 52, "all 52 ARKit blendshapes");
		this.assertEquals(BreatherMapping.arkitNames.asSet.size, 52, "each once");
		this.assert(names.every { |n| BreatherMapping.arkitNames.includes(n) }, "the table uses ARKit's names");
		this.assertEquals(names.keep(4), [\jawOpen, \noseSneerLeft, \noseSneerRight, \cheekPuff], "jaw, nostrils, breath");
		this.assertEquals(names.drop(4), [\mouthClose, \mouthPressLeft, \mouthPressRight, \mouthFunnel, \mouthPucker,
			\mouthStretchLeft, \mouthStretchRight, \mouthRollLower, \mouthRollUpper], "then the mouth's shapes");
		this.assertEquals(BreatherFormat(\values, \arkit, \ada).frameMessages(1, 0, values).collect(_.first),
			names.collect { |n| "/breather/ada/%".format(n).asSymbol }, "\\values takes it");
		this.assertEquals(BreatherFormat(\vmc, (blend: \arkit), \ada).frameMessages(1, 0, values)[0][1], "jawOpen", "\\vmc too");
		this.assertEquals(BreatherFormat(\vmc, \arkit, \ada).frameMessages(1, 0, values).size, names.size + 3, "with its default bones");
	}

	test_theMouthTakesItsShapesFromTheVisemes {
		var arkit = BreatherFormat(\values, \arkit, \ada), vrm = BreatherFormat(\vmc, nil, \ada), vrc = BreatherFormat(\vrchat, nil, \ada);
		// name -> value of the messages that send a name's value (the blendshapes, the addresses).
		var sent = { |format, frame|
			format.frameMessages(1, 0, frame).select { |m| m.size == 2 or: { m[0] == BreatherFormat.vmcBlend } }
				.collect { |m| m[m.size - 2].asString.split($/).last.asSymbol -> m.last }.asEvent
		};
		var closed = sent.(arkit, this.shaped(\PP, 0)), round = sent.(arkit, this.shaped(\ou, 0.25));
		this.assertEquals(BreatherProtocol.visemes.size, 15, "the 15 Oculus visemes");
		this.assert(closed[\mouthClose] > 0.5 and: { closed[\jawOpen] == 0 }, "PP closes the lips: %".format(closed));
		this.assert(round[\mouthPucker] > 0.8 and: { round[\mouthClose] == 0 }, "ou puckers them: %".format(round));
		closed = sent.(vrm, this.shaped(\PP, 0));
		this.assert([\A, \I, \U, \E, \O].every { |k| closed[k] == 0 }, "no VRM vowel in a PP: %".format(closed));
		this.assertFloatEquals(sent.(vrm, this.shaped(\sil, 0.4))[\A], 0.4, "in a pause, A opens as far as the jaw (the in-breath)");
		this.assert(sent.(vrm, this.shaped(\ih))[\I] > 0.7, "ih spreads: VRM I");
		this.assertFloatEquals(sent.(vrc, this.shaped(\aa, 0.7))['JawOpen'], 0.7, "VRCFaceTracking's JawOpen is the jaw");
		this.assert(sent.(vrc, this.shaped(\PP, 0))['MouthClosed'] > 0.5, "and MouthClosed shuts it for a PP");
		this.assertEquals(vrc.frameMessages(1, 0, values).collect(_.first).select { |a| a.asString.contains("FT/v2/") }.size, 7,
			"seven face-tracking parameters");
	}

	test_aMouthShapeEntryIsChecked {
		var f = BreatherFormat(\vmc, (blend: [(visemes: (oh: 1, ou: 0.5), to: "O", scale: 0.8)]), \ada);
		// A quarter of the way from aa (0 for O) to ou (0.5): 0.25 × 0.5 × 0.8.
		this.assertFloatEquals(f.frameMessages(1, 0, values)[0][2], 0.1, "its weights blend, then scale");
		this.refused({ BreatherFormat(\vmc, (blend: [(visemes: (oo: 1), to: "U")])) }, ["'oo'", "PP"], "an unknown viseme");
		this.refused({ BreatherFormat(\vmc, (blend: [(visemes: [1, 2], to: "U")])) }, ["an Event of viseme names"], "weights as an Array");
		this.refused({ BreatherFormat(\vmc, (blend: [(visemes: (ou: "1"), to: "U")])) }, ["must be a number"], "a String for a weight");
		this.refused({ BreatherFormat(\vmc, (blend: [(from: \lungs, visemes: (ou: 1), to: "U")])) }, ["'lungs'"], "an unknown value with them");
	}

	test_badFormatsAndMappingsAreRefused {
		this.refused({ BreatherFormat(\osc) }, ["'osc'", "breather", "vrchat"], "an unknown format");
		this.refused({ BreatherFormat(42) }, ["42"], "a number for a format");
		this.refused({ BreatherFormat(\breather, (values: [])) }, ["takes no mapping"], "a mapping for \\breather");
		this.refused({ BreatherFormat(\vrchat, \arkit) }, ["'arkit'"], "ARKit for VRChat");
		this.refused({ BreatherFormat(\vmc, "blend") }, ["an Event of tables"], "a String for a mapping");
		this.refused({ BreatherFormat(\vmc, (blends: [])) }, ["'blends'", "'blend', 'bones'"], "an unknown table");
		this.refused({ BreatherFormat(\vmc, (blend: (from: \lung, to: "A"))) }, ["an Array of entries"], "an entry for a table");
		this.refused({ BreatherFormat(\vmc, (blend: [(from: \lungs, to: "A")])) }, ["'lungs'", "'lung'"], "an unknown value");
		this.refused({ BreatherFormat(\vmc, (blend: [(from: \lung)])) }, ["`to`"], "an entry with no name");
		this.refused({ BreatherFormat(\vmc, (blend: [(from: \lung, to: "A", gain: 2)])) }, ["'gain'", "'scale'"], "an unknown key");
		this.refused({ BreatherFormat(\vmc, (blend: [(from: \lung, to: "A", scale: "2")])) }, ["scale must be a number"], "a String for a number");
		this.refused({ BreatherFormat(\vmc, (blend: [(from: \lung, to: "A", max: 2)])) }, ["0 .. 1"], "a blendshape above 1");
		this.refused({ BreatherFormat(\vmc, (blend: [(from: \lung, to: "A", min: 0.5, max: 0.2)])) }, ["above max"], "min above max");
		this.refused({ BreatherFormat(\vmc, (bones: [(from: \neck, to: "neck")])) }, ["\"neck\"", "HumanBodyBones"], "a bone Unity does not know");
		this.refused({ BreatherFormat(\vmc, (bones: [(from: \neck, to: "Neck", axis: [0, 0, 0])])) }, ["length 0"], "an axis of no length");
		this.refused({ BreatherFormat(\vmc, (bones: [(from: \neck, to: "Neck", rest: [0, 1])])) }, ["three numbers"], "a rest of two numbers");
		this.refused({ BreatherFormat(\vmc, (bones: [(from: \neck, to: "Neck", rest: [0, 1, 0]), (from: \lung, to: "Neck", rest: [1, 0, 0])])) },
			["two rest positions"], "two rests for one bone");
		this.refused({ BreatherFormat(\vmc, (bones: \arkit)) }, ["not of bones"], "ARKit for bones");
		this.refused({ BreatherFormat(\vrchat, (parameters: [(from: \lung, to: "Lung Volume")])) }, ["\"Lung Volume\""], "a space in an address");
		this.refused({ BreatherFormat(\values, (values: [(from: \lung, to: "/lung")])) }, ["no empty part"], "a leading slash");
		this.refused({ BreatherFormat(\vrchat, (parameters: [(from: \lung, to: "L", scale: inf)])) }, ["scale"], "an infinite scale");
	}
}
