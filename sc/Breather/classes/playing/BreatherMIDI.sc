/*
BreatherMIDI: a character played from MIDI controllers and keys.

`map` ties a controller (cc, channel) to a parameter: its 0..127 goes through the
parameter's ControlSpec, so a fader sweeps capacityLung from 20 to 200 % as the spec warps
it. `learn` ties the next controller that moves. `mapLines` makes a note-on say the next
line of a list. A fader sends many values a second, and every change of parameters asks
the sidecar again for the group fetched ahead; so the values are gathered and the latest
is set at most every `setInterval` seconds. The MIDIFuncs survive Cmd-. (a performer's
mappings outlast a panic) and go when the character is freed. Bad input (an unknown
parameter, a cc or channel out of range) is an Error that changes nothing.
*/
BreatherMIDI {
	// Controller values are set at most this often: smooth under a fader, few requests.
	classvar <setInterval = 0.05;
	var <character, funcs, pending, scheduled = false, learner, lines;

	*new { |character| ^super.newCopyArgs(character).init }

	init {
		funcs = IdentityDictionary.new;
		pending = IdentityDictionary.new;
	}

	// Controller `cc` (0..127) on channel `chan` (0..15, nil for any) sets `param`.
	map { |param, cc, chan, src|
		var spec = this.prSpec(param);
		this.prCheck(cc, 127, "cc");
		chan !? { this.prCheck(chan, 15, "chan") };
		param = param.asSymbol;
		this.unmap(param);
		funcs[param] = MIDIFunc.cc({ |value| this.prSet(param, spec.map(value / 127)) }, cc, chan, src).permanent_(true);
		^this
	}

	// The next controller that moves (on `chan`, or any) is mapped to `param`; `action` gets
	// the cc and channel it learned.
	learn { |param, chan, action|
		this.prSpec(param);
		chan !? { this.prCheck(chan, 15, "chan") };
		learner !? { learner.free };
		learner = MIDIFunc.cc({ |value, cc, ch, src|
			learner.free;
			learner = nil;
			this.map(param, cc, ch, src);
			"Breather %: % follows cc % on channel %".format(character.name, param, cc, ch).postln;
			action.value(cc, ch);
		}, nil, chan).permanent_(true);
	}

	unmap { |param| funcs.removeAt(param.asSymbol) !? { |f| f.free } }

	// A note-on (`note`, or any, on `chan`, or any) says the next of `list` (Strings); after
	// the last, it says so and waits for another list.
	mapLines { |list, note, chan|
		var next = 0;
		if(list.isKindOf(SequenceableCollection).not or: { list.isEmpty } or: { list.every(_.isKindOf(String)).not }) {
			Error("Breather.mapLines: give a list of Strings, not %".format(list.asCompileString)).throw
		};
		note !? { this.prCheck(note, 127, "note") };
		chan !? { this.prCheck(chan, 15, "chan") };
		lines !? { lines.free };
		lines = MIDIFunc.noteOn({
			if(next < list.size) {
				if(character.freed.not) { character.say(list[next]) };
				next = next + 1;
			} { "Breather %: no more lines (% said)".format(character.name, list.size).postln };
		}, note, chan).permanent_(true);
	}

	mappings { ^funcs.collect { |f| (cc: f.msgNum, chan: f.chan) } }

	free {
		funcs.do(_.free);
		funcs.clear;
		[learner, lines].do { |f| f !? { f.free } };
		learner = lines = nil;
	}

	prSet { |param, value|
		pending[param] = value;
		if(scheduled.not) {
			scheduled = true;
			AppClock.sched(setInterval, {
				var pairs = pending.asKeyValuePairs;
				scheduled = false;
				pending.clear;
				if(character.freed.not) {
					try { character.set(*pairs) } { |error| "Breather %: %".format(character.name, error.errorString).warn };
				};
				nil
			});
		};
	}

	prSpec { |param|
		var spec = (param.isKindOf(Symbol) or: { param.isKindOf(String) }).if { BreathParams.specs[param.asSymbol] };
		if(spec.isNil) {
			Error("Breather.mapMIDI: % is not a parameter; use one of %".format(param.asCompileString, BreathParams.keys)).throw
		};
		^spec
	}

	prCheck { |number, max, what|
		if(number.isKindOf(Integer).not or: { number < 0 } or: { number > max }) {
			Error("Breather.mapMIDI: % is an Integer 0..%, not %".format(what, max, number.asCompileString)).throw
		};
	}
}
