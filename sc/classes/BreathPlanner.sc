/*
BreathPlanner: turns breath groups and parameters into timed server messages.

It has no state and does no I/O, so the real-time player (Breather) and the offline
renderer (BreatherRender) build the same messages from the same plan: one planner, two
players. A plan is an Event of durations and levels; the messages are what the server
gets at the start of an inspiration, at the start of an expiration, and at each turn of
quiet (tidal) breathing. Node, bus and buffer numbers come in an Event `ids`:
(group, control, breathNode, speechNode, speechBuf, noseBuf, mouthBuf, out, speechBus).

Lung volume is the share of vital capacity breathed in above the end of the last breath.
The paper leaves its dependence on the coming speech open; `volumeLung` takes it from
physiology.md: young adults use 10-20% of vital capacity per breath group, more before
longer groups, and louder speech starts from higher volumes. So a group of 3 s of speech
takes 0.145, 1 s 0.075, 8 s 0.32, all scaled by speakingLoudness ** 0.25, within 0.05..0.4.
*/
BreathPlanner {
	classvar <secondsPerSyllable = 0.215, <defaultRate = 175, <referenceBreath = 0.2;

	*volumeLung { |lengthSpeech, low|
		var loudness = (low[\speakingLoudness] ? 1) ** 0.25;
		^((0.04 + (0.035 * lengthSpeech.max(0))) * loudness).clip(0.05, 0.4)
	}

	*ratePerMinute { |low| ^defaultRate * (low[\prosodyRate] ? 1) }

	// Speech length when the sidecar could not measure it, from the syllable budget.
	*estimatedSpeech { |syllables, low| ^syllables * secondsPerSyllable / (low[\prosodyRate] ? 1) }

	*speechAmp { |low| ^(0.7 * (low[\speakingLoudness] ? 1).sqrt).min(1.5) }

	// The plan for one group. `group` holds what the sidecar said: status, duration,
	// speechStart, speechEnd (seconds in the file), syllables. `index` counts groups, and
	// varies where the breath samples start.
	*groupPlan { |group, low, index = 0|
		var measured = group[\status] == "ok";
		var lengthSpeech = if(measured) { group[\speechEnd] - group[\speechStart] } {
			group[\duration] ?? { this.estimatedSpeech(group[\syllables] ? low[\lengthUtterance], low) }
		};
		var lengthInspiration = low[\lengthInspiration];
		var volume = this.volumeLung(lengthSpeech, low);
		^(
			lengthInspiration: lengthInspiration,
			lengthSpeech: lengthSpeech.max(0.01),
			volumeLung: volume,
			measured: measured,
			speechStart: if(measured) { group[\speechStart] } { 0 },
			fileDuration: if(measured) { group[\duration] } { 0 },
			speechAmp: this.speechAmp(low),
			breathOffset: (index * 0.37) % 2.5,
			// Deeper breaths sound louder.
			breathLoudness: (volume / 0.15).sqrt.clip(0.5, 1.6)
		)
	}

	// An inspiration begun before the group is known: the budget, spoken at the rate.
	*estimatedPlan { |low, index = 0|
		^this.groupPlan((status: "estimated", syllables: low[\lengthUtterance]), low, index)
	}

	*tidalPlan { |low|
		var period = 60 / low[\tidalRate];
		^(period: period, inspiration: 0.4 * period, expiration: 0.6 * period, volume: low[\tidalVolume])
	}

	*controlSettings { |low|
		^[\volumeThorax, low[\volumeThorax], \volumeAbdomen, low[\volumeAbdomen],
			\neck, low[\amplitudeNeckMotion], \flare, low[\amplitudeNostrilFlare],
			\mouthOpen, low[\amplitudeMouthOpen]]
	}

	*inspirationMessages { |plan, low, ids|
		var length = plan[\lengthInspiration];
		var ramp = [0.25, 0.5, 0.25] * length;
		var messages = [
			[\n_set, ids[\control], \target, plan[\volumeLung], \up, plan[\volumeLung] / length,
				\openAttack, ramp[0], \openSustain, ramp[1], \openRelease, ramp[2], \t_open, 1, \phase, 1]
				++ this.controlSettings(low)
		];
		if(ids[\breathNode].notNil) {
			messages = messages.add([\s_new, \breatherBreath, ids[\breathNode], 0, ids[\group],
				\out, ids[\out], \noseBuf, ids[\noseBuf], \mouthBuf, ids[\mouthBuf],
				\noseAmp, low[\amplitudeSoundNose] * plan[\breathLoudness],
				\mouthAmp, low[\amplitudeSoundMouth] * plan[\breathLoudness],
				\attack, ramp[0], \sustain, ramp[1], \release, ramp[2], \offset, plan[\breathOffset]]);
		};
		^messages
	}

	// A correction during an inspiration begun on an estimate: reach the measured volume
	// by the end of the inspiration, from where the lung is `elapsed` seconds in.
	*adjustMessages { |estimate, plan, elapsed, ids|
		var now = (estimate[\volumeLung] / estimate[\lengthInspiration] * elapsed).min(estimate[\volumeLung]);
		var left = (plan[\lengthInspiration] - elapsed).max(0.01);
		^[[\n_set, ids[\control], \target, plan[\volumeLung],
			\up, ((plan[\volumeLung] - now).abs / left).max(0.001), \down, ((plan[\volumeLung] - now).abs / left).max(0.001)]]
	}

	*expirationMessages { |plan, ids|
		var messages = [[\n_set, ids[\control], \target, 0, \down, plan[\volumeLung] / plan[\lengthSpeech], \phase, 2]];
		if(plan[\measured] and: { ids[\speechNode].notNil }) {
			messages = messages.add([\s_new, \breatherSpeech, ids[\speechNode], 0, ids[\group],
				\out, ids[\out], \speechBus, ids[\speechBus], \buf, ids[\speechBuf],
				\startPos, plan[\speechFrame] ? 0, \amp, plan[\speechAmp]]);
		};
		^messages
	}

	*tidalInMessages { |tidal, ids|
		^[[\n_set, ids[\control], \target, tidal[\volume], \up, tidal[\volume] / tidal[\inspiration], \phase, 0]]
	}

	*tidalOutMessages { |tidal, ids|
		^[[\n_set, ids[\control], \target, 0, \down, tidal[\volume] / tidal[\expiration]]]
	}

	// After a stop: back to rest within half a second.
	*restMessages { |ids|
		^[[\n_set, ids[\control], \target, 0, \down, 1, \phase, 0]]
	}

	*holdMessages { |ids| ^[[\n_set, ids[\control], \phase, 3]] }

	*idleMessages { |ids| ^[[\n_set, ids[\control], \phase, 0]] }
}
