/*
BreathVariation: the seeded randomness that keeps two breaths from being the same.

People never take the same breath twice: cycles vary by more than half their mean (3.84 +-
2.05 s, Winkworth et al. 1995), and so do the depth, the length and the sound of each
inspiration. In the natural styles (\reading, \spontaneous) the planner draws, for each
breath, how much longer or shorter, deeper or shallower, louder or softer and brighter or
darker it is than the plan, which take of the breath sounds it plays and from where; and,
for each group asked for, how far its syllable budget strays from the character's. \paper
draws nothing.

A draw is a pure function of the seed, a key and the name of what is drawn (a hash, not a
running stream), so the same seed gives the same take whatever order things are asked in,
a render is repeatable, and a group asked for again after a parameter change or a sidecar
restart gets the budget it had. A live character's seed defaults to one made from its name,
so that a crowd saying the same text does not breathe in unison; a render's to `defaultSeed`.
*/
BreathVariation {
	// Seeds are 0..maxSeed (2 ** 31 - 1: what a 32-bit Integer and the command line share).
	classvar <defaultSeed = 1, <maxSeed = 2147483647;
	// The Lehmer (MINSTD) multiplier: mixing in Floats stays exact below 2 ** 53.
	classvar <mixMultiplier = 48271.0;
	// How far a breath strays from its plan, each drawn evenly within +-spread.
	// Inspiration length +-15% and depth +-10%: enough that no two are alike, small beside
	// the sizing by the coming speech (0.5..1.6 times) so that the sizing still shows.
	classvar <durationSpread = 0.15, <depthSpread = 0.1;
	// Breath level +-2 dB and a high shelf at `brightFreq` of +-3 dB: the spread of one
	// speaker's inhalations in loudness and spectral centre (Werner et al. 2021: both rise
	// with the speed of the inhalation).
	classvar <levelSpread = 2, <brightSpread = 3, <brightFreq = 2000;
	// A group's syllable budget is the character's times 2 ** (budgetSpread * u), u in -1..1:
	// 0.71..1.41 times. With the boundary placement this gives breath cycles with an SD near
	// 1 s on prose (the literature's 2.05 s spans speakers; within one it is narrower).
	classvar <budgetSpread = 0.5;

	// A seed as given: an Error unless it is an Integer 0..maxSeed.
	*checkSeed { |seed|
		if(seed.isKindOf(Integer).not or: { seed < 0 } or: { seed > maxSeed }) {
			Error("Breather: a seed is an Integer 0..%, not %".format(maxSeed, seed.asCompileString)).throw
		};
		^seed
	}

	// A live character's default seed: the same name always breathes the same way.
	*seedFor { |name| ^this.mix(name.asString.ascii) }

	// A number evenly in -1..1, from the seed, a key (an Integer or an Array of them) and a
	// name of what is drawn.
	*draw { |seed, key, what|
		var stream = Routine { loop { 1.0.rand2.yield } };
		stream.randSeed = this.mix([seed ? defaultSeed] ++ what.asString.ascii ++ key.asArray);
		^stream.next
	}

	// The numbers mixed into one seed 0..maxSeed, the same in every session (sclang's own
	// hash of an Array is not): a Lehmer step per number, in Floats, which hold it exactly.
	*mix { |numbers|
		var h = 0;
		numbers.do { |n| h = ((h * mixMultiplier) + n.asInteger.abs + 1) % maxSeed };
		^h.asInteger
	}

	// What one breath (the index-th of a take) draws: each in -1..1, but take and offset in 0..1.
	*breath { |seed, index|
		^(
			duration: this.draw(seed, index, \duration),
			depth: this.draw(seed, index, \depth),
			level: this.draw(seed, index, \level),
			bright: this.draw(seed, index, \bright),
			take: this.draw(seed, index, \take) + 1 / 2,
			offset: this.draw(seed, index, \offset) + 1 / 2
		)
	}

	// The factor on the syllable budget of the group asked for at `offset` of the serial-th text.
	*budgetFactor { |seed, serial, offset| ^2 ** (budgetSpread * this.draw(seed, [serial, offset], \budget)) }
}
