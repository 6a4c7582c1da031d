/*
Breather: a speech-breathing instrument for one virtual character.

`Breather(s, \ada)` boots the server if it must, builds the character's rig (BreatherRig),
makes sure a sidecar answers (BreatherSidecar) and starts quiet breathing. `say` queues a
text; the character then breathes in before each breath group and speaks it on the
breath out, while its control signals and events are mirrored to any OSC client
(BreatherMirror).

The state machine runs on SystemClock in logical time: idle (quiet tidal breathing),
inspiration, expiration and hold. Every transition is planned from the one before, never
from when a message arrived, and reaches the server as a bundle time-tagged `latency`
seconds ahead, so the server acts on it sample-accurately and nothing drifts. While one
group is spoken the next is asked for (prefetch), so no measurement falls inside an
inspiration. If the answer is late anyway, the inspiration begins on an estimate and is
corrected when the answer comes; if it is still missing when the inspiration ends, the
character holds its breath (a hold, counted) until it comes. Speech starts from its first
voiced sample in the same bundle, so in the same control block, as the expiration ramp.

The character keeps the record of what it has spoken (an offset into each text), so a
sidecar that dies and is restarted resumes at the next word: nothing is lost or doubled.
*/
Breather {
	classvar <version = "0.2.0", <all, synthDefs;
	var <server, <name, <params, <sidecar, <rig, <mirror;
	var <state = \starting, <ready = false, <failure, readyActions, <freed = false;
	var queue, current, prefetch, inspiration, breathPending = false, generation = 0, textCounter = 0, groupIndex = 0;
	var <holds = 0, <lateGroups = 0, <groupsSpoken = 0, <history, <epoch, speechBuffers;
	var <>latency, <>noseSample, <>mouthSample, <>voice = "", <>markers = "", <>lang = "";

	*initClass { all = IdentityDictionary.new }

	*new { |server, name = \breather, params, sidecarPort, action|
		var key;
		server = server ? Server.default;
		if(server.isKindOf(Server).not) {
			Error("Breather: server must be a Server, not %".format(server.class.name)).throw
		};
		name = this.checkName(name);
		params = this.checkParams(params);
		key = this.prKey(server, name);
		if(all[key].notNil) {
			Error("Breather: % already has a character named %; free it first or pick another name"
				.format(server.name, name)).throw
		};
		^super.new.init(server, name, params, BreatherSidecar.forPort(sidecarPort), action)
	}

	*checkName { |name|
		var string;
		if(name.isKindOf(Symbol).not and: { name.isKindOf(String).not }) {
			Error("Breather: a name must be a Symbol or String, not %".format(name.class.name)).throw
		};
		string = name.asString;
		if(string.isEmpty or: { string.every { |c| c.isAlphaNum or: { c == $_ } or: { c == $- } }.not }) {
			Error("Breather: name % may hold only letters, digits, _ and -".format(string.quote)).throw
		};
		^string.asSymbol
	}

	*checkParams { |params|
		^case
		{ params.isNil } { BreathParams.new }
		{ params.isKindOf(BreathParams) } { params }
		{ params.isArray } { BreathParams(*params) }
		{ Error("Breather: params must be a BreathParams or name-value pairs, not %".format(params.class.name)).throw }
	}

	*prKey { |server, name| ^"%/%".format(server.name, name).asSymbol }

	*synthDefs {
		^synthDefs ?? {
			synthDefs = (PathName(this.filenameSymbol.asString).pathOnly +/+ "../synthdefs/breather-synthdefs.scd").load
		}
	}

	// Re-read the SynthDefs file and add them to a server: for editing the sounds live.
	*loadSynthDefs { |server|
		synthDefs = nil;
		this.synthDefs.do { |def| def.add };
		server !? { server.sync };
	}

	// Render a take offline (NRT: no audio device, no JACK) with the same planner as the
	// real-time player: `path` ++ ".wav", "-frames.csv", "-breaths.json" and ".png".
	// `action` gets the paths, or nil and a message. Returns at once.
	*render { |text, path, params, action, sidecarPort|
		var name, dir, work, render;
		if(path.isKindOf(String).not or: { path.isEmpty }) { Error("Breather.render: give a path, not %".format(path.asCompileString)).throw };
		path = path.standardizePath;
		name = PathName(path).fileName;
		dir = PathName(path).pathOnly;
		if(name.isEmpty) { Error("Breather.render: % names a folder, not a take".format(path.quote)).throw };
		work = Platform.defaultTempDir +/+ "breather-render-%-%".format(thisProcess.pid, UniqueID.next);
		render = BreatherRender(text, work, params, sidecarPort);  // checks text and params
		Routine {
			var why = render.run, cmd;
			if(why.notNil) {
				("rm -rf" + work.shellQuote).unixCmd(postOutput: false);
				action.value(nil, why);
			} {
				// Its output is posted: the paths, or what went wrong.
				cmd = "% report % --name % --out % 2>&1".format(BreatherSidecar.command.shellQuote, work.shellQuote,
					name.shellQuote, dir.shellQuote);
				cmd.unixCmd({ |code|
					("rm -rf" + work.shellQuote).unixCmd(postOutput: false);
					if(code == 0) {
						action.value([".wav", "-frames.csv", "-breaths.json", ".png"].collect { |suffix| path ++ suffix })
					} { action.value(nil, "breather report failed (status %)".format(code)) };
				}, true);
			};
		}.play(AppClock);
	}

	init { |argServer, argName, argParams, argSidecar, action|
		server = argServer;
		name = argName;
		params = argParams;
		sidecar = argSidecar;
		latency = server.latency ? 0.2;
		noseSample = BreatherRig.soundsDir +/+ "nose.wav";
		mouthSample = BreatherRig.soundsDir +/+ "mouth.wav";
		queue = List.new;
		history = List.new;
		speechBuffers = IdentitySet.new;
		readyActions = [action];
		rig = BreatherRig(server);
		mirror = BreatherMirror(name, server);
		all[this.class.prKey(server, name)] = this;
		params.addDependant(this);
		sidecar.addDependant(this);
		sidecar.retain;
		Routine { this.prStart }.play(SystemClock);
	}

	// --- what a user calls ---------------------------------------------------------------

	say { |text|
		var entry;
		this.prCheckUsable("say");
		if(text.isKindOf(String).not) {
			Error("Breather.say: give a String, not %".format(text.asCompileString)).throw
		};
		if(text.every(_.isSpace)) { "Breather %: nothing to say".format(name).warn; ^this };
		textCounter = textCounter + 1;
		entry = (id: "%-%-%".format(name, thisProcess.pid, textCounter), string: text, size: text.size,
			offset: 0, requested: 0, sent: false);
		queue.add(entry);
		if(ready) { this.prSendText(entry) };
	}

	set { |... pairs|
		this.prCheckUsable("set");
		params.set(*pairs);  // checks every pair first; throws on unknown names
	}

	stop {
		this.prCheckUsable("stop");
		this.prDropTexts;
		if(ready and: { rig.control.notNil }) {
			this.prSendAt(this.prNow, BreathPlanner.restMessages(rig.ids));
			this.prStopSpeechNodes;
			this.prBecomeIdle(this.prNow);
		};
	}

	addClient { |netAddr| this.prCheckUsable("addClient"); mirror.addClient(netAddr) }

	removeClient { |netAddr| mirror.removeClient(netAddr) }

	clients { ^mirror.clients.copy }

	frameRate { ^rig.frameRate }

	frameRate_ { |rate|
		if(rate.isNumber.not or: { rate <= 0 } or: { rate > 1000 }) {
			Error("Breather.frameRate: give frames per second, 0 < rate <= 1000, not %".format(rate)).throw
		};
		rig.frameRate = rate;
		if(ready) { this.prRestartMirror };
	}

	// Run `func` once the character is ready (at once, if it is).
	whenReady { |func|
		if(ready) { func.value(this) } { readyActions = readyActions.add(func) };
	}

	speaking { ^current.notNil or: { queue.notEmpty } or: { state != \idle and: { state != \starting } } }

	oscPrefix { ^"/breather/" ++ name }

	controlBus { ^rig.controlBus }

	free {
		if(freed) { ^this };
		freed = true;
		ready = false;
		generation = generation + 1;
		ServerTree.remove(this, server);
		ServerQuit.remove(this, server);
		ServerBoot.remove(this, server);
		CmdPeriod.remove(this);
		params.removeDependant(this);
		sidecar.removeDependant(this);
		this.prDropTexts;
		mirror.free;
		// After every bundle already on its way, so that none of them makes a node again.
		rig.free(this.prDelayFor(this.prNow));
		this.prFreeSpeechBuffers(this.prNow + latency + 0.1);
		sidecar.release;
		all.removeAt(this.class.prKey(server, name));
		state = \freed;
	}

	printOn { |stream| stream << "Breather(" << name.asCompileString << ")" }

	// --- lifecycle hooks -----------------------------------------------------------------

	cmdPeriod {
		// Cmd-. freed the nodes and cleared the clocks: stop, and let ServerTree rebuild.
		generation = generation + 1;
		this.prDropTexts;
		speechBuffers.copy.do { |buf| this.prFreeSpeechBuffer(buf) };  // the nodes are gone already
		inspiration = nil;
		breathPending = false;
		if(ready) { this.prSetState(\idle, this.prNow) };
	}

	doOnServerTree {
		var now = this.prNow;
		if(freed or: { ready.not }) { ^this };
		if(rig.controlBus.isNil) { ^this };
		rig.buildNodes(params.lowLevel, now, latency);
		mirror.listen(rig.mirror.nodeID, rig.frameRate, now - epoch);
		this.prBecomeIdle(now);
	}

	doOnServerQuit {
		if(freed) { ^this };
		ready = false;
		generation = generation + 1;
		rig.forget;
		speechBuffers.clear;
		prefetch = nil;
		inspiration = nil;
		breathPending = false;
		state = \offline;
		ServerBoot.add(this, server);
	}

	doOnServerBoot {
		ServerBoot.remove(this, server);
		if(freed) { ^this };
		Routine { this.prStart }.play(SystemClock);
	}

	update { |who, what ... args|
		case
		{ who === params and: { what == \params } } { this.prParamsChanged }
		{ who === sidecar and: { what == \restarted } } { this.prSidecarRestarted };
	}

	// --- private: starting ---------------------------------------------------------------

	prStart {
		var cond = CondVar.new, booted, answered = false, why;
		state = \starting;
		if(server.serverRunning.not) {
			booted = false;
			server.waitForBoot({ booted = true; cond.signalAll });
			cond.waitFor(30, { booted });
			if(booted.not) { ^this.prFail("the server % did not boot in 30 s".format(server.name)) };
		};
		this.class.synthDefs.do { |def| def.add };
		server.sync;
		// The sidecar first: starting it loads the machine, and the rig's clock starts after.
		sidecar.ensureRunning({ answered = true; cond.signalAll }, { |msg| why = msg; cond.signalAll });
		cond.waitFor(25, { answered or: { why.notNil } });
		if(answered.not) { ^this.prFail(why ? "the sidecar did not answer") };
		if(freed) { ^this };
		why = rig.build(noseSample, mouthSample, params.lowLevel, latency);
		if(why.notNil) { ^this.prFail(why) };
		epoch = rig.startedAt;  // time zero of the frames and events
		mirror.busIndex = rig.controlBus.index;
		mirror.listen(rig.mirror.nodeID, rig.frameRate, 0);
		// Ready once the server runs the nodes, so that a `free` comes after them.
		(epoch + latency + 0.05 - Main.elapsedTime).max(0).wait;
		if(freed) { ^this };
		ready = true;
		ServerTree.add(this, server);
		ServerQuit.add(this, server);
		CmdPeriod.add(this);
		this.prBecomeIdle(this.prNow);
		queue.do { |entry| if(entry[\sent].not) { this.prSendText(entry) } };
		this.prPump;
		readyActions.do { |func| func.value(this) };
		readyActions = [];
	}

	prFail { |why|
		"Breather %: %".format(name, why).error;
		this.free;
		failure = why;
		state = \failed;
		readyActions.do { |func| func.value(this) };
		readyActions = [];
	}

	prCheckUsable { |what|
		if(state == \failed) { Error("Breather.%: % could not start: %".format(what, name, failure)).throw };
		if(freed) { Error("Breather.%: % has been freed".format(what, name)).throw };
	}

	// --- private: texts and groups -------------------------------------------------------

	prSendText { |entry|
		sidecar.sendText(entry[\id], entry[\string], {
			entry[\sent] = true;
			this.prPump;
		}, { |code, message|
			if(code == "bad-text") {
				// Not UTF-8: no sidecar will ever take it.
				"Breather %: % Dropped.".format(name, message).error;
				queue.remove(entry);
				if(current === entry) { current = nil };
			} {
				"Breather %: the sidecar did not take the text (% %); trying again".format(name, code, message).warn;
				SystemClock.sched(1, { if(freed.not) { this.prSendText(entry) }; nil });
			};
		});
	}

	// Keep one group asked for ahead, and start speaking when idle.
	prPump {
		if(ready.not or: { freed }) { ^this };
		if(current.isNil and: { queue.notEmpty }) { current = queue.removeAt(0) };
		if(current.notNil and: { current[\sent] } and: { prefetch.isNil } and: { current[\requested] < current[\size] }) {
			this.prRequest(current);
		};
		if(state == \idle and: { breathPending.not } and: { current.notNil }) {
			// A breath before speaking, as a person takes before an answer; the lead gives a
			// first request time to come back, so that this breath is not an estimate.
			this.prScheduleInspiration(this.prNow + 0.25);
		};
	}

	prRequestArgs {
		var low = params.lowLevel;
		^[low[\lengthUtterance], low[\urgencyLimit], markers, lang,
			BreathPlanner.ratePerMinute(low), 1.0, voice]
	}

	prRequest { |entry|
		var p = (entry: entry, offset: entry[\requested], args: this.prRequestArgs, reply: nil, ready: false);
		prefetch = p;
		p[\id] = sidecar.request('/breather/group', [entry[\id], p[\offset]] ++ p[\args],
			{ |msg| this.prOnGroup(p, msg) }, { |code, message| this.prOnGroupError(p, code, message) });
	}

	prOnGroup { |p, msg|
		var reply = BreatherSidecar.groupReply(msg);
		var entry = p[\entry];
		if(prefetch !== p or: { freed }) { ^this };
		entry[\requested] = reply[\end];
		if(reply[\status] == "empty") {
			// Only white space or markers: nothing to breathe for.
			prefetch = nil;
			entry[\offset] = reply[\end];
			this.prTextDone(entry);
			^this.prPump
		};
		p[\reply] = reply;
		if(reply[\status] == "ok") {
			Buffer.read(server, reply[\path], action: { |buf|
				if(prefetch === p and: { freed.not }) {
					p[\buffer] = buf;
					speechBuffers.add(buf);  // freed by prFreeSpeechBuffer, once
					this.prOnPrefetchReady(p);
				} { buf.free };
			});
		} {
			"Breather %: %; speaking on an estimate".format(name, reply[\message]).warn;
			this.prOnPrefetchReady(p);
		};
	}

	prOnGroupError { |p, code, message|
		if(prefetch !== p or: { freed }) { ^this };
		prefetch = nil;
		case
		{ code == "unknown-text" } {
			p[\entry][\sent] = false;
			this.prSendText(p[\entry]);
		}
		{ code == \timeout } {
			// The sidecar is slow or gone; its watcher restarts it. Ask again soon.
			SystemClock.sched(0.5, { this.prPump; nil });
		}
		{
			"Breather %: the sidecar refused a group (% %); skipping the rest of this text".format(name, code, message).error;
			p[\entry][\offset] = p[\entry][\size];
			p[\entry][\requested] = p[\entry][\size];
			this.prTextDone(p[\entry]);
			this.prPump;
		};
	}

	prOnPrefetchReady { |p|
		var now = this.prNow, plan;
		p[\ready] = true;
		case
		{ state == \hold } { this.prExpire(now) }
		{ state == \inspiration and: { inspiration.notNil } and: { inspiration[\estimated] } } {
			// Begun on an estimate: correct the volume before the inspiration ends.
			plan = BreathPlanner.groupPlan(p[\reply], params.lowLevel, groupIndex);
			if(now < (inspiration[\end] - 0.02)) {
				this.prSendAt(now, BreathPlanner.adjustMessages(inspiration[\plan],
					(lengthInspiration: inspiration[\end] - inspiration[\start], volumeLung: plan[\volumeLung]),
					now - inspiration[\start], rig.ids));
				inspiration[\level] = plan[\volumeLung];
				inspiration[\estimated] = false;
			};
		};
	}

	// Nothing more to say: the queue, the text being spoken and the group asked for go, and
	// the sidecar may forget their texts.
	prDropTexts {
		([current] ++ queue.asArray).do { |entry| entry !? { sidecar.forget(entry[\id]) } };
		queue.clear;
		current = nil;
		this.prDropPrefetch;
	}

	prDropPrefetch {
		var p = prefetch;
		prefetch = nil;
		p !? {
			sidecar.cancel(p[\id]);
			p[\buffer] !? { |buf| this.prFreeSpeechBuffer(buf) };
		};
	}

	prTextDone { |entry|
		if(entry[\offset] >= entry[\size]) {
			sidecar.forget(entry[\id]);
			if(current === entry) { current = nil };
		};
	}

	prParamsChanged {
		var p = prefetch;
		// A group asked for with other parameters is not the group these would give.
		if(p.notNil and: { p[\args] != this.prRequestArgs }) {
			this.prDropPrefetch;
			p[\entry][\requested] = p[\offset];
			this.prPump;
		};
	}

	prSidecarRestarted {
		if(freed) { ^this };
		// The new sidecar holds no text: send them again, and ask again for what was pending.
		([current] ++ queue.asArray).do { |entry| entry !? { entry[\sent] = false; this.prSendText(entry) } };
		if(prefetch.notNil and: { prefetch[\reply].isNil }) {
			prefetch[\entry][\requested] = prefetch[\offset];
			this.prDropPrefetch;
		};
	}

	// --- private: the state machine ------------------------------------------------------

	prSetState { |newState, time|
		if(state == newState) { ^this };
		state = newState;
		mirror.sendEvent("state", [newState, time - (epoch ? time)], this.prDelayFor(time));
		this.changed(\state, newState, time);
	}

	prAt { |time, func|
		var gen = generation;
		SystemClock.schedAbs(time, { if(gen == generation and: { freed.not }) { func.value(time) }; nil });
	}

	prScheduleInspiration { |time|
		generation = generation + 1;  // ends quiet breathing
		breathPending = true;
		this.prAt(time, { |t| this.prInspire(t) });
	}

	prInspire { |time|
		var p = prefetch, low = params.lowLevel, plan, estimated;
		breathPending = false;
		estimated = p.isNil or: { p[\ready].not };
		if(estimated) { lateGroups = lateGroups + 1 };
		plan = if(estimated) { BreathPlanner.estimatedPlan(low, groupIndex) } {
			BreathPlanner.groupPlan(p[\reply], low, groupIndex)
		};
		inspiration = (start: time, end: time + plan[\lengthInspiration], plan: plan,
			level: plan[\volumeLung], estimated: estimated);
		this.prSendAt(time, BreathPlanner.inspirationMessages(plan, low,
			rig.ids(breathNode: server.nextNodeID)));
		this.prSetState(\inspiration, time);
		this.prAt(inspiration[\end], { |t| this.prExpireOrHold(t) });
	}

	prExpireOrHold { |time|
		if(prefetch.notNil and: { prefetch[\ready] }) { ^this.prExpire(time) };
		holds = holds + 1;
		this.prSendAt(time, BreathPlanner.holdMessages(rig.ids));
		this.prSetState(\hold, time);
		if(prefetch.isNil) { this.prPump };
	}

	prExpire { |time|
		var p = prefetch, reply = p[\reply], buf = p[\buffer], low = params.lowLevel;
		var plan = BreathPlanner.groupPlan(reply, low, groupIndex), entry = p[\entry], ends, ids;
		prefetch = nil;
		plan[\volumeLung] = inspiration !? { inspiration[\level] } ? plan[\volumeLung];
		plan[\inspirationStart] = inspiration !? { inspiration[\start] } ? time;
		buf !? { plan[\speechFrame] = (reply[\speechStart] * buf.sampleRate).round.asInteger };
		ids = rig.ids(speechNode: if(buf.notNil) { server.nextNodeID }, speechBuf: buf !? { buf.bufnum });
		this.prSendAt(time, BreathPlanner.expirationMessages(plan, ids));
		inspiration = nil;
		this.prSetState(\expiration, time);
		entry[\offset] = reply[\end];
		groupIndex = groupIndex + 1;
		groupsSpoken = groupsSpoken + 1;
		this.prRecordGroup(entry, reply, time, plan);
		buf !? {
			// Free the buffer once the server has played it to its end.
			this.prAtAlways(time + latency + (reply[\duration] - reply[\speechStart]) + 0.2, {
				this.prFreeSpeechBuffer(buf)
			});
		};
		this.prTextDone(entry);
		this.prPump;
		ends = time + plan[\lengthSpeech];
		this.prAt(ends, { |t| this.prEndGroup(t) });
	}

	prEndGroup { |time|
		if(current.notNil or: { queue.notEmpty }) { this.prInspire(time) } { this.prBecomeIdle(time) };
	}

	prRecordGroup { |entry, reply, time, plan|
		var event = (textId: entry[\id], start: reply[\start], end: reply[\end], text: entry[\string].copyRange(reply[\start], reply[\end] - 1),
			spoken: reply[\spoken], syllables: reply[\syllables], break: reply[\break],
			time: time - epoch, duration: plan[\lengthSpeech], volume: plan[\volumeLung], status: reply[\status],
			inspiration: plan[\inspirationStart] - epoch);
		history.add(event);
		if(history.size > 1000) { history.removeAt(0) };
		mirror.sendEvent("group", [event[\textId], event[\start], event[\end], event[\spoken],
			event[\time], event[\duration], event[\syllables]], this.prDelayFor(time));
		this.changed(\group, event);
	}

	// Now, for what starts from outside the clock (a call, a reply): a Routine woken by a
	// CondVar may carry an older logical time than the present.
	prNow { ^Main.elapsedTime }

	// The delay, from this thread's logical time, of a bundle the server must run at
	// `time` + latency.
	prDelayFor { |time| ^time + latency - thisThread.seconds }

	prSendAt { |time, messages| server.sendBundle(this.prDelayFor(time), *messages) }

	prFreeSpeechBuffer { |buf|
		if(speechBuffers.includes(buf)) { speechBuffers.remove(buf); buf.free };
	}

	// All of them, at `time`: once the server has let go of them.
	prFreeSpeechBuffers { |time|
		speechBuffers.copy.do { |buf| this.prAtAlways(time, { this.prFreeSpeechBuffer(buf) }) };
	}

	// Not cancelled by a change of state: for freeing what the server holds.
	prAtAlways { |time, func|
		SystemClock.schedAbs(time, { func.value; nil });
	}

	prBecomeIdle { |time|
		var gen;
		generation = generation + 1;
		inspiration = nil;
		breathPending = false;
		rig.control !? { this.prSendAt(time, BreathPlanner.idleMessages(rig.ids)) };
		this.prSetState(\idle, time);
		gen = generation;
		this.prTidal(time + 0.5, gen);
		if(current.notNil or: { queue.notEmpty }) { this.prPump };
	}

	prTidal { |time, gen|
		var tidal = BreathPlanner.tidalPlan(params.lowLevel);
		SystemClock.schedAbs(time, {
			if(gen == generation and: { freed.not } and: { state == \idle }) {
				this.prSendAt(time, BreathPlanner.tidalInMessages(tidal, rig.ids));
				SystemClock.schedAbs(time + tidal[\inspiration], {
					if(gen == generation and: { state == \idle }) {
						this.prSendAt(time + tidal[\inspiration], BreathPlanner.tidalOutMessages(tidal, rig.ids))
					};
					nil
				});
				this.prTidal(time + tidal[\period], gen);
			};
			nil
		});
	}

	prStopSpeechNodes {
		var now = this.prNow;
		this.prSendAt(now, [["/g_freeAll", rig.players.nodeID]]);
		this.prFreeSpeechBuffers(now + latency + 0.1);
	}

	prRestartMirror {
		var old = rig.mirror, now = this.prNow;
		rig.buildMirror(now, latency);
		this.prSendAt(now, [old.freeMsg]);
		mirror.listen(rig.mirror.nodeID, rig.frameRate, now - epoch);
	}
}
