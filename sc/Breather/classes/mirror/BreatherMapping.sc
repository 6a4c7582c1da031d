/*
BreatherMapping: the tables that say where each of a frame's seven values goes in an output
format, and the check that a user's table is one.

Each format but \breather has named tables (`tableNames`): \values has \values, \vmc has
\blend and \bones, \vrchat has \parameters. A table is an Array of entries, each an Event:
	(from: \mouth, to: "A", scale: 1, offset: 0, min: 0, max: 1)
sends value × scale + offset, held between min and max, under the name `to`; a bone entry
	(from: \neck, to: "Neck", axis: [1, 0, 0], degrees: -1, rest: [0, 0, 0], rise: [0, 0, 0])
turns its bone by value × degrees about `axis` (Unity's axes: x right, y up, z forward; a
positive turn about x pitches forward) and places it at rest + value × rise (metres). Entries
on one bone compose, and share its rest. Left out, `scale` is 1, `offset`, `rest` and `rise` are 0, `axis` is x,
and min and max are the format's limits (`limits`).

`for(format, mapping)` gives the complete tables a client uses: the format's defaults, with
any table the user gives in their place: `(blend: [...])` replaces the blendshapes and keeps
the bones. A table may also be named: \arkit (`arkit`, onto Apple's ARKit blendshapes, for
Live Link Face and MetaHuman-style rigs), or \default. `mapping` may be \arkit itself: the
ARKit table in the place of the format's blendshapes or values. Anything else is refused
with an Error that says what is wrong, before anything changes.
*/
BreatherMapping {
	classvar <tableNames, <defaults, <limits, <arkit, <arkitNames, <humanBones, <arkitTables;
	// The share of vital capacity that makes a full speech breath: the control synth
	// (breatherControl) moves thorax, abdomen and neck by lung / fullBreath.
	classvar <fullBreath = 0.2;

	*initClass {
		tableNames = (breather: #[], values: #[\values], vmc: #[\blend, \bones], vrchat: #[\parameters]);
		limits = (values: [-inf, inf], blend: [0, 1], parameters: [-1, 1]);
		defaults = (
			// One address per value: /breather/<name>/lung and so on, as they are.
			values: #[\lung, \thorax, \abdomen, \neck, \nostril, \mouth, \state].collect { |v| (from: v, to: v.asString) },
			// The VRM viseme "A" for the mouth; "Breath", a clip the avatar must have (see the
			// help), for the lung: full at 0.4 of vital capacity, a deep breath.
			blend: [(from: \mouth, to: "A"), (from: \lung, to: "Breath", scale: 2.5)],
			// The chest lifts back 2 degrees per unit of thorax; the neck pitches the head back
			// by its own degrees.
			bones: [(from: \thorax, to: "Chest", axis: [1, 0, 0], degrees: -2),
				(from: \neck, to: "Neck", axis: [1, 0, 0], degrees: -1)],
			// Avatar parameters, each 0..1 over its usual range (the neck over 0..10 degrees).
			parameters: [(from: \lung, to: "BreatherLung", scale: 2.5), (from: \thorax, to: "BreatherThorax"),
				(from: \abdomen, to: "BreatherAbdomen"), (from: \neck, to: "BreatherNeck", scale: 0.1),
				(from: \nostril, to: "BreatherNostril"), (from: \mouth, to: "BreatherMouth")]
		);
		// ARKit has no breath or torso channel: the breath shows in a slight puff of the cheeks.
		arkit = [(from: \mouth, to: "jawOpen", min: 0, max: 1), (from: \nostril, to: "noseSneerLeft", min: 0, max: 1),
			(from: \nostril, to: "noseSneerRight", min: 0, max: 1), (from: \lung, to: "cheekPuff", scale: 0.5, min: 0, max: 1)];
		// Where the ARKit table goes when the mapping is just \arkit.
		arkitTables = (values: \values, vmc: \blend);
		arkitNames = #[
			\eyeBlinkLeft, \eyeLookDownLeft, \eyeLookInLeft, \eyeLookOutLeft, \eyeLookUpLeft, \eyeSquintLeft, \eyeWideLeft,
			\eyeBlinkRight, \eyeLookDownRight, \eyeLookInRight, \eyeLookOutRight, \eyeLookUpRight, \eyeSquintRight, \eyeWideRight,
			\jawForward, \jawLeft, \jawRight, \jawOpen,
			\mouthClose, \mouthFunnel, \mouthPucker, \mouthLeft, \mouthRight, \mouthSmileLeft, \mouthSmileRight,
			\mouthFrownLeft, \mouthFrownRight, \mouthDimpleLeft, \mouthDimpleRight, \mouthStretchLeft, \mouthStretchRight,
			\mouthRollLower, \mouthRollUpper, \mouthShrugLower, \mouthShrugUpper, \mouthPressLeft, \mouthPressRight,
			\mouthLowerDownLeft, \mouthLowerDownRight, \mouthUpperUpLeft, \mouthUpperUpRight,
			\browDownLeft, \browDownRight, \browInnerUp, \browOuterUpLeft, \browOuterUpRight,
			\cheekPuff, \cheekSquintLeft, \cheekSquintRight,
			\noseSneerLeft, \noseSneerRight,
			\tongueOut
		];
		// Unity's HumanBodyBones, the names VMC bones go by.
		humanBones = #[\Hips, \LeftUpperLeg, \RightUpperLeg, \LeftLowerLeg, \RightLowerLeg, \LeftFoot, \RightFoot,
			\Spine, \Chest, \UpperChest, \Neck, \Head, \LeftShoulder, \RightShoulder, \LeftUpperArm, \RightUpperArm,
			\LeftLowerArm, \RightLowerArm, \LeftHand, \RightHand, \LeftToes, \RightToes, \LeftEye, \RightEye, \Jaw]
			++ [\Left, \Right].collect { |side|
				[\Thumb, \Index, \Middle, \Ring, \Little].collect { |finger|
					[\Proximal, \Intermediate, \Distal].collect { |joint| (side ++ finger ++ joint).asSymbol }
				}
			}.flat;
	}

	*valueNames { ^BreatherMirror.valueNames }

	// The range and unit of each of the seven values, as ControlSpecs (units from OSCQuery's
	// list, "" for none), taken from what bounds them: the lung goes from the deepest air debt
	// below rest (BreathPlanner.maxDebt) to the largest breath (volumeRange); thorax, abdomen
	// and neck are lung / fullBreath times their largest parameter; the nostrils and the mouth
	// open at most by their largest amplitude (the mouth also to 1 with the speech); the state
	// is its code. BreatherOSCQuery publishes them, a table's entries scale them.
	*valueSpecs {
		var lung = [BreathPlanner.maxDebt.neg, BreathPlanner.volumeRange[1]], breath = lung / fullBreath;
		var upTo = { |key| BreathParams.specs[key].maxval };
		^(
			lung: ControlSpec(lung[0], lung[1], units: ""),
			thorax: ControlSpec(*(breath * upTo.(\volumeThorax))).units_(""),
			abdomen: ControlSpec(*(breath * upTo.(\volumeAbdomen))).units_(""),
			neck: ControlSpec(*(breath * upTo.(\amplitudeNeckMotion))).units_("angle.degree"),
			nostril: ControlSpec(0, upTo.(\amplitudeNostrilFlare), units: ""),
			mouth: ControlSpec(0, upTo.(\amplitudeMouthOpen).max(1), units: ""),
			state: ControlSpec(0, BreatherProtocol.stateNames.size - 1, step: 1, units: "")
		)
	}

	// The complete tables of a client of `format` (a checked format name): an Event of
	// table name -> Array of complete entries. Throws an Error for a bad mapping.
	*for { |format, mapping|
		var names = tableNames[format], given, tables = ();
		if(mapping.isNil) { given = () } {
			case
			{ mapping.isKindOf(Symbol) } {
				if(mapping != \arkit or: { arkitTables[format].isNil }) {
					this.prFail("format % takes no mapping named %; only % take it".format(format.asCompileString,
						mapping.asCompileString, arkitTables.keys.asArray.sort.collect(_.asCompileString).join(" and ")))
				};
				given = ().put(arkitTables[format], \arkit);
			}
			{ mapping.isKindOf(Dictionary) } { given = mapping }
			{ this.prFail("a mapping is an Event of tables, or \\arkit, not %".format(mapping.asCompileString)) };
		};
		if(names.isEmpty and: { given.notEmpty }) {
			this.prFail("format % takes no mapping; it sends the frames as they are".format(format.asCompileString))
		};
		given.keysDo { |key|
			if(names.includes(key).not) {
				this.prFail("format % has no table %; it has %".format(format.asCompileString, key.asCompileString,
					names.collect(_.asCompileString).join(", ")))
			}
		};
		names.do { |table| tables[table] = this.table(table, given[table] ? \default) };
		^tables
	}

	// One table, checked and completed: `table` is its name (\values, \blend, \bones,
	// \parameters), `entries` an Array of entries, \default or \arkit.
	*table { |table, entries|
		case
		{ entries == \default } { entries = defaults[table] }
		{ entries == \arkit } {
			if(table == \bones) { this.prFail("\\arkit is a table of blendshapes, not of bones") };
			entries = arkit;
		};
		if(entries.isKindOf(SequenceableCollection).not or: { entries.isString }) {
			this.prFail("table % is an Array of entries, \\default or \\arkit, not %".format(table.asCompileString, entries.asCompileString))
		};
		entries = entries.collect { |entry, i| this.prEntry(table, entry, i) }.asArray;
		if(table == \bones) { this.prRests(entries) };
		^entries
	}

	*prEntry { |table, entry, index|
		var where = "entry % of table %".format(index, table.asCompileString), keys, done;
		if(entry.isKindOf(Dictionary).not) { this.prFail("% is an Event, not %".format(where, entry.asCompileString)) };
		keys = if(table == \bones) { #[\from, \to, \axis, \degrees, \rest, \rise] } { #[\from, \to, \scale, \offset, \min, \max] };
		entry.keysDo { |key|
			if(keys.includes(key).not) {
				this.prFail("% has no key %; its keys are %".format(where, key.asCompileString, keys.collect(_.asCompileString).join(", ")))
			}
		};
		if(this.valueNames.includes(entry[\from]).not) {
			this.prFail("% must say which value it is `from`: one of %, not %".format(where,
				this.valueNames.collect(_.asCompileString).join(", "), entry[\from].asCompileString))
		};
		done = (from: entry[\from], to: this.prName(table, entry[\to], where));
		if(table == \bones) {
			done[\axis] = this.prVector(entry[\axis] ? [1, 0, 0], where, \axis);
			if(done[\axis].every(_ == 0)) { this.prFail("% has an axis of length 0".format(where)) };
			done[\axis] = done[\axis] / done[\axis].squared.sum.sqrt;
			done[\degrees] = this.prNumber(entry[\degrees] ? 0, where, \degrees);
			done[\rest] = entry[\rest] !? { |v| this.prVector(v, where, \rest) };  // prRests fills it in
			done[\rise] = this.prVector(entry[\rise] ? [0, 0, 0], where, \rise);
		} {
			done[\scale] = this.prNumber(entry[\scale] ? 1, where, \scale);
			done[\offset] = this.prNumber(entry[\offset] ? 0, where, \offset);
			done[\min] = this.prNumber(entry[\min] ? limits[table][0], where, \min, true);
			done[\max] = this.prNumber(entry[\max] ? limits[table][1], where, \max, true);
			if(done[\min] > done[\max]) { this.prFail("% has min % above max %".format(where, done[\min], done[\max])) };
			if(done[\min] < limits[table][0] or: { done[\max] > limits[table][1] }) {
				this.prFail("% must stay within % .. % (min %, max %)".format(where, limits[table][0], limits[table][1], done[\min], done[\max]))
			};
		};
		^done
	}

	// A name: the end of an OSC address for values and parameters, a blendshape name, a bone.
	*prName { |table, name, where|
		var string;
		if(name.isKindOf(Symbol).not and: { name.isKindOf(String).not }) {
			this.prFail("% must give the name it goes `to`, a String, not %".format(where, name.asCompileString))
		};
		string = name.asString;
		case
		{ table == \bones } {
			if(humanBones.includes(string.asSymbol).not) {
				this.prFail("% goes to %, which is not one of Unity's HumanBodyBones (Hips, Spine, Chest, UpperChest, Neck, Head, ...)"
					.format(where, string.quote))
			}
		}
		{ table == \blend } {
			if(string.isEmpty or: { string.any { |c| c.ascii < 32 } }) { this.prFail("% goes to an empty or unprintable name %".format(where, string.quote)) }
		}
		{
			if(string.isEmpty or: { string.every { |c| c.isAlphaNum or: { "_-./".includes(c) } }.not }
				or: { string.first == $/ } or: { string.last == $/ } or: { string.contains("//") }) {
				this.prFail("% goes to %: an address part holds letters, digits and _ - . /, and no empty part".format(where, string.quote))
			}
		};
		^string
	}

	*prNumber { |x, where, key, infinite = false|
		if(x.isNumber.not or: { x.isNaN } or: { infinite.not and: { x.abs == inf } }) {
			this.prFail("%: % must be a number, not %".format(where, key, x.asCompileString))
		};
		^x.asFloat
	}

	*prVector { |v, where, key|
		if(v.isKindOf(SequenceableCollection).not or: { v.size != 3 }) {
			this.prFail("%: % is three numbers [x, y, z], not %".format(where, key, v.asCompileString))
		};
		^v.collect { |x| this.prNumber(x, where, key) }.asArray
	}

	// A bone's rest is the one its entries give (they must agree), or [0, 0, 0].
	*prRests { |entries|
		var rests = ();
		entries.do { |e|
			var bone = e[\to].asSymbol;
			e[\rest] !? { |rest|
				if(rests[bone].notNil and: { rests[bone] != rest }) {
					this.prFail("the bone % has two rest positions (% and %); give it one".format(e[\to], rests[bone], rest))
				};
				rests[bone] = rest;
			};
		};
		entries.do { |e| e[\rest] = rests[e[\to].asSymbol] ? [0.0, 0.0, 0.0] };
	}

	*prFail { |message| Error("Breather.addClient: " ++ message).throw }
}
