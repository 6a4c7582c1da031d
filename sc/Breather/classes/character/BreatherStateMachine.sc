/*
BreatherStateMachine: how one character breathes, in time.

Its `state` is \idle (quiet tidal breathing), \inspiration, \expiration or \hold. It runs on
SystemClock in logical time. Every transition is planned from the one before, never from
when a message arrived, and reaches the server as a bundle time-tagged `latency` seconds
ahead, so the server acts on it sample-accurately and nothing drifts. While one group is
spoken the ledger (BreatherLedger) fetches the next, so no measurement falls inside an
inspiration. If the group is late anyway, the inspiration begins on an estimate and is
corrected when the group comes; if it is still missing when the inspiration ends, the
character holds its breath (a hold, counted) until it comes. The air debt a group leaves
(BreathPlanner) is carried to the next breath, and forgotten when the character rests. Speech starts from its first
voiced sample in the same bundle, so in the same control block, as the expiration ramp.
Plans and messages come from BreathPlanner; states and groups are announced to the
character's dependants and the mirror's clients.

It works on the character's server, rig (BreatherRig: node ids and buses) and ledger
(BreatherLedger: the texts and groups), and reaches the character itself, its `host`,
through a small interface only: `ready` and `freed` (its life), `lowLevel` (the parameters
of the moment), `lead`, `latency` and `epoch` (time zero of its events), and
`announce(what, mirrorArgs, delay ... changedArgs)` (to the mirror's clients and the
dependants). Any object that answers these will do, so the machine can be tested alone.

A change of state, Cmd-. or `stop` ends what was scheduled for the old state: each
scheduled step carries the `generation` it was made in, and runs only if it is still current.
*/
BreatherStateMachine {
	// The breath before a first group, as a person takes before an answer: long enough for
	// a first group request to come back, so that the breath is not an estimate. A
	// character's `lead` (Breather.lead) chooses it or 0: by default a `say` breathes in at
	// once, on an estimated plan, corrected when the group comes (Breather's help: Response).
	classvar <startLead = 0.25;
	// After becoming idle, the first quiet breath starts this much later.
	classvar <tidalDelay = 0.5;
	// A correction to an estimated inspiration needs this much of it left, or it would reach
	// the server after the inspiration ended.
	classvar <correctionMargin = 0.02;
	// Speech buffers, breath samples and nodes are freed this long after the server is done
	// with them (beyond `latency`): a margin for the server's own scheduling.
	classvar <freeMargin = 0.2;
	// Groups whose speech ended at most this long ago may not have been heard yet when the
	// server is found gone (ServerQuit comes seconds after it died): they are kept in `recent`.
	classvar <recentSeconds = 10;
	var <server, <rig, <ledger, <host, <state = \idle, inspiration, breathPending = false, generation = 0, groupIndex = 0, <debt = 0;
	var <holds = 0, <lateGroups = 0, <groupsSpoken = 0;
	// The group being spoken (or whose pause is running): group, time (its expiration),
	// plan, event (its record in the history), words (BreathPlanner.wordEnds).
	var <spokenGroup;
	// The groups spoken lately (as spokenGroup), oldest first: what a lost server may have cut.
	var <recent;

	*new { |server, rig, ledger, host| ^super.newCopyArgs(server, rig, ledger, host).init }

	init { recent = List.new }

	latency { ^host.latency }

	// Start speaking when idle; the ledger keeps a group fetched ahead.
	pump {
		if(host.ready.not) { ^this };
		ledger.pump;
		if(state == \idle and: { breathPending.not } and: { ledger.hasText }) {
			this.prScheduleInspiration(this.prStartTime(this.now + host.lead));
		};
	}

	// The ledger has the next group: speak it if holding, or correct an estimated inspiration.
	groupReady { |group|
		var now = this.now, plan;
		case
		{ state == \hold } { this.prExpire(now) }
		{ state == \inspiration and: { inspiration.notNil } and: { inspiration[\estimated] } } {
			plan = BreathPlanner.groupPlan(group[\reply], host.lowLevel, groupIndex, debt);
			if(now < (inspiration[\end] - correctionMargin)) {
				this.sendAt(now, BreathPlanner.adjustMessages(
					(lengthInspiration: inspiration[\end] - inspiration[\start], volumeLung: plan[\volumeLung]),
					now - inspiration[\start], rig.ids));
				inspiration[\level] = plan[\volumeLung];
				inspiration[\estimated] = false;
			};
		};
	}

	// A text was dropped: with nothing left to say, a held or coming breath goes back to rest.
	textDropped {
		if(host.ready.not or: { ledger.hasText }) { ^this };
		case
		{ state == \hold } {
			this.sendAt(this.now, BreathPlanner.restMessages(rig.ids));
			this.becomeIdle(this.now);
		}
		{ breathPending } { this.becomeIdle(this.now) };
	}

	// `stop`: the sounds fade, the lung rests, quiet breathing begins.
	stop {
		this.sendAt(this.now, BreathPlanner.stopMessages(rig.ids));
		this.becomeIdle(this.now);
	}

	// Cmd-. or a lost server: nothing scheduled runs any more.
	reset {
		generation = generation + 1;
		inspiration = nil;
		breathPending = false;
		spokenGroup = nil;
	}

	// The server died (call after `reset` and BreatherLedger.serverLost). `heardUntil` is the
	// logical time it is known to have played to (BreatherMirror.heardUntil; nil: not known).
	// Every group not heard to its end is spoken again from the first word not heard whole
	// (its record in the history ends there, marked `cut`). Returns the ledger's reports
	// (BreatherLedger.cutReport), one for each text resumed.
	serverLost { |heardUntil|
		var cuts = List.new, heard = heardUntil ? -inf;
		recent.do { |spoken|
			var reply = spoken[\group][\reply], cut;
			// A skipped group's rest, or a dropped text's (interrupt, stop), is not to be said.
			if(spoken[\event][\skipped].isNil and: { spoken[\group][\entry][\dropped].isNil }
				and: { heard < (spoken[\time] + spoken[\plan][\lengthSpeech]) }) {
				cut = BreathPlanner.cutAt(spoken[\words], heard - spoken[\time], \now, reply[\start])[0];
				this.prAmend(spoken, cut, \cut);
				cuts.add([spoken[\group][\entry], cut, reply[\end]]);
			};
		};
		recent.clear;
		^ledger.resume(cuts, heardUntil !? { heardUntil - (host.epoch ? 0) })
	}

	// Breather.interrupt: the text being spoken (or breathed for) stops \now (a fade of
	// BreathPlanner.interruptFade, the lung back to rest), at the end of the current \word,
	// or at the end of the current \group; between groups all three stop at once. Returns
	// the report (an Event: textId, text, offset, remainder, when, time) or nil when there
	// was nothing to interrupt.
	interrupt { |when|
		var now = this.now, entry, cut, speech, elapsed, stopAt, group, report;
		if(spokenGroup.notNil and: { spokenGroup[\report].notNil } and: { when != \now }) {
			^spokenGroup[\report]  // already stopping at a word's or the group's end
		};
		if(state == \expiration and: { spokenGroup.notNil }) {
			group = spokenGroup;
			entry = group[\group][\entry];
			speech = group[\plan][\lengthSpeech];
			elapsed = now - group[\time];
			if(elapsed >= speech) {
				// In the pause after the group: nothing is sounding.
				cut = [group[\group][\reply][\end], speech];
				stopAt = now;
			} {
				case
				{ when == \group } { cut = [group[\group][\reply][\end], speech]; stopAt = nil }
				{ when == \word } {
					cut = BreathPlanner.cutAt(group[\words], elapsed, \word, group[\group][\reply][\start]);
					stopAt = if(cut[0] >= group[\group][\reply][\end]) { nil } { group[\time] + cut[1] };
				}
				{ cut = BreathPlanner.cutAt(group[\words], elapsed, \now, group[\group][\reply][\start]); stopAt = now };
			};
			this.prAmend(group, cut[0], \interrupted);
		} {
			// Breathing in, holding or about to: nothing of the coming group has been spoken.
			entry = ledger.current ?? { ledger.queue.first };
			if(entry.isNil) { ^nil };
			cut = [entry[\offset], 0];
			stopAt = now;
		};
		ledger.dropText(entry);
		report = BreatherLedger.interruptReport(entry, cut[0], when, (stopAt ?? { group[\time] + speech }) - (host.epoch ? 0));
		if(stopAt.isNil) { group[\report] = report } {
			if(stopAt <= now) { this.prCut(now) } {
				group[\report] = report;
				this.prAt(stopAt, { |t| this.prCut(t) });
			};
		};
		^report
	}

	// Breather.skip: the rest of the group being spoken fades (interruptFade) and the next
	// group follows at once; while breathing in (or holding) for a group the sidecar has
	// measured, that whole group is skipped before a word of it is said. Returns the record
	// of the skipped part (an Event: textId, offset, skipped) or nil when nothing is being
	// spoken or breathed for (or the coming group is not measured yet).
	skip {
		var now = this.now, group = spokenGroup, cut, entry;
		if([\inspiration, \hold].includes(state) and: { ledger.ready }) { ^this.prSkipComing(now) };
		if(state != \expiration or: { group.isNil } or: { group[\report].notNil }) { ^nil };
		if((now - group[\time]) >= group[\plan][\lengthSpeech]) { ^nil };
		entry = group[\group][\entry];
		cut = BreathPlanner.cutAt(group[\words], now - group[\time], \now, group[\group][\reply][\start]);
		this.prAmend(group, cut[0], \skipped);
		this.sendAt(now, BreathPlanner.fadeMessages(rig.ids, BreathPlanner.interruptFade));
		generation = generation + 1;  // the group's end is not waited for
		spokenGroup = nil;
		if(ledger.hasText) { this.prInspire(now) } { this.sendAt(now, BreathPlanner.restMessages(rig.ids)); this.becomeIdle(now) };
		^(textId: entry[\id], offset: cut[0], skipped: entry[\string].copyRange(cut[0], group[\group][\reply][\end] - 1))
	}

	// The group breathed in for is not said: the breath fades (interruptFade), and the next
	// group's breath begins at once from where the lung is, or the lung goes back to rest.
	prSkipComing { |now|
		var group = ledger.skipReady, reply = group[\reply], entry = group[\entry];
		this.sendAt(now, BreathPlanner.fadeMessages(rig.ids, BreathPlanner.interruptFade));
		generation = generation + 1;  // the inspiration's end is not waited for
		inspiration = nil;
		if(ledger.hasText) { this.prInspire(now) } { this.sendAt(now, BreathPlanner.restMessages(rig.ids)); this.becomeIdle(now) };
		^(textId: entry[\id], offset: reply[\start], skipped: entry[\string].copyRange(reply[\start], reply[\end] - 1))
	}

	becomeIdle { |time|
		var gen;
		this.reset;
		debt = 0;  // quiet breathing goes back to rest
		rig.control !? { this.sendAt(time, BreathPlanner.idleMessages(rig.ids)) };
		this.setState(\idle, time);
		gen = generation;
		this.prTidal(time + tidalDelay, gen);
		if(ledger.hasText) { this.pump };
	}

	setState { |newState, time|
		if(state == newState) { ^this };
		state = newState;
		host.announce(\state, [newState, time - (host.epoch ? time)], this.delayFor(time), newState, time);
	}

	// Now, for what starts from outside the clock (a call, a reply): a Routine woken by a
	// CondVar may carry an older logical time than the present.
	now { ^Main.elapsedTime }

	// The delay, from this thread's logical time, of a bundle the server must run at
	// `time` + latency.
	delayFor { |time| ^time + this.latency - thisThread.seconds }

	sendAt { |time, messages| server.sendBundle(this.delayFor(time), *messages) }

	prAt { |time, func|
		var gen = generation;
		SystemClock.schedAbs(time, { if(gen == generation and: { host.freed.not }) { func.value(time) }; nil });
	}

	// The syllables of the coming group, before the sidecar has said: what is left of the
	// text (BreatherConversation.charsPerSyllable to a syllable), at most the budget.
	prEstimatedSyllables { |low|
		var entry = ledger.current;
		if(entry.isNil) { ^nil };
		^((entry[\size] - entry[\offset]) / BreatherConversation.charsPerSyllable).min(low[\lengthUtterance])
	}

	// The sounds fade (interruptFade) and the lung goes back to rest; quiet breathing, then
	// the next text, if any.
	prCut { |time|
		this.sendAt(time, BreathPlanner.stopMessages(rig.ids, BreathPlanner.interruptFade));
		this.becomeIdle(time);
	}

	// The history's record of an interrupted or skipped group ends at `cut`.
	prAmend { |group, cut, why|
		var event = group[\event], entry = group[\group][\entry];
		if(cut >= event[\end]) { ^this };
		event[\end] = cut;
		event[\text] = entry[\string].copyRange(event[\start], cut - 1);
		event[why] = true;
	}

	// When the next inspiration may start, from `time`: on the grid of a text's quant
	// (Breather.say) when it is the first of its text, or a breath ahead of its `at`.
	prStartTime { |time|
		var entry = this.prFirstOfText, at;
		if(entry.isNil) { ^time };
		at = entry[\at];
		if(at.notNil) { ^(at - this.prPlan(host.lowLevel)[\lengthInspiration]).max(time) };
		if(entry[\quant].isNil) { ^time };
		^BreatherStateMachine.gridTime(entry[\quant], entry[\clock], time)
	}

	// The text whose first group comes next, or nil when the next group is not a text's first.
	prFirstOfText {
		var entry = ledger.current ?? { ledger.queue.first };
		^if(entry.notNil and: { entry[\offset] == 0 }) { entry }
	}

	// The plan of the coming breath: measured when the ledger has the group, or estimated.
	prPlan { |low|
		if(ledger.ready) { ^BreathPlanner.groupPlan(ledger.prefetch[\reply], low, groupIndex, debt) };
		^BreathPlanner.estimatedPlan(low, groupIndex, debt, this.prEstimatedSyllables(low))
	}

	// A text's `at` (Breather.say): a logical time, a Number, and not with a quant. nil stays nil.
	*checkAt { |at, quant|
		if(at.isNil) { ^nil };
		if(at.isNumber.not or: { at.isNaN } or: { at.abs == inf }) {
			Error("Breather.say: at is a time in seconds (a logical time, as thisThread.seconds), not %".format(at.asCompileString)).throw
		};
		if(quant.notNil) { Error("Breather.say: give a quant or an at, not both").throw };
		^at.asFloat
	}

	// A text's quant, as Patterns take it (a number of beats, [quant, phase, timingOffset] or
	// a Quant), as a Quant; nil stays nil. Throws on anything else.
	*checkQuant { |quant|
		if(quant.isNil) { ^nil };
		if(quant.isNumber.not and: { quant.isKindOf(Quant).not }
			and: { quant.isArray.not or: { quant.every(_.isNumber).not } }) {
			Error("Breather.say: quant must be a number of beats, [quant, phase, timingOffset] or a Quant, not %"
				.format(quant.asCompileString)).throw
		};
		quant = quant.asQuant;
		if(quant.quant.isNaN or: { quant.quant.abs == inf }) {
			Error("Breather.say: quant must be finite, not %".format(quant.quant)).throw
		};
		^quant
	}

	// The clock of a quant: TempoClock.default for nil.
	*checkClock { |clock|
		clock = clock ? TempoClock.default;
		if(clock.isKindOf(TempoClock).not) {
			Error("Breather.say: clock must be a TempoClock, not %".format(clock.asCompileString)).throw
		};
		^clock
	}

	// The first time on `quant`'s grid of `clock` at or after `time` (seconds, the clocks'
	// logical time), as TempoClock.nextTimeOnGrid and Quant reckon it.
	*gridTime { |quant, clock, time|
		var q = quant.quant, phase = quant.phase ? 0, beats = clock.secs2beats(time), beat;
		if(q == 0) { ^time };
		if(q < 0) { q = clock.beatsPerBar * q.neg };
		if(phase < 0) { phase = phase % q };
		beat = roundUp(beats - clock.baseBarBeat - (phase % q), q) + clock.baseBarBeat + phase;
		^(clock.beats2secs(beat) - (quant.timingOffset ? 0)).max(time)
	}

	prScheduleInspiration { |time|
		generation = generation + 1;  // ends quiet breathing
		breathPending = true;
		this.prAt(time, { |t| this.prInspire(t) });
	}

	prInspire { |time|
		var low = host.lowLevel, plan, estimated = ledger.ready.not;
		breathPending = false;
		spokenGroup = nil;
		if(estimated) { lateGroups = lateGroups + 1 };
		plan = this.prPlan(low);
		// A text's `at`: the breath ends there, its first voiced sample, from wherever it began
		// (prStartTime began it a breath ahead); one begun too late keeps at least half its length.
		this.prFirstOfText !? { |entry| entry[\at] } !? { |at|
			BreathPlanner.fitInspiration(plan, at - time);
		};
		inspiration = BreathPlanner.step(plan, time).putAll((start: time, plan: plan, level: plan[\volumeLung], estimated: estimated));
		inspiration[\end] = inspiration[\expiration];
		this.sendAt(time, BreathPlanner.inspirationMessages(plan, low, rig.ids(breathNode: server.nextNodeID)));
		this.setState(\inspiration, time);
		this.prAt(inspiration[\end], { |t| this.prExpireOrHold(t) });
	}

	prExpireOrHold { |time|
		if(ledger.ready) { ^this.prExpire(time) };
		if(ledger.hasText.not) {
			// The text was dropped while breathing in: breathe out, with nothing to say.
			this.sendAt(time, BreathPlanner.restMessages(rig.ids));
			^this.becomeIdle(time)
		};
		holds = holds + 1;
		this.sendAt(time, BreathPlanner.holdMessages(rig.ids));
		this.setState(\hold, time);
		ledger.pump;
	}

	prExpire { |time|
		var group = ledger.spoken, reply = group[\reply], buf = group[\buffer], track = group[\track];
		var plan = BreathPlanner.groupPlan(reply, host.lowLevel, groupIndex, debt), ids;
		plan[\volumeLung] = inspiration !? { inspiration[\level] } ? plan[\volumeLung];
		debt = BreathPlanner.debtAfter(plan);
		plan[\inspirationStart] = inspiration !? { inspiration[\start] } ? time;
		buf !? { plan[\speechFrame] = (reply[\speechStart] * buf.sampleRate).round.asInteger };
		if(buf.isNil) { track = nil };
		track !? { plan[\trackFrame] = (reply[\speechStart] * track.sampleRate).round.asInteger };
		ids = rig.ids(speechNode: if(buf.notNil) { server.nextNodeID }, speechBuf: buf !? { buf.bufnum },
			trackNode: track !? { server.nextNodeID }, trackBuf: track !? { track.bufnum });
		this.sendAt(time, BreathPlanner.expirationMessages(plan, ids));
		inspiration = nil;
		this.setState(\expiration, time);
		groupIndex = groupIndex + 1;
		groupsSpoken = groupsSpoken + 1;
		spokenGroup = (group: group, time: time, plan: plan,
			words: BreathPlanner.wordEnds(group[\entry][\string], reply[\start], reply[\end], plan[\lengthSpeech]));
		spokenGroup[\event] = this.prAnnounceGroup(group, time, plan);
		recent = recent.reject { |g| (g[\time] + g[\plan][\lengthSpeech]) < (time - recentSeconds) }.add(spokenGroup);
		// Free the buffer once the server has played it to its end.
		[buf, track].do { |b| b !? { ledger.releaseBuffer(b, time + this.latency + (reply[\duration] - reply[\speechStart]) + freeMargin) } };
		this.prAt(BreathPlanner.step(plan, plan[\inspirationStart], time)[\end], { |t|
			this.prEndGroup(t, BreathPlanner.pauseAfter(reply, host.lowLevel))
		});
	}

	prEndGroup { |time, pause|
		var start;
		if(ledger.hasText.not) { ^this.becomeIdle(time) };
		start = this.prStartTime(time + pause);
		if(start > time) { this.prAt(start, { |t| this.prInspire(t) }) } { this.prInspire(time) };
	}

	prAnnounceGroup { |group, time, plan|
		var epoch = host.epoch;
		var event = ledger.record(group, time - epoch, plan[\lengthSpeech], plan[\volumeLung], plan[\inspirationStart] - epoch);
		host.announce(\group, [event[\textId], event[\start], event[\end], event[\spoken],
			event[\time], event[\duration], event[\syllables]], this.delayFor(time), event);
		^event
	}

	prTidal { |time, gen|
		var tidal = BreathPlanner.tidalPlan(host.lowLevel);
		SystemClock.schedAbs(time, {
			if(gen == generation and: { host.freed.not } and: { state == \idle }) {
				this.sendAt(time, BreathPlanner.tidalInMessages(tidal, rig.ids));
				SystemClock.schedAbs(time + tidal[\inspiration], {
					if(gen == generation and: { state == \idle }) {
						this.sendAt(time + tidal[\inspiration], BreathPlanner.tidalOutMessages(tidal, rig.ids))
					};
					nil
				});
				this.prTidal(time + tidal[\period], gen);
			};
			nil
		});
	}
}
