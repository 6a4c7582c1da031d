/*
BreatherFormat: what one client of the mirror gets, and in which words.

A client has one format, made for one character:
- \breather (the default): /breather/<name>/frame counter time lung thorax abdomen neck
  nostril mouth state, and the events state, group, status, interrupted and cut.
- \values: one address per value, /breather/<name>/lung f and so on, for TouchDesigner, Max
  or Open Stage Control; and the group, status, interrupted and cut events (the state is a value).
- \vmc: the VMC protocol (VSeeFace, Warudo, VNyan, VMagicMirror, EVMC4U): per frame
  /VMC/Ext/Blend/Val name f for each blendshape, /VMC/Ext/Blend/Apply, then
  /VMC/Ext/Bone/Pos name px py pz qx qy qz qw for each bone (a unit quaternion). No events.
- \vrchat: /avatar/parameters/<Name> f in -1..1. No events.
What goes where is the format's tables (BreatherMapping), which a client may override. Each
frame is one bundle, time-tagged by the mirror; `frameMessages` gives its messages.
*/
BreatherFormat {
	classvar <names, <defaultPorts, <events, <vmcBlend = '/VMC/Ext/Blend/Val', <vmcApply = '/VMC/Ext/Blend/Apply',
		<vmcBone = '/VMC/Ext/Bone/Pos', <vrchatPrefix = "/avatar/parameters/";
	var <format, <tables, frameAddress, entries, addresses, bones;

	*initClass {
		names = #[\breather, \values, \vmc, \vrchat];
		defaultPorts = (vmc: 39539, vrchat: 9000);
		events = (breather: #[\state, \group, \status, \interrupted, \cut], values: #[\group, \status, \interrupted, \cut],
			vmc: #[], vrchat: #[]);
	}

	// The format of a client of `character` (its name): throws an Error for an unknown format
	// or a bad mapping.
	*new { |format = \breather, mapping, character = \breather|
		^super.new.init(this.check(format), mapping, character)
	}

	*check { |format|
		if((format.isKindOf(Symbol) or: { format.isKindOf(String) }).not or: { names.includes(format.asSymbol).not }) {
			Error("Breather.addClient: % is not an output format; use one of %".format(format.asCompileString,
				names.collect(_.asCompileString).join(", "))).throw
		};
		^format.asSymbol
	}

	init { |argFormat, mapping, character|
		format = argFormat;
		tables = BreatherMapping.for(format, mapping);
		frameAddress = "/breather/%/frame".format(character).asSymbol;
		entries = switch(format, \values, { tables[\values] }, \vmc, { tables[\blend] }, \vrchat, { tables[\parameters] }, { [] });
		entries = entries.collect { |e| e.copy.put(\index, BreatherMirror.valueNames.indexOf(e[\from])) };
		addresses = switch(format,
			\values, { entries.collect { |e| "/breather/%/%".format(character, e[\to]).asSymbol } },
			\vrchat, { entries.collect { |e| (vrchatPrefix ++ e[\to]).asSymbol } },
			{ [] });
		bones = this.prBones(tables[\bones] ? []);
	}

	// A client of this format with no address of its own goes to 127.0.0.1 at this port (or nil).
	defaultPort { ^defaultPorts[format] }

	sendsEvent { |suffix| ^events[format].includes(suffix.asSymbol) }

	// The messages of one frame, for one bundle.
	frameMessages { |counter, time, values|
		^switch(format,
			\breather, { [[frameAddress, counter, time] ++ values] },
			\vmc, {
				entries.collect { |e| [vmcBlend, e[\to], this.prValue(e, values)] }
				++ [[vmcApply]]
				++ bones.collect { |bone| this.prBoneMessage(bone, values) }
			},
			{ entries.collect { |e, i| [addresses[i], this.prValue(e, values)] } })
	}

	prValue { |e, values| ^BreatherMapping.entryValue(e, values).clip(e[\min], e[\max]).asFloat }

	// The bone entries grouped by bone, in the order the bones first come: [name, rest, entries].
	prBones { |table|
		var order = List.new, byBone = ();
		table.do { |e|
			var bone = e[\to].asSymbol;
			if(byBone[bone].isNil) { order.add(bone); byBone[bone] = [e[\to], e[\rest], List.new] };
			byBone[bone][2].add(e.copy.put(\index, BreatherMirror.valueNames.indexOf(e[\from])));
		};
		^order.collect { |bone| byBone[bone] }.asArray
	}

	prBoneMessage { |bone, values|
		var q = [0.0, 0.0, 0.0, 1.0], p = bone[1].copy;
		bone[2].do { |e|
			var v = values[e[\index]], half = (v * e[\degrees]).degrad / 2;
			q = this.class.multiply(q, (e[\axis] * sin(half)) ++ [cos(half)]);
			p = p + (e[\rise] * v);
		};
		^[vmcBone, bone[0]] ++ p.collect(_.asFloat) ++ q.collect(_.asFloat)
	}

	// The Hamilton product of two quaternions [x, y, z, w]: `a` turned further by `b`.
	*multiply { |a, b|
		^[
			(a[3] * b[0]) + (a[0] * b[3]) + (a[1] * b[2]) - (a[2] * b[1]),
			(a[3] * b[1]) - (a[0] * b[2]) + (a[1] * b[3]) + (a[2] * b[0]),
			(a[3] * b[2]) + (a[0] * b[1]) - (a[1] * b[0]) + (a[2] * b[3]),
			(a[3] * b[3]) - (a[0] * b[0]) - (a[1] * b[1]) - (a[2] * b[2])
		]
	}

	// The formats as JSON, for the test that compares them with the Python side.
	*describe {
		^BreatherJSON.write((formats: names, defaultPorts: defaultPorts, events: events,
			vmc: [vmcBlend, vmcApply, vmcBone], vrchat: vrchatPrefix, arkit: BreatherMapping.arkitNames))
	}

	printOn { |stream| stream << "BreatherFormat(" << format.asCompileString << ")" }
}
