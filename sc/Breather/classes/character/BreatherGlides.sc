/*
BreatherGlides: the glides and morphs of one character's low-level parameters.

A glide moves low-level keys from where they are to their new value over some seconds;
a morph moves every numeric key at once (Breather.glide, Breather.morph). Each key glides
from [from, start, end] in logical time: exponential parameters (loudness, rates, lengths)
by ratios, the others linearly (`apply` blends them into a set of low-level parameters at
any time). While anything glides, `onStep` is called every BreathPlanner.glideStep seconds,
in logical time, so that the character sends the server a step; a glide ends at its end,
when its value is set again (`end`), and all of them with `clear` (new params, Cmd-., free).
*/
BreatherGlides {
	// Which parameters glide: each is a low-level key (or two) it moves.
	classvar <keys;
	var glides, ticking = false, <>onStep;

	*initClass {
		keys = IdentityDictionary[
			\speakingLoudness -> [\speakingLoudness],
			\amplitudeNeckMotion -> [\amplitudeNeckMotion],
			\amplitudeBreathingSound -> [\amplitudeSoundNose, \amplitudeSoundMouth]
		];
	}

	*new { |onStep| ^super.new.onStep_(onStep) }

	// The low-level keys that parameter `name` glides; throws for one that does not glide.
	*keysOf { |name|
		var found;
		if(name.isKindOf(Symbol).not and: { name.isKindOf(String).not }) {
			Error("Breather.glide: give a parameter's name, not %".format(name.asCompileString)).throw
		};
		found = keys[name.asSymbol];
		if(found.isNil) {
			Error("Breather.glide: % does not glide; these do: %; set the others with set (they apply from the next group)"
				.format(name.asCompileString, keys.keys.asArray.sort)).throw
		};
		^found
	}

	*checkSeconds { |what, seconds|
		if(seconds.isNumber.not or: { seconds.isNaN } or: { seconds < 0 } or: { seconds == inf }) {
			Error("Breather.%: give the seconds it takes, a finite number >= 0, not %".format(what, seconds.asCompileString)).throw
		};
	}

	*blend { |key, from, to, f|
		var spec = BreathParams.specs[key];
		if(from.isNumber.not or: { to.isNumber.not }) { ^to };
		^if(spec.notNil and: { spec.warp.isKindOf(ExponentialWarp) } and: { from > 0 } and: { to > 0 }) {
			from * ((to / from) ** f)
		} { from + ((to - from) * f) }
	}

	// `low` (low-level parameters at their targets) with each glide where it has got to at `time`.
	apply { |low, time|
		glides !? {
			glides.keysValuesDo { |key, g|
				var f = (time - g[1]) / (g[2] - g[1]).max(1e-9);
				if(f < 1) { low[key] = this.class.blend(key, g[0], low[key], f.clip(0, 1)) };
			};
		};
		^low
	}

	// Glide `lowKeys` from their values in `from` (low-level parameters) over `seconds` from `now`.
	glide { |lowKeys, from, seconds, now|
		glides = glides ?? { IdentityDictionary.new };
		lowKeys.do { |key| glides[key] = [from[key], now, now + seconds] };
		this.prTick(now);
	}

	// Every numeric key of `from` (low-level parameters) glides over `seconds`; earlier glides end.
	morph { |from, seconds, now|
		glides = IdentityDictionary.new;
		from.keysValuesDo { |key, value| if(value.isNumber) { glides[key] = [value, now, now + seconds] } };
		this.prTick(now);
	}

	// Parameters `names` were set: their glides end.
	end { |names| glides !? { names.do { |name| (keys[name.asSymbol] ? [name.asSymbol]).do { |k| glides.removeAt(k) } } } }

	// Cmd-. clears the clocks (and with them the next step), so `clear` forgets the ticking too.
	clear { glides = nil; ticking = false }

	gliding { ^glides.notNil and: { glides.notEmpty } }

	prTick { |time|
		if(ticking) { ^this };
		ticking = true;
		SystemClock.schedAbs(time, { |t|
			var live = this.gliding;
			if(live) { onStep.value(t) };
			if(live) { glides.copy.keysValuesDo { |key, g| if(t >= g[2]) { glides.removeAt(key) } } };
			if(this.gliding) { BreathPlanner.glideStep } { ticking = false; nil }
		});
	}
}
