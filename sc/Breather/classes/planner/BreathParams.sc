/*
BreathParams: the parameters of one character's speech breathing.

The abstract controls of the paper (thoraxVsAbdomen, mouthVsNose, capacityLung,
amplitudeBreathingSound, openingInspirationChannels), the independent ones
(speakingLoudness, prosodyRate, amplitudeNeckMotion) and normSyllables are set with
`set`. `lowLevel` computes the low-level parameters by the paper's Equation 1, exactly as
printed; a low-level parameter that was `set` (or `pin`ned) keeps its value instead. Every
parameter has a ControlSpec; a value out of its range is clipped with a warning, an
unknown name throws an Error and changes nothing.

Defaults come from ../shared/physiology.md: capacityLung 60 gives lengthInspiration 0.6 s
(speech inspirations are under about 1 s; a 600 ms breath helps listeners), and
normSyllables 1.8 with speakingLoudness 1 gives lengthUtterance = sqrt(60 / 1) * 1.8 = 13.9
syllables, which espeak-ng at 175 words per minute speaks in about 3.1 s: with the
inspiration, breath groups of about 3.7 s, near the 3.84 s mean of read and spontaneous
speech.
*/
BreathParams {
	classvar <specs, <abstractKeys, <lowLevelKeys, <extraKeys, <units, <presets;
	// urgencyLimit is this many times lengthUtterance, in characters: the paper's rule, shared
	// with the sidecar's command line (breather.protocol.URGENCY_FACTOR, held together by a test).
	classvar <urgencyFactor = 2;
	var values, pins;

	*initClass {
		Class.initClassTree(ControlSpec);
		Class.initClassTree(Warp);
		specs = IdentityDictionary[
			// Abstract and independent controls.
			\thoraxVsAbdomen -> ControlSpec(0, 1, \lin, 0, 0.5),
			\mouthVsNose -> ControlSpec(0, 1, \lin, 0, 0.3),
			\capacityLung -> ControlSpec(20, 200, \lin, 0, 60),
			\amplitudeBreathingSound -> ControlSpec(0, 1, \lin, 0, 0.5),
			\openingInspirationChannels -> ControlSpec(0, 1, \lin, 0, 0.6),
			\speakingLoudness -> ControlSpec(0.25, 4, \exp, 0, 1),
			\prosodyRate -> ControlSpec(0.5, 2.5, \exp, 0, 1),
			\amplitudeNeckMotion -> ControlSpec(0, 15, \lin, 0, 3),
			\normSyllables -> ControlSpec(0.2, 10, \exp, 0, 1.8),
			// Low-level parameters, computed by Equation 1 unless pinned; their defaults are set
			// below, from Equation 1 on the defaults above.
			\amplitudeSoundNose -> ControlSpec(0, 1, \lin, 0),
			\amplitudeSoundMouth -> ControlSpec(0, 1, \lin, 0),
			\amplitudeNostrilFlare -> ControlSpec(0, 1, \lin, 0),
			\amplitudeMouthOpen -> ControlSpec(0, 1, \lin, 0),
			\volumeAbdomen -> ControlSpec(0, 2, \lin, 0),
			\volumeThorax -> ControlSpec(0, 2, \lin, 0),
			\lengthUtterance -> ControlSpec(1, 500, \exp, 0),
			\lengthInspiration -> ControlSpec(0.1, 3, \exp, 0),
			\urgencyLimit -> ControlSpec(0, 2000, \lin, 0),
			// Beyond the paper: quiet breathing when nothing is said.
			\tidalRate -> ControlSpec(4, 40, \exp, 0, 14),
			\tidalVolume -> ControlSpec(0.02, 0.3, \exp, 0, 0.1)
		];
		units = IdentityDictionary[
			\capacityLung -> "%", \speakingLoudness -> "x", \prosodyRate -> "x 175 wpm",
			\amplitudeNeckMotion -> "deg", \lengthUtterance -> "syllables",
			\lengthInspiration -> "s", \urgencyLimit -> "characters",
			\tidalRate -> "breaths/min", \tidalVolume -> "VC"
		];
		abstractKeys = [\thoraxVsAbdomen, \mouthVsNose, \capacityLung, \amplitudeBreathingSound,
			\openingInspirationChannels, \speakingLoudness, \prosodyRate, \amplitudeNeckMotion,
			\normSyllables];
		lowLevelKeys = [\amplitudeSoundNose, \amplitudeSoundMouth, \amplitudeNostrilFlare,
			\amplitudeMouthOpen, \volumeAbdomen, \volumeThorax, \lengthUtterance,
			\lengthInspiration, \urgencyLimit];
		extraKeys = [\tidalRate, \tidalVolume];
		// Mood, age and health, after physiology.md: calm breathing is long and deep, anxious
		// breathing fast and shallow; older speakers say less on a breath; people with asthma
		// inspire more slowly and more often; louder speech starts from higher volumes. The
		// tired and trained speakers are not from physiology.md (see BreathParams' help).
		presets = IdentityDictionary[
			\neutral -> [],
			\calm -> [\capacityLung, 110, \mouthVsNose, 0.8, \prosodyRate, 0.9, \amplitudeBreathingSound, 0.25, \tidalRate, 10],
			\anxious -> [\capacityLung, 35, \mouthVsNose, 0.1, \prosodyRate, 1.25, \amplitudeBreathingSound, 0.85,
				\openingInspirationChannels, 0.9, \tidalRate, 22],
			\elderly -> [\capacityLung, 45, \normSyllables, 1.4, \prosodyRate, 0.85, \amplitudeBreathingSound, 0.6],
			\asthmatic -> [\capacityLung, 40, \lengthInspiration, 1.0, \amplitudeBreathingSound, 0.8, \tidalRate, 20],
			\loud -> [\speakingLoudness, 2.5, \capacityLung, 80, \amplitudeBreathingSound, 0.7],
			\tired -> [\prosodyRate, 0.8, \capacityLung, 50, \speakingLoudness, 0.7, \amplitudeBreathingSound, 0.7,
				\mouthVsNose, 0.7, \amplitudeNeckMotion, 1.5],
			\trained -> [\capacityLung, 100, \normSyllables, 2.4, \amplitudeBreathingSound, 0.3, \thoraxVsAbdomen, 0.3,
				\mouthVsNose, 0.4]
		];
		lowLevelKeys.do { |key| specs[key].default = this.new.lowLevel[key] };
	}

	// Parameters from a preset (a name in `presets`), then pairs on top of it.
	*preset { |name ... pairs|
		var preset = presets[name.asSymbol];
		if(preset.isNil) {
			Error("BreathParams: unknown preset %; known: %".format(name.asCompileString, presets.keys.asArray.sort)).throw
		};
		^this.new(*preset).set(*pairs)
	}

	// As set, but a value out of its range is an Error, not clipped: for pipelines.
	*checkStrictly { |... pairs|
		pairs.pairsDo { |key, value|
			var spec = specs[key.asSymbol];
			if(spec.isNil) { Error("BreathParams: unknown parameter %; known: %".format(key.asCompileString, this.keys)).throw };
			if(value.isNumber.not or: { value.isNaN } or: { value < spec.minval } or: { value > spec.maxval }) {
				Error("BreathParams: % = % is outside %..%".format(key, value, spec.minval, spec.maxval)).throw
			};
		};
	}

	// A BreathParams from what a user may give: nil (the defaults), a BreathParams, or pairs.
	*from { |params|
		^case
		{ params.isNil } { this.new }
		{ params.isKindOf(BreathParams) } { params }
		{ params.isArray } { this.new(*params) }
		{ Error("Breather: params must be a BreathParams or name-value pairs, not %".format(params.class.name)).throw }
	}

	*new { |... pairs|
		^super.new.init.set(*pairs)
	}

	*keys { ^abstractKeys ++ lowLevelKeys ++ extraKeys }

	*default { |key|
		var spec = specs[key];
		if(spec.isNil) { Error("BreathParams: unknown parameter %".format(key.asCompileString)).throw };
		^spec.default
	}

	init {
		values = IdentityDictionary.new;
		(abstractKeys ++ extraKeys).do { |key| values[key] = specs[key].default };
		pins = IdentityDictionary.new;
	}

	// set(\capacityLung, 80, \volumeThorax, 0.2, ...): abstract values are set, low-level
	// values are pinned. All pairs are checked before any is applied.
	set { |... pairs|
		var checked;
		if(pairs.size.odd) {
			Error("BreathParams.set: give name, value pairs, not % arguments".format(pairs.size)).throw
		};
		checked = pairs.clump(2).collect { |pair| [pair[0].asSymbol, this.prCheck(pair[0], pair[1])] };
		checked.do { |pair|
			if(lowLevelKeys.includes(pair[0])) { pins[pair[0]] = pair[1] } { values[pair[0]] = pair[1] }
		};
		this.changed(\params, checked.collect(_.first));
	}

	pin { |key, value|
		if(lowLevelKeys.includes(key.asSymbol).not) {
			Error("BreathParams.pin: % is not a low-level parameter; low-level ones are %"
				.format(key.asCompileString, lowLevelKeys)).throw
		};
		this.set(key, value);
	}

	unpin { |... keys|
		keys.do { |key|
			if(lowLevelKeys.includes(key.asSymbol).not) {
				Error("BreathParams.unpin: % is not a low-level parameter".format(key.asCompileString)).throw
			};
		};
		keys.do { |key| pins.removeAt(key.asSymbol) };
		this.changed(\params, keys);
	}

	isPinned { |key| ^pins[key.asSymbol].notNil }

	pinned { ^pins.copy }

	at { |key|
		key = key.asSymbol;
		if(specs[key].isNil) { Error("BreathParams: unknown parameter %".format(key.asCompileString)).throw };
		^if(lowLevelKeys.includes(key)) { this.lowLevel[key] } { values[key] }
	}

	// Equation 1 of Bernardet et al. (2017), as printed.
	lowLevel {
		var mouthVsNose = values[\mouthVsNose], breathing = values[\amplitudeBreathingSound];
		var opening = values[\openingInspirationChannels], capacity = values[\capacityLung];
		var thoraxVsAbdomen = values[\thoraxVsAbdomen];
		var lengthUtterance = (capacity / values[\speakingLoudness]).sqrt * values[\normSyllables];
		var result = (
			amplitudeSoundNose: mouthVsNose * breathing,
			amplitudeSoundMouth: (1 - mouthVsNose) * breathing,
			amplitudeNostrilFlare: mouthVsNose * opening,
			amplitudeMouthOpen: (1 - mouthVsNose) * opening,
			volumeAbdomen: thoraxVsAbdomen * capacity / 100,
			volumeThorax: (1 - thoraxVsAbdomen) * capacity / 100,
			lengthUtterance: lengthUtterance,
			lengthInspiration: capacity / 100,
			urgencyLimit: lengthUtterance * urgencyFactor
		);
		pins.keysValuesDo { |key, value| result[key] = value };
		// urgencyLimit follows a pinned lengthUtterance unless it is pinned itself.
		if(pins[\lengthUtterance].notNil and: { pins[\urgencyLimit].isNil }) {
			result[\urgencyLimit] = result[\lengthUtterance] * urgencyFactor
		};
		// The independent parameters travel with the low-level ones.
		[\speakingLoudness, \prosodyRate, \amplitudeNeckMotion, \tidalRate, \tidalVolume].do { |key|
			result[key] = values[key]
		};
		^result
	}

	copy {
		var other = BreathParams.new;
		other.prSetAll(values.copy, pins.copy);
		^other
	}

	storeArgs { ^values.asKeyValuePairs ++ pins.asKeyValuePairs }

	printOn { |stream| stream << "BreathParams(" <<<* this.storeArgs << ")" }

	prSetAll { |argValues, argPins| values = argValues; pins = argPins }

	prCheck { |key, value|
		var spec, clipped;
		if(key.isKindOf(Symbol).not and: { key.isKindOf(String).not }) {
			Error("BreathParams: a parameter name must be a Symbol, not %".format(key.asCompileString)).throw
		};
		spec = specs[key.asSymbol];
		if(spec.isNil) {
			Error("BreathParams: unknown parameter %; known: %".format(key.asCompileString, this.class.keys)).throw
		};
		if(value.isNumber.not or: { value.isNaN } or: { value.abs == inf }) {
			Error("BreathParams: % must be a finite number, not %".format(key, value.asCompileString)).throw
		};
		clipped = spec.constrain(value);
		if(clipped != value) {
			"BreathParams: % = % is outside %..%; clipped to %".format(key, value, spec.minval, spec.maxval, clipped).warn
		};
		^clipped
	}
}
