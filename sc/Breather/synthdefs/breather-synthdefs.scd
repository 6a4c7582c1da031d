// Breather's SynthDefs. Evaluating this file returns them as an Array; Breather adds them
// to the server, and the offline renderer writes them into its Score. A sound designer can
// edit this file and run Breather.loadSynthDefs(s) again, live, without recompiling.
//
// breatherControl  one per character: writes lung, thorax, abdomen, neck, nostril, mouth,
//                  the state (its code in BreatherProtocol.stateNames), jaw, viseme,
//                  visemeNext and visemeBlend (BreatherMirror.valueNames) to an audio bus,
//                  a channel each; the state comes in the same bundles as the ramps, so frames
//                  carry it in step with the values. The lung follows the paper's linear functions:
//                  each `t_ramp` starts a straight line from where the lung is to `target`
//                  that ends `rampTime` seconds later, counted in whole samples from the first
//                  sample of the bundle's control block (lengthInspiration up, lengthSpeech
//                  down: BreathPlanner.lungMessage). Thorax, abdomen and neck are the lung scaled to their
//                  maxima, a full speech breath being BreatherMapping.fullBreath (0.2) of
//                  vital capacity. Nostril and
//                  mouth open on a trapezoid during the inspiration; the mouth also follows
//                  the speech's amplitude. The jaw and the visemes come from the mouth
//                  track on `mouthBus` (breatherMouthTrack); the jaw also opens with the
//                  mouth for the in-breath.
// breatherBreath   one inspiration sound: a take of the nose and of the mouth sounds, each
//                  at its own loudness, through a high shelf of `bright` dB (the breath's
//                  variation), under one trapezoid envelope.
// breatherSpeech   one utterance from the sidecar's WAV, from its first voiced frame.
//                  Both players fade out over `fade` s and free themselves when `gate` goes
//                  to 0 (Breather.stop sends both, from BreathPlanner.stopFade; interrupt
//                  and skip from BreathPlanner.interruptFade): no click.
//                  The fade starts at full level, so the first sample is not delayed.
// breatherMouthTrack  the mouth track of one utterance (the sidecar's 4-channel file at
//                  1 kHz: viseme, visemeNext, visemeBlend, jaw), from the frame of the
//                  speech's first voiced sample, started in the same bundle as its
//                  breatherSpeech, so in the same control block; it fades and frees with it.
//                  No interpolation: a viseme is a code, and each step is a millisecond.
// breatherMirror   samples the control bus at `rate` and sends it to the language, and
//                  answers marks, by which the language times each frame (BreatherFrameClock).
// breatherStem     (offline) copies the speech to its own output channel.
// breatherFrames   (offline) writes the control values at each frame time into buffers.
[
	SynthDef(\breatherControl, { |out = 0, speechBus = 0, mouthBus = 0, volumeThorax = 0.3, volumeAbdomen = 0.3,
		neck = 3, flare = 0.18, mouthOpen = 0.42, openAttack = 0.15, openSustain = 0.3,
		openRelease = 0.15, jaw = 4|
		// jaw: the mouth's opening per unit of the speech's amplitude: a follower level of
		// 1 / jaw (0.25, a loud syllable after the speech gain) opens it fully.
		// An envelope segment counts its samples and ends on its target, however long: a slew
		// limiter's float32 step, rounded at each sample, drifted by up to 0.5% of a ramp (issue
		// 24 item 19). EnvGen truncates the segment's samples: half a sample more keeps the count.
		var samples = (\rampTime.kr(0) * SampleRate.ir).round.max(1);
		var lung = EnvGen.ar(Env([0, \target.kr(0)], [(samples + 0.5) * SampleDur.ir]), \t_ramp.tr(0));
		var breath = lung / BreatherMapping.fullBreath;
		var open = EnvGen.ar(Env([0, 1, 1, 0], [openAttack, openSustain, openRelease]), \t_open.tr(0));
		var speaking = Amplitude.ar(In.ar(speechBus), 0.01, 0.08) * jaw;
		var track = In.ar(mouthBus, 4);  // viseme, visemeNext, visemeBlend, jaw; 0 (sil) when silent
		Out.ar(out, [lung, breath * volumeThorax, breath * volumeAbdomen, breath * neck,
			open * flare, max(open * mouthOpen, speaking.min(1)), \phase.ar(0),
			max(open * mouthOpen, track[3]), track[0], track[1], track[2]]);
	}),

	SynthDef(\breatherBreath, { |out = 0, noseBuf = 0, mouthBuf = 0, noseAmp = 0.15, mouthAmp = 0.35,
		attack = 0.15, sustain = 0.3, release = 0.15, offset = 0, bright = 0, brightFreq = 2000, pan = 0,
		gate = 1, fade = 0.01|
		var env = EnvGen.ar(Env([0, 1, 1, 0], [attack, sustain, release]), doneAction: Done.freeSelf)
			* EnvGen.ar(Env.cutoff(fade), gate, doneAction: Done.freeSelf);
		// offset: a share of the room the breath leaves in the take; a take shorter than the
		// breath loops (the default takes loop seamlessly).
		var play = { |buf|
			var room = (BufFrames.kr(buf) - ((attack + sustain + release) * BufSampleRate.kr(buf))).max(0);
			PlayBuf.ar(1, buf, BufRateScale.kr(buf), startPos: offset * room, loop: 1)
		};
		var sig = BHiShelf.ar((play.(noseBuf) * noseAmp) + (play.(mouthBuf) * mouthAmp), brightFreq, 1, bright);
		Out.ar(out, Pan2.ar(sig, pan) * env);
	}),

	SynthDef(\breatherSpeech, { |out = 0, speechBus = 0, buf = 0, startPos = 0, amp = 0.7, pan = 0, gate = 1, fade = 0.01|
		// amp is smoothed over 20 ms (BreathPlanner.speechLag), so that a glide's steps do not
		// zipper; Lag starts at the first value, so the first sample is at full level.
		var sig = PlayBuf.ar(1, buf, BufRateScale.kr(buf), startPos: startPos, doneAction: Done.freeSelf) * Lag.kr(amp, 0.02)
			* EnvGen.ar(Env.cutoff(fade), gate, doneAction: Done.freeSelf);
		Out.ar(out, Pan2.ar(sig, pan));
		Out.ar(speechBus, sig);
	}),

	SynthDef(\breatherMouthTrack, { |mouthBus = 0, buf = 0, startPos = 0, gate = 1, fade = 0.01|
		var env = EnvGen.ar(Env.cutoff(fade), gate, doneAction: Done.freeSelf);
		var frame = Sweep.ar(0, BufSampleRate.ir(buf)) + startPos;
		var track = BufRd.ar(4, buf, frame.min(BufFrames.ir(buf) - 1), loop: 0, interpolation: 1);
		// Done at the track's end, which is the speech file's end.
		Line.kr(0, 0, (BufFrames.ir(buf) - startPos).max(0) / BufSampleRate.ir(buf), doneAction: Done.freeSelf);
		Out.ar(mouthBus, [track[0], track[1], track[2] * env, track[3] * env]);
	}),

	// The demo's recorder: the first two outputs to a file.
	SynthDef(\breatherRecord, { |buf = 0| DiskOut.ar(buf, In.ar(0, 2)) }),

	// Offline only: the speech alone, as a stem of the render.
	SynthDef(\breatherStem, { |in = 0, out = 0| Out.ar(out, In.ar(in)) }),

	// Offline only: the control values at each frame time, interleaved in a mono buffer,
	// `chunk` frames in `bufA`, the next `chunk` in `bufB`, and so on (BreatherFrameFiles).
	// Demand-rate writes, at the ticks only: half the cost of a BufWr at every sample.
	SynthDef(\breatherFrames, { |in = 0, bufA = 0, bufB = 1, chunk = 3600, rate = 60|
		var tick = Impulse.ar(rate), n = BreatherMirror.valueNames.size;
		Demand.ar(tick, 0, In.ar(in, n).collect { |value, k|
			Dbufwr(value, Ddup(chunk, Dseq([bufA, bufB], inf)), Dseq([Dseries(k, n, chunk)], inf), 0)
		});
	}),

	// A frame at each tick: the values and the frame's count. A mark (`mark` set to its
	// id, in a time-tagged bundle) answers at the first sample of its control block with its
	// id, the count of the last frame and the samples since that frame's tick: what
	// BreatherFrameClock turns into each frame's time. Counted as floats, frames are exact for
	// 2^24 of them; the samples since a tick are fewer than a frame's.
	SynthDef(\breatherMirror, { |in = 0, rate = 60|
		var values = In.ar(in, BreatherMirror.valueNames.size);
		var tick = Impulse.ar(rate);
		var count = PulseCount.ar(tick);
		var mark = T2A.ar(\mark.tr(0));
		SendReply.ar(mark, '/breather/mark', [mark, count, Sweep.ar(tick, SampleRate.ir)]);
		SendReply.ar(tick, '/breather/frame', values ++ [count]);
	})
]
