/*
BreatherMapping: the tables that say where each of a frame's values goes in an output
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

A mouth shape's entry weighs the visemes:
	(visemes: (ou: 1, oh: 0.4), to: "U")
sends the weight of the frame's viseme, blended into the next one's by visemeBlend
((1 - blend) × w[viseme] + blend × w[visemeNext], a shape left out weighing 0), times the
value `from` if it names one (the jaw, say: (from: \jaw, visemes: (sil: 1, aa: 1), to: "A")
opens "A" as far as the jaw in an "ah" and for an in-breath), times scale, plus offset.

`for(format, mapping)` gives the complete tables a client uses: the format's defaults, with
any table the user gives in their place: `(blend: [...])` replaces the blendshapes and keeps
the bones. A table may also be named: \arkit (`arkit`, onto Apple's ARKit blendshapes, for
Live Link Face and MetaHuman-style rigs), or \default. `mapping` may be \arkit itself: the
ARKit table in the place of the format's blendshapes or values. Anything else is refused
with an Error that says what is wrong, before anything changes.
*/
BreatherMapping {
	classvar <tableNames, <defaults, <limits, <arkit, <arkitNames, <humanBones, <arkitTables;
	classvar <vrmShapes, <arkitShapes, <faceTrackingShapes, visemeIndex;
	// The share of vital capacity that makes a full speech breath: the control synth
	// (breatherControl) moves thorax, abdomen and neck by lung / fullBreath.
	classvar <fullBreath = 0.2;

	*initClass {
		Class.initClassTree(BreatherMirror);
		Class.initClassTree(BreatherProtocol);
		// viseme, visemeNext and visemeBlend come in this order (BreatherMirror.valueNames).
		visemeIndex = BreatherMirror.valueNames.indexOf(\viseme);
		this.prInitShapes;
		tableNames = (breather: #[], values: #[\values], vmc: #[\blend, \bones], vrchat: #[\parameters]);
		limits = (values: [-inf, inf], blend: [0, 1], parameters: [-1, 1]);
		defaults = (
			// One address per value: /breather/<name>/lung and so on, as they are.
			values: BreatherMirror.valueNames.collect { |v| (from: v, to: v.asString) },
			// The VRM 0.x mouth presets A I U E O from the visemes (vrmShapes); "Breath", a clip
			// the avatar must have (see the help), for the lung: full at 0.4 of vital capacity,
			// a deep breath.
			blend: vrmShapes ++ [(from: \lung, to: "Breath", scale: 2.5)],
			// The chest lifts back 2 degrees per unit of thorax; the neck pitches the head back
			// by its own degrees.
			bones: [(from: \thorax, to: "Chest", axis: [1, 0, 0], degrees: -2),
				(from: \neck, to: "Neck", axis: [1, 0, 0], degrees: -1)],
			// Avatar parameters, each 0..1 over its usual range (the neck over 0..10 degrees); an
			// air debt (below rest: valueSpecs) shows as rest, 0, since an avatar's blend trees
			// and animations take 0..1.
			parameters: [(from: \lung, to: "BreatherLung", scale: 2.5, min: 0), (from: \thorax, to: "BreatherThorax", min: 0),
				(from: \abdomen, to: "BreatherAbdomen", min: 0), (from: \neck, to: "BreatherNeck", scale: 0.1, min: 0),
				(from: \nostril, to: "BreatherNostril"), (from: \mouth, to: "BreatherMouth"), (from: \jaw, to: "BreatherJaw")]
				// The mouth for avatars made for face tracking (VRChat's own Viseme parameter
				// cannot be set over OSC): VRCFaceTracking's Unified Expressions.
				++ faceTrackingShapes
		);
		// ARKit has no breath or torso channel: the breath shows in a slight puff of the cheeks;
		// the mouth takes its shapes from the visemes (arkitShapes).
		arkit = [(from: \jaw, to: "jawOpen", min: 0, max: 1), (from: \nostril, to: "noseSneerLeft", min: 0, max: 1),
			(from: \nostril, to: "noseSneerRight", min: 0, max: 1), (from: \lung, to: "cheekPuff", scale: 0.5, min: 0, max: 1)]
			++ arkitShapes.collect { |e| e.copy.putAll((min: 0, max: 1)) };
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

	// The mouth shapes of each output, weighted from the visemes (BreatherProtocol.visemes):
	// PP closes the lips, FF tucks the lower one, the vowels open, spread (ih, E) or round
	// (oh, ou) them. The weights are a reading of the Oculus viseme reference images.
	*prInitShapes {
		// VRM 0.x: "A" opens as far as the jaw (in pauses too, for an in-breath).
		vrmShapes = [
			(from: \jaw, visemes: (sil: 1, aa: 1.3, E: 0.8, ih: 0.5, oh: 0.9, ou: 0.5, DD: 0.8, kk: 0.8, nn: 0.8, RR: 0.6,
				TH: 0.8, CH: 0.6, SS: 0.5, FF: 0.3), to: "A"),
			(visemes: (ih: 0.8, E: 0.3, SS: 0.3, CH: 0.2), to: "I"),
			(visemes: (ou: 0.9, oh: 0.3, RR: 0.4, CH: 0.3), to: "U"),
			(visemes: (E: 0.8, ih: 0.2, kk: 0.2, DD: 0.2, nn: 0.2), to: "E"),
			(visemes: (oh: 0.9, ou: 0.3, RR: 0.2), to: "O")
		];
		arkitShapes = [
			(visemes: (PP: 0.8), to: "mouthClose"),
			(visemes: (PP: 0.5), to: "mouthPressLeft"), (visemes: (PP: 0.5), to: "mouthPressRight"),
			(visemes: (ou: 0.6, oh: 0.5, CH: 0.7, RR: 0.3), to: "mouthFunnel"),
			(visemes: (ou: 1, oh: 0.4, RR: 0.5, CH: 0.3), to: "mouthPucker"),
			(visemes: (ih: 0.6, E: 0.4, SS: 0.4, kk: 0.2), to: "mouthStretchLeft"),
			(visemes: (ih: 0.6, E: 0.4, SS: 0.4, kk: 0.2), to: "mouthStretchRight"),
			(visemes: (FF: 0.8, PP: 0.2), to: "mouthRollLower"), (visemes: (PP: 0.3), to: "mouthRollUpper")
		];
		// The names avatar templates carry (FT/v2/..., floats 0..1; VRCFaceTracking's docs:
		// docs.vrcft.io, "Unified Expressions").
		faceTrackingShapes = [(from: \jaw, to: "FT/v2/JawOpen")] ++ [
			["FT/v2/MouthClosed", \mouthClose], ["FT/v2/LipFunnel", \mouthFunnel], ["FT/v2/LipPucker", \mouthPucker],
			["FT/v2/MouthStretchLeft", \mouthStretchLeft], ["FT/v2/MouthStretchRight", \mouthStretchRight],
			["FT/v2/LipSuckLower", \mouthRollLower]
		].collect { |pair| (visemes: arkitShapes.detect { |e| e[\to] == pair[1].asString }[\visemes], to: pair[0]) };
	}

	*valueNames { ^BreatherMirror.valueNames }

	// An entry's value from a frame's `values` (in BreatherMirror.valueNames' order): what a
	// format sends for it, before its min and max.
	*entryValue { |e, values|
		var v = if(e[\index].notNil) { values[e[\index]] } { 1 };
		e[\weights] !? { |w|
			var shape = values[visemeIndex].round.asInteger.clip(0, w.size - 1);
			var next = values[visemeIndex + 1].round.asInteger.clip(0, w.size - 1);
			var blend = values[visemeIndex + 2].clip(0, 1);
			v = v * (((1 - blend) * w[shape]) + (blend * w[next]));
		};
		^(v * e[\scale]) + e[\offset]
	}

	// The range and unit of each value, as ControlSpecs (units from OSCQuery's
	// list, "" for none), taken from what bounds them: the lung goes from the deepest air debt
	// below rest (BreathPlanner.maxDebt) to the largest breath (volumeRange); thorax, abdomen
	// and neck are lung / fullBreath times their largest parameter; the nostrils and the mouth
	// open at most by their largest amplitude (the mouth also to 1 with the speech); the state
	// is its code, and so are the visemes. BreatherOSCQuery publishes them, a table's entries scale them.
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
			state: ControlSpec(0, BreatherProtocol.stateNames.size - 1, step: 1, units: ""),
			jaw: ControlSpec(0, 1, units: ""),
			viseme: ControlSpec(0, BreatherProtocol.visemes.size - 1, step: 1, units: ""),
			visemeNext: ControlSpec(0, BreatherProtocol.visemes.size - 1, step: 1, units: ""),
			visemeBlend: ControlSpec(0, 1, units: "")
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
		keys = if(table == \bones) { #[\from, \to, \axis, \degrees, \rest, \rise] } { #[\from, \to, \scale, \offset, \min, \max, \visemes] };
		entry.keysDo { |key|
			if(keys.includes(key).not) {
				this.prFail("% has no key %; its keys are %".format(where, key.asCompileString, keys.collect(_.asCompileString).join(", ")))
			}
		};
		if(this.valueNames.includes(entry[\from]).not and: { entry[\from].notNil or: { entry[\visemes].isNil } }) {
			this.prFail("% must say which value it is `from`: one of %, not %".format(where,
				this.valueNames.collect(_.asCompileString).join(", "), entry[\from].asCompileString))
		};
		done = (from: entry[\from], to: this.prName(table, entry[\to], where));
		entry[\visemes] !? { |weights| done[\weights] = this.prWeights(weights, where) };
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

	// A viseme name -> weight Event as an Array of weights in BreatherProtocol.visemes' order.
	*prWeights { |weights, where|
		var names = BreatherProtocol.visemes;
		if(weights.isKindOf(Dictionary).not) {
			this.prFail("%: visemes is an Event of viseme names to weights, not %".format(where, weights.asCompileString))
		};
		weights.keysDo { |key|
			if(names.includes(key).not) {
				this.prFail("%: % is not a viseme; the visemes are %".format(where, key.asCompileString, names.join(" ")))
			}
		};
		^names.collect { |name| this.prNumber(weights[name] ? 0, where, name) }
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
