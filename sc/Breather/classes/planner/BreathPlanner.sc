/*
BreathPlanner: turns breath groups and parameters into a timeline and timed server messages.

It has no state and does no I/O, so the real-time player (Breather) and the offline
renderer (BreatherRender) build the same timeline and the same messages from the same
plan: one planner, two players. A plan is an Event of durations and levels; `step` places
it in time (inspiration, expiration, end); the messages are what the server gets at each of
those moments and at each turn of quiet (tidal) breathing. Node, bus and buffer numbers come
in an Event `ids`: (players, control, breathNode, speechNode, speechBuf, noseBuf, mouthBuf,
out, speechBus, mouthBus, and optionally trackNode and trackBuf (the speech's mouth track),
breathOut, speechOut and pan); `players` is the group the breath sounds and speech play in.

Lung volume is the share of vital capacity breathed in above the end of the last breath.
The paper leaves its dependence on the coming speech open; `volumeLung` takes it from
physiology.md: young adults use 10-20% of vital capacity per breath group, more before
longer groups, and louder speech starts from higher volumes. So a group of 3 s of speech
takes 0.145, 1 s 0.075, 8 s 0.32, all scaled by speakingLoudness ** 0.25, within 0.05..0.4.

In the natural styles (all but \paper) a breath also carries air debt. The lung signal is
the volume above the end level of a breath group at rest (about 40% VC). A group may not
start above `maxOnset` (60% VC, the top of the 35-60% VC range young adults speak in), so a
group that needs more ends below rest, by at most `maxDebt` (35% VC); the next breath
starts from there and is deeper, paying back `recoveryShare` of the debt and carrying the
rest, so that over long groups the level drifts down and over short ones it recovers (the
previous utterance predicts a breath: Kallay et al. 2018). BreathVariation varies each
breath's length, depth and sound, from the character's seed.
*/
BreathPlanner {
	// The speech estimate, shared with the sidecar (breather.protocol, held together by a test).
	classvar <secondsPerSyllable = 0.215, <defaultRate = 175;
	// volumeLung = (base + perSecond * lengthSpeech) * loudness ** loudnessExponent, within volumeRange.
	classvar <volumeBase = 0.04, <volumePerSecond = 0.035, <loudnessExponent = 0.25, <volumeRange = #[0.05, 0.4];
	// The TTS renders at full volume; loudness is the server's gain, sqrt so that twice as
	// loud is not twice the amplitude, and bounded so that loud voices do not clip.
	classvar <ttsVolume = 1.0, <speechGain = 0.7, <maxSpeechGain = 1.5;
	// Each breath take is brought to BreathSounds.referenceRms (-20 dBFS) on load. Read speech
	// has its inhalations 10-30 dB below the speech (issue 8's figure); breathLevel (-11 dB),
	// with Equation 1's default amplitudes, puts ours near 18 dB below (measured over
	// examples/passage.txt, the median of the groups): audible on headphones, not a gasp.
	// amplitudeBreathingSound scales both amplitudes, so each doubling of it is +6 dB.
	// breathBelowSpeech is that target, in dB: both voices' takes must keep within 2 dB of it
	// (tests/python/test_natural_render.py).
	classvar <breathLevel = 0.28, <breathBelowSpeech = -18;
	// Deeper breaths sound louder: loudness = sqrt(volume / typicalBreath), within breathLoudnessRange.
	classvar <typicalBreath = 0.15, <breathLoudnessRange = #[0.5, 1.6];
	// Nostrils and mouth open on a trapezoid: these shares of the inspiration.
	classvar <openShape = #[0.25, 0.5, 0.25];
	// Natural sizing (every style but \paper, which keeps lengthInspiration as Equation 1 gives
	// it): inspiration lengthens with the speech that follows (Whalen & Kinsella-Shaw 1997;
	// Fuchs et al. 2013), as lengthInspiration * (inspirationFloor + inspirationPerSecond *
	// lengthSpeech), the factor within inspirationRange. A typical group (3.1 s of speech)
	// keeps lengthInspiration; 1 s gets a catch-breath of 0.66 of it, 8 s up to 1.6 times it.
	classvar <inspirationFloor = 0.5, <inspirationPerSecond = 0.16, <inspirationRange = #[0.5, 1.6];
	// A pause after a sentence and after a paragraph before the next breath (natural styles),
	// as readers take at those boundaries. A sentence ends at the breaks sentenceBreaks: the
	// parser's sentence marks (breather.groups.SENTENCE_MARKS), "…" among them, as a reader
	// pauses at a trailing-off at least as long as at a period ("..." breaks as ".").
	classvar <sentencePause = 0.15, <paragraphPause = 0.4, <sentenceBreaks = #[".", "!", "?", "…"];
	// Quiet breathing: about 40% of each cycle inspiring (physiology.md, against 10% in speech).
	classvar <tidalInShare = 0.4;
	// Air debt (natural styles): a group starts at most maxOnset above rest (60% VC), ends at
	// most maxDebt below it (35% VC), and each breath pays back recoveryShare of the debt.
	classvar <maxOnset = 0.2, <maxDebt = 0.05, <recoveryShare = 0.6;
	// After `stop`: the lung falls back to rest in restTime s (as at 1 VC per second from the
	// deepest breath), and the sounds fade over stopFade s: long enough not to click,
	// short enough to sound like a cut.
	classvar <restTime = 0.4, <stopFade = 0.01;
	// `interrupt(\now)` and `skip` fade the sounds over interruptFade s: 20 ms, a linear fade
	// (Env.cutoff) that is inaudible as a click on speech and breath noise (a step of at most
	// 1/960 of the level a sample at 48 kHz) and short enough to be heard as a cut.
	classvar <interruptFade = 0.02;
	// Glides (Breather.glide, morph) reach the server as steps this many seconds apart; the
	// speech player smooths each step over speechLag s.
	classvar <glideStep = 0.02, <speechLag = 0.02;
	// A drawn take (0..1) becomes an Integer below this, then wraps over however many takes
	// there are: evenly enough for any number of takes up to a few dozen.
	classvar <takesKey = 997;

	*volumeLung { |lengthSpeech, low|
		var loudness = (low[\speakingLoudness] ? 1) ** loudnessExponent;
		^((volumeBase + (volumePerSecond * lengthSpeech.max(0))) * loudness).clip(*volumeRange)
	}

	*ratePerMinute { |low| ^defaultRate * (low[\prosodyRate] ? 1) }

	// Speech length when the sidecar could not measure it, from the syllable budget.
	*estimatedSpeech { |syllables, low| ^syllables * secondsPerSyllable / (low[\prosodyRate] ? 1) }

	*speechAmp { |low| ^(speechGain * this.loudnessGain(low)).min(maxSpeechGain) }

	// How much louder than at speakingLoudness 1: speech and breaths alike, so that the
	// breath-to-speech level stays where breathLevel puts it.
	*loudnessGain { |low| ^(low[\speakingLoudness] ? 1).sqrt.min(maxSpeechGain / speechGain) }

	// The arguments of a /breather/group request (BreatherProtocol), after its id and reply
	// port. In the natural styles the budget of each group strays from the character's
	// (BreathVariation.budgetFactor, by the seed, the text's `serial` and the offset).
	*groupRequestArgs { |textId, offset, low, markers = "", lang = "", voice = "", style, serial = 0|
		var factor = if(this.isPaper(low)) { 1 } { BreathVariation.budgetFactor(low[\seed], serial, offset) };
		^[textId, offset, low[\lengthUtterance] * factor, low[\urgencyLimit] * factor, markers, lang,
			this.ratePerMinute(low), ttsVolume, voice, (style ? BreatherProtocol.defaultStyle).asString,
			low[\seed] ? BreathVariation.defaultSeed]
	}

	// The plan for one group. `group` holds what the sidecar said: status, duration,
	// speechStart, speechEnd (seconds in the file), syllables. `index` counts the breaths of
	// a take (the variation's key), `debt` is the air debt the last group left (VC below rest).
	*groupPlan { |group, low, index = 0, debt = 0|
		var measured = group[\status] == "ok";
		var lengthSpeech = if(measured) { group[\speechEnd] - group[\speechStart] } {
			group[\duration] ?? { this.estimatedSpeech(group[\syllables] ? low[\lengthUtterance], low) }
		};
		var need = this.volumeLung(lengthSpeech, low), paper = this.isPaper(low);
		var draws = if(paper) { (duration: 0, depth: 0, level: 0, bright: 0, take: index, offset: 0) } {
			BreathVariation.breath(low[\seed], index)
		};
		var onset = need, debtAfter = 0, inhaled;
		debt = if(paper) { 0 } { debt ? 0 };
		if(paper.not) {
			onset = (need * (1 + (BreathVariation.depthSpread * draws[\depth]))).min(maxOnset) - (debt * (1 - recoveryShare));
			debtAfter = (need - onset).clip(0, maxDebt);
		};
		inhaled = onset + debt;
		^(
			lengthInspiration: this.lengthInspiration(lengthSpeech, low) * (1 + (BreathVariation.durationSpread * draws[\duration])),
			lengthSpeech: lengthSpeech.max(0.01),
			volumeLung: onset,
			debt: debt,
			debtAfter: debtAfter,
			inhaled: inhaled,
			measured: measured,
			speechStart: if(measured) { group[\speechStart] } { 0 },
			fileDuration: if(measured) { group[\duration] } { 0 },
			speechAmp: this.speechAmp(low),
			// Which take of the breath sounds (any Integer, wrapped over the takes; \paper plays
			// them in turn) and where in it (a share of the room the breath leaves in the take).
			take: if(paper) { index } { (draws[\take] * takesKey).floor.asInteger },
			breathOffset: draws[\offset],
			bright: BreathVariation.brightSpread * draws[\bright],
			breathLoudness: (inhaled / typicalBreath).sqrt.clip(*breathLoudnessRange) * (BreathVariation.levelSpread * draws[\level]).dbamp
		)
	}

	// The debt a group leaves for the next breath.
	*debtAfter { |plan| ^plan[\debtAfter] ? 0 }

	// Whether the breath is sized the paper's way: low[\style] is the character's placement style.
	// The longest inspiration there can be: the longest lengthInspiration, sized and varied.
	*maxBreathSeconds {
		^BreathParams.specs[\lengthInspiration].maxval * inspirationRange[1] * (1 + BreathVariation.durationSpread)
	}

	*isPaper { |low| ^(low[\style] ? BreatherProtocol.defaultStyle).asSymbol == \paper }

	*lengthInspiration { |lengthSpeech, low|
		if(this.isPaper(low)) { ^low[\lengthInspiration] };
		^low[\lengthInspiration] * (inspirationFloor + (inspirationPerSecond * lengthSpeech)).clip(*inspirationRange)
	}

	// Seconds between the end of `group`'s speech and the next breath: none for \paper.
	*pauseAfter { |group, low|
		if(this.isPaper(low)) { ^0 };
		^case
		{ group[\break] == "\n" } { paragraphPause }
		{ sentenceBreaks.includesEqual(group[\break] ? "") } { sentencePause }
		{ 0 }
	}

	// An inspiration begun before the group is known: `syllables` (the budget when nil),
	// spoken at the rate.
	*estimatedPlan { |low, index = 0, debt = 0, syllables|
		^this.groupPlan((status: "estimated", syllables: syllables ? low[\lengthUtterance]), low, index, debt)
	}

	// A breath made to last `seconds` (to end where its speech must begin), when that is at
	// least half its planned length; otherwise it keeps its length (it comes late). Returns the plan.
	*fitInspiration { |plan, seconds|
		if(seconds >= (plan[\lengthInspiration] / 2)) { plan[\lengthInspiration] = seconds };
		^plan
	}

	// Where a plan falls in time when its inspiration begins at `time`: the one timeline
	// step of both players. A held breath moves the `expiration` later.
	*step { |plan, time, expiration|
		expiration = expiration ?? { time + plan[\lengthInspiration] };
		^(inspiration: time, expiration: expiration, end: expiration + plan[\lengthSpeech])
	}

	*tidalPlan { |low|
		var period = 60 / low[\tidalRate];
		^(period: period, inspiration: tidalInShare * period, expiration: (1 - tidalInShare) * period,
			volume: low[\tidalVolume])
	}

	*controlSettings { |low|
		^[\volumeThorax, low[\volumeThorax], \volumeAbdomen, low[\volumeAbdomen],
			\neck, low[\amplitudeNeckMotion], \flare, low[\amplitudeNostrilFlare],
			\mouthOpen, low[\amplitudeMouthOpen]]
	}

	// The lung's next straight line: from where it is to `target`, reached `seconds` later
	// (whole samples, counted on the server from the bundle's control block), whatever level
	// it starts from. `more`: other controls of the control synth, in the same message.
	*lungMessage { |ids, target, seconds ... more|
		^[\n_set, ids[\control], \target, target, \rampTime, seconds, \t_ramp, 1] ++ more
	}

	*inspirationMessages { |plan, low, ids|
		var length = plan[\lengthInspiration];
		var ramp = openShape * length;
		var messages = [
			this.lungMessage(ids, plan[\volumeLung], length,
				\openAttack, ramp[0], \openSustain, ramp[1], \openRelease, ramp[2], \t_open, 1,
				\phase, BreatherProtocol.stateCode(\inspiration), *this.controlSettings(low))
		];
		if(ids[\breathNode].notNil) {
			messages = messages.add(this.breathMessage(plan, low, ids, ramp));
		};
		^messages
	}

	// The breath sound: a take of each kind (ids: noseBufs, mouthBufs and their gains to the
	// reference loudness), at the levels of Equation 1 and the plan.
	*breathMessage { |plan, low, ids, ramp|
		var level = plan[\breathLoudness] * breathLevel * this.loudnessGain(low);
		var nose = plan[\take] % ids[\noseBufs].size, mouth = plan[\take] % ids[\mouthBufs].size;
		^[\s_new, \breatherBreath, ids[\breathNode], 0, ids[\players],
			\out, ids[\breathOut] ? ids[\out], \pan, ids[\pan] ? 0, \noseBuf, ids[\noseBufs][nose], \mouthBuf, ids[\mouthBufs][mouth],
			\noseAmp, low[\amplitudeSoundNose] * level * ids[\noseGains][nose],
			\mouthAmp, low[\amplitudeSoundMouth] * level * ids[\mouthGains][mouth],
			\attack, ramp[0], \sustain, ramp[1], \release, ramp[2], \offset, plan[\breathOffset],
			\bright, plan[\bright], \brightFreq, BreathVariation.brightFreq]
	}

	// A correction during an inspiration begun on an estimate, `elapsed` seconds into it:
	// from where the lung is, reach the measured volume (plan's volumeLung) at the end of the
	// inspiration (plan's lengthInspiration).
	*adjustMessages { |plan, elapsed, ids|
		^[this.lungMessage(ids, plan[\volumeLung], (plan[\lengthInspiration] - elapsed).max(0.01))]
	}

	// The breath out: from the onset to the debt the group leaves (natural styles) or to rest,
	// on the speech's last voiced sample: the ramp and the speech start in one control block.
	*expirationMessages { |plan, ids|
		var messages = [this.lungMessage(ids, plan[\debtAfter].neg, plan[\lengthSpeech],
			\phase, BreatherProtocol.stateCode(\expiration))];
		if(plan[\measured] and: { ids[\speechNode].notNil }) {
			messages = messages.add([\s_new, \breatherSpeech, ids[\speechNode], 0, ids[\players],
				\out, ids[\speechOut] ? ids[\out], \pan, ids[\pan] ? 0, \speechBus, ids[\speechBus], \buf, ids[\speechBuf],
				\startPos, plan[\speechFrame] ? 0, \amp, plan[\speechAmp]]);
			// The mouth track from the same moment: the same bundle, the same control block.
			if(ids[\trackNode].notNil) {
				messages = messages.add([\s_new, \breatherMouthTrack, ids[\trackNode], 0, ids[\players],
					\mouthBus, ids[\mouthBus], \buf, ids[\trackBuf], \startPos, plan[\trackFrame] ? 0]);
			};
		};
		^messages
	}

	*tidalInMessages { |tidal, ids|
		^[this.lungMessage(ids, tidal[\volume], tidal[\inspiration], \phase, BreatherProtocol.stateCode(\idle))]
	}

	*tidalOutMessages { |tidal, ids| ^[this.lungMessage(ids, 0, tidal[\expiration])] }

	// After a stop: the sounds fade out and free themselves, the lung goes back to rest.
	*stopMessages { |ids, fade|
		^this.fadeMessages(ids, fade) ++ this.restMessages(ids)
	}

	// The sounds playing (breath and speech) fade out over `fade` s (stopFade) and free themselves.
	*fadeMessages { |ids, fade| ^[[\n_set, ids[\players], \gate, 0, \fade, fade ? stopFade]] }

	// One step of a glide: the speech's gain and the body's amplitudes at their values now.
	// The breath sounds keep the level each breath began with (a breath lasts under 2 s).
	*glideMessages { |low, ids|
		^[[\n_set, ids[\players], \amp, this.speechAmp(low)], [\n_set, ids[\control]] ++ this.controlSettings(low)]
	}

	// Where the words of a group end, in bytes of its text and in seconds of its speech:
	// [[cut, seconds], ...], one per word, cut being the byte where the next word begins
	// (so the white space after a word is the word's), the last one the group's `end`.
	// Speech time is shared out by syllables: each word's weight is its vowel groups (a, e,
	// i, o, u, y; any non-ASCII letter counts as a vowel), a digit counts one, and every word
	// at least one; word i ends at lengthSpeech * (weights up to i) / (all the weights).
	// The sidecar cannot tell word times (espeak-ng renders a group to one file), so this
	// is an estimate: see Breather's help for its measured accuracy.
	*wordEnds { |string, start, end, lengthSpeech|
		var words = List.new, i = start, total, sum = 0;
		end = end.min(string.size);
		while { i < end } {
			var weight = 0, inVowel = false, wordEnd;
			while { i < end and: { string[i].isSpace } } { i = i + 1 };
			if(i < end) {
				while { i < end and: { string[i].isSpace.not } } {
					var c = string[i], vowel = "aeiouyAEIOUY".includes(c) or: { c.ascii < 0 or: { c.ascii > 127 } };
					if(c.isDecDigit) { weight = weight + 1; inVowel = false } {
						if(vowel and: { inVowel.not }) { weight = weight + 1 };
						// UTF-8 continuation bytes continue the vowel of their lead byte
						inVowel = vowel;
					};
					i = i + 1;
				};
				wordEnd = i;
				while { i < end and: { string[i].isSpace } } { i = i + 1 };
				words.add([i, weight.max(1)]);
			};
		};
		if(words.isEmpty) { ^[[end, lengthSpeech]] };
		words.last[0] = end;
		total = words.sum(_[1]);
		^words.collect { |w| sum = sum + w[1]; [w[0], lengthSpeech * sum / total] }.asArray
	}

	// The cut of a group `elapsed` s into its speech: for \now the end of the last word
	// finished (the word being spoken is not), for \word the end of the word being spoken.
	// Returns [byte, seconds into the speech].
	*cutAt { |words, elapsed, when, start|
		if(when == \now) {
			^words.reverse.detect { |w| w[1] <= elapsed } ?? { [start, 0] }
		};
		^words.detect { |w| w[1] >= elapsed } ?? { words.last }
	}

	*restMessages { |ids|
		^[this.lungMessage(ids, 0, restTime, \phase, BreatherProtocol.stateCode(\idle))]
	}

	*holdMessages { |ids| ^[[\n_set, ids[\control], \phase, BreatherProtocol.stateCode(\hold)]] }

	*idleMessages { |ids| ^[[\n_set, ids[\control], \phase, BreatherProtocol.stateCode(\idle)]] }
}
