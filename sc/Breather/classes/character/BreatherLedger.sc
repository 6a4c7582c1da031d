/*
BreatherLedger: what one character has to say, and how far it has got.

It owns the queue of texts, the record of what has been spoken (a byte offset into each
text: the end of the last group whose expiration began), the one group asked for ahead
(the prefetch) and the speech buffers loaded for it. It hands texts to the sidecar, asks
for the next group while one is spoken, loads the group's WAV into a buffer, and then
calls `onReady` with the group (and tells its dependants \sent when the sidecar holds a
text): the character (Breather) decides when it is breathed and
spoken, and calls `spoken` when its expiration begins. A text the sidecar refuses is
dropped with an error and `onDropped` is called. Because the offsets are kept here, a
sidecar or a server that dies and comes back resumes at the first group not yet spoken, or
(`resume`) at the first word of a group the server died in: nothing is lost or doubled.

A group is an Event: entry (its text), offset (where it was asked from), args (the
request's arguments), reply (the sidecar's answer, an Event), buffer, ready.
*/
BreatherLedger {
	// After a timeout or a busy sidecar, the next try: soon, but not a flood.
	classvar <retryDelay = 0.5;
	// At most this many spoken groups are kept in `history`.
	classvar <historySize = 1000;
	var <server, <sidecar, <>requestArgs, <>onReady, <>onDropped, <>name;
	var <queue, <current, <prefetch, <history, buffers, textCounter = 0, <>running = false, <freed = false;

	*new { |server, sidecar, name| ^super.newCopyArgs(server, sidecar).init(name) }

	init { |argName|
		name = argName;
		queue = List.new;
		history = List.new;
		buffers = IdentitySet.new;
	}

	// Queue `string`; a text over the sidecar's limit throws, and nothing is queued.
	add { |string|
		var entry;
		sidecar.maxTextBytes !? { |limit|
			if(string.size > limit) {
				Error("Breather.say: the text is % bytes; the sidecar takes at most % (% MB): split it".format(
					string.size, limit, limit div: (1024 * 1024))).throw
			}
		};
		textCounter = textCounter + 1;
		// serial: the text's number, 0 for the first (the key of its variation, BreathVariation).
		entry = (id: "%-%-%".format(name, thisProcess.pid, textCounter), serial: textCounter - 1,
			string: string, size: string.size, offset: 0, requested: 0, sent: false);
		queue.add(entry);
		if(running) { this.prSend(entry) };
		^entry
	}

	hasText { ^current.notNil or: { queue.notEmpty } }

	ready { ^prefetch.notNil and: { prefetch[\ready] } }

	// Start (or start again): hand every text not yet handed over, then ask for a group.
	start {
		running = true;
		this.entries.do { |entry| if(entry[\sent].not) { this.prSend(entry) } };
		this.pump;
	}

	entries { ^([current] ++ queue.asArray).select(_.notNil) }

	// Keep one group asked for ahead.
	pump {
		if(running.not or: { freed }) { ^this };
		if(current.isNil and: { queue.notEmpty }) { current = queue.removeAt(0) };
		if(current.notNil and: { current[\sent] } and: { prefetch.isNil } and: { current[\requested] < current[\size] }) {
			this.prRequest(current);
		};
	}

	// The ready group's expiration has begun: its text counts as spoken. Returns the group.
	spoken {
		var group = prefetch, entry = group[\entry];
		prefetch = nil;
		entry[\offset] = group[\reply][\end];
		this.prTextDone(entry);
		this.pump;
		^group
	}

	// The ready group is skipped before a word of it is said (Breather.skip while breathing
	// in): its text counts as done, as when spoken, and its speech buffer goes. Returns the group.
	skipReady {
		var group = this.spoken;
		this.prFreeGroupBuffers(group);
		^group
	}

	// The record of a spoken group, kept in `history`: an Event of its text, offsets, what
	// the sidecar said, and the times (seconds from the character's start) it is given.
	record { |group, time, duration, volume, inspiration|
		var entry = group[\entry], reply = group[\reply];
		var event = (textId: entry[\id], start: reply[\start], end: reply[\end],
			text: entry[\string].copyRange(reply[\start], reply[\end] - 1), spoken: reply[\spoken],
			syllables: reply[\syllables], break: reply[\break], status: reply[\status],
			time: time, duration: duration, volume: volume, inspiration: inspiration,
			sound: reply[\path], mouth: reply[\mouth], speechStart: reply[\speechStart]);
		history.add(event);
		if(history.size > historySize) { history.removeAt(0) };
		^event
	}

	// Free a group's speech buffer at `time`, when the server has played it.
	releaseBuffer { |buf, time|
		SystemClock.schedAbs(time, { this.prFreeBuffer(buf); nil });
	}

	// Nothing more to say: the texts go, and the sidecar may forget them.
	clear {
		this.entries.do { |entry| entry[\dropped] = true; sidecar.forget(entry[\id]) };
		queue.clear;
		current = nil;
		this.dropPrefetch;
	}

	// A text that is not to be spoken further (Breather.interrupt): it goes from the queue,
	// the sidecar forgets it, and the next text's group is asked for.
	dropText { |entry|
		entry[\dropped] = true;
		queue.remove(entry);
		if(prefetch.notNil and: { prefetch[\entry] === entry }) { this.dropPrefetch };
		if(current === entry) { current = nil };
		sidecar.forget(entry[\id]);
		this.pump;
	}

	// What an interrupt did not speak of `entry`, from byte `offset` (an Event: textId, text,
	// offset, remainder, when, time): the one report of Breather.interrupt, before or while
	// the character speaks.
	*interruptReport { |entry, offset, when, time|
		^(textId: entry[\id], text: entry[\string], offset: offset, remainder: entry[\string].copyToEnd(offset),
			when: when, time: time)
	}

	// Interrupted before the character runs: the first text goes, with nothing of it spoken
	// after its offset. Returns its report, or nil when there is no text.
	dropFirst { |when|
		var entry = this.entries.first;
		if(entry.isNil) { ^nil };
		this.dropText(entry);
		^this.class.interruptReport(entry, entry[\offset], when, nil)
	}

	// The texts not yet begun go (Breather.clear); the one being spoken stays. Returns them.
	clearQueue {
		var dropped = queue.asArray;
		dropped.do { |entry| entry[\dropped] = true; sidecar.forget(entry[\id]) };
		queue.clear;
		^dropped
	}

	// The group asked for is not wanted: ask again from where it started.
	rewind {
		prefetch !? { |p| p[\entry][\requested] = p[\offset] };
		this.dropPrefetch;
	}

	dropPrefetch {
		var p = prefetch;
		prefetch = nil;
		p !? {
			sidecar.cancel(p[\id]);
			this.prFreeGroupBuffers(p);
		};
	}

	// Parameters changed: a group asked for with other ones is not the group they give.
	argsChanged {
		if(prefetch.notNil and: { prefetch[\args] != requestArgs.value(prefetch[\entry], prefetch[\offset]) }) {
			this.rewind;
			this.pump;
		};
	}

	// The sidecar restarted and holds no text: hand them over again, ask again.
	sidecarRestarted {
		this.entries.do { |entry| entry[\sent] = false; this.prSend(entry) };
		if(prefetch.notNil and: { prefetch[\reply].isNil }) { this.rewind };
	}

	// The server went away with its buffers: forget them, and ask again for a group not spoken.
	serverLost {
		running = false;
		prefetch !? { |p| p[\buffer] = nil; p[\track] = nil; p[\entry][\requested] = p[\offset] };
		prefetch = nil;
		buffers.clear;
	}

	// The server died while groups were spoken (BreatherStateMachine.serverLost): each cut is
	// [entry, offset, end], the first byte of `entry` not heard and the end of the group it
	// was in, in the order they were spoken, of texts not dropped. Each text is spoken again
	// from its first cut, ahead of the texts not begun. Call after `serverLost`. Returns a
	// report (cutReport) for each text resumed. `time`: when the server was last heard.
	resume { |cuts, time|
		var resumed = List.new, reports = List.new, rest;
		cuts.do { |cut|
			var entry = cut[0], report = reports.detect { |r| r[\textId] == entry[\id] };
			if(report.isNil) {
				// A finished text was forgotten by the sidecar: it is handed over again.
				if(entry[\offset] >= entry[\size]) { entry[\sent] = false };
				entry[\offset] = cut[1];
				entry[\requested] = cut[1];
				resumed.add(entry);
				reports.add(this.class.cutReport(entry, cut[1], cut[2], time));
			} {
				report[\unsaid] = entry[\string].copyRange(report[\offset], cut[2] - 1);
			};
		};
		if(resumed.isEmpty) { ^[] };
		rest = this.entries.reject { |entry| resumed.includes(entry) };
		current = resumed.first;
		queue = List.newFrom(resumed.drop(1) ++ rest);
		^reports.asArray
	}

	// What a lost server cut of `entry` (an Event: textId, text, offset, unsaid, time): it is
	// spoken again from byte `offset`; `unsaid` runs to `end`, the end of the cut group.
	*cutReport { |entry, offset, end, time|
		^(textId: entry[\id], text: entry[\string], offset: offset, unsaid: entry[\string].copyRange(offset, end - 1),
			time: time)
	}

	// After Cmd-.: the nodes are gone, so the buffers may go now.
	freeBuffers { |time|
		buffers.copy.do { |buf| if(time.isNil) { this.prFreeBuffer(buf) } { this.releaseBuffer(buf, time) } };
	}

	free { |time|
		freed = true;
		running = false;
		this.clear;
		this.freeBuffers(time);
		this.releaseDependants;
	}

	prSend { |entry|
		sidecar.sendText(entry[\id], entry[\string], {
			entry[\sent] = true;
			this.changed(\sent, entry[\id]);
			this.pump;
		}, { |code, message|
			case
			{ code == \timeout or: { code == "busy" } } {
				// Slow, busy or restarting: its watcher restarts it if need be.
				SystemClock.sched(retryDelay, { if(freed.not and: { this.entries.includes(entry) }) { this.prSend(entry) }; nil });
			}
			{ this.prDrop(entry, "the sidecar did not take the text: %".format(message)) };
		});
	}

	prRequest { |entry|
		var p = (entry: entry, offset: entry[\requested], reply: nil, ready: false);
		p[\args] = requestArgs.value(entry, p[\offset]);
		prefetch = p;
		p[\id] = sidecar.request('/breather/group', p[\args],
			{ |reply| this.prOnGroup(p, reply) }, { |code, message| this.prOnGroupError(p, code, message) });
	}

	prOnGroup { |p, reply|
		var entry = p[\entry];
		if(prefetch !== p or: { freed }) { ^this };
		entry[\requested] = reply[\end];
		if(reply[\status] == "empty") {
			// Only white space or markers: nothing to breathe for.
			prefetch = nil;
			entry[\offset] = reply[\end];
			this.prTextDone(entry);
			^this.pump
		};
		p[\reply] = reply;
		if(reply[\status] == "ok") {
			Routine {
				// The speech and its mouth track, read at once: one wait for both.
				var buf = Buffer.read(server, reply[\path]);
				var track = if((reply[\mouth] ? "").notEmpty) { Buffer.read(server, reply[\mouth]) };
				var told = BreatherSync.info([buf] ++ (track !? { [track] } ? []));
				if(prefetch === p and: { freed.not } and: { told } and: { (buf.numFrames ? 0) > 0 }) {
					p[\buffer] = buf;
					buffers.add(buf);
					p[\track] = this.prKeepTrack(track, reply[\mouth]);
					this.prReady(p);
				} {
					buf.free;
					track !? { track.free };
					if(prefetch === p and: { freed.not }) {
						"Breather %: the server could not read %; speaking on an estimate".format(name, reply[\path]).warn;
						reply[\status] = "estimated";
						this.prReady(p);
					};
				};
			}.play(SystemClock);
		} {
			"Breather %: %; speaking on an estimate".format(name, reply[\message]).warn;
			this.prReady(p);
		};
	}

	prReady { |p| p[\ready] = true; onReady.value(p) }

	prOnGroupError { |p, code, message|
		if(prefetch !== p or: { freed }) { ^this };
		prefetch = nil;
		case
		{ code == "unknown-text" } {
			p[\entry][\sent] = false;
			this.prSend(p[\entry]);
		}
		{ code == \timeout or: { code == "busy" } } {
			SystemClock.sched(retryDelay, { this.pump; nil });
		}
		{ this.prDrop(p[\entry], "the sidecar refused a group (% %)".format(code, message)) };
	}

	// A text that no sidecar will take: say so, and go on with the next.
	prDrop { |entry, why|
		"Breather %: %; dropped the rest of the text (from byte %)".format(name, why, entry[\offset]).error;
		entry[\dropped] = true;
		queue.remove(entry);
		sidecar.forget(entry[\id]);
		if(current === entry) {
			current = nil;
			if(prefetch.notNil and: { prefetch[\entry] === entry }) { this.dropPrefetch };
		};
		onDropped.value(entry, why);
		this.pump;
	}

	prTextDone { |entry|
		if(entry[\offset] >= entry[\size]) {
			sidecar.forget(entry[\id]);
			if(current === entry) { current = nil };
		};
	}

	prFreeBuffer { |buf|
		if(buffers.includes(buf)) { buffers.remove(buf); buf.free };
	}

	// A group's speech and mouth track buffers, freed now.
	prFreeGroupBuffers { |group|
		[\buffer, \track].do { |key| group[key] !? { |buf| this.prFreeBuffer(buf) }; group[key] = nil };
	}

	// The mouth track read into `buf` (from `path`), kept; or nil (none, or unreadable: the
	// group is spoken all the same, its mouth shut).
	prKeepTrack { |buf, path|
		if(buf.isNil) { ^nil };
		if((buf.numFrames ? 0) > 0 and: { buf.numChannels == BreatherRig.mouthTrackChannels }) {
			buffers.add(buf);
			^buf
		};
		"Breather %: the server could not read the mouth track %; the mouth stays shut".format(name, path).warn;
		buf.free;
		^nil
	}
}
