/*
Breather: a speech-breathing instrument for one virtual character.

`Breather(s, \ada)` boots the server if it must, makes sure a sidecar answers
(BreatherSidecar), builds the character's rig (BreatherRig) and starts quiet breathing.
`say` queues a text with the character's ledger (BreatherLedger), which fetches its breath
groups; the character breathes in before each group and speaks it on the breath out,
while its control signals and events are mirrored to any OSC client (BreatherMirror).

Two fields say where it is. `status` is its life: \starting, \running, \offline (the
server went away; it comes back by itself), \failed or \freed. `state` is its breathing:
\idle (quiet tidal breathing), \inspiration, \expiration or \hold. The state machine runs
on SystemClock in logical time. Every transition is planned from the one before, never
from when a message arrived, and reaches the server as a bundle time-tagged `latency`
seconds ahead, so the server acts on it sample-accurately and nothing drifts. While one
group is spoken the next is fetched, so no measurement falls inside an inspiration. If the
group is late anyway, the inspiration begins on an estimate and is corrected when the group
comes; if it is still missing when the inspiration ends, the character holds its breath
(a hold, counted) until it comes. Speech starts from its first voiced sample in the same
bundle, so in the same control block, as the expiration ramp.
*/
Breather {
	classvar <all, version;
	// The breath before a first group, as a person takes before an answer: long enough for
	// a first group request to come back, so that the breath is not an estimate.
	classvar <startLead = 0.25;
	// After becoming idle, the first quiet breath starts this much later.
	classvar <tidalDelay = 0.5;
	// A correction to an estimated inspiration needs this much of it left, or it would reach
	// the server after the inspiration ended.
	classvar <correctionMargin = 0.02;
	// Speech buffers, breath samples and nodes are freed this long after the server is done
	// with them (beyond `latency`): a margin for the server's own scheduling.
	classvar <freeMargin = 0.2;
	// At most this many groups are kept in `history`.
	classvar <historySize = 1000;
	var <server, <name, <params, <sidecar, <rig, <mirror, <ledger;
	var <status = \starting, <state = \idle, <failure, readyActions;
	var inspiration, breathPending = false, generation = 0, groupIndex = 0;
	var <holds = 0, <lateGroups = 0, <groupsSpoken = 0, <history, <epoch;
	var <>latency, <>noseSample, <>mouthSample, <voice = "", <markers = "", <lang = "";

	*initClass { all = IdentityDictionary.new }

	*new { |server, name = \breather, params, sidecarPort, action|
		var key;
		server = server ? Server.default;
		if(server.isKindOf(Server).not) {
			Error("Breather: server must be a Server, not %".format(server.class.name)).throw
		};
		name = this.checkName(name);
		params = BreathParams.from(params);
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

	*prKey { |server, name| ^"%/%".format(server.name, name).asSymbol }

	// The folder of the quark (sc/Breather), and of the whole checkout above it.
	*quarkDir { ^this.filenameSymbol.asString.dirname.dirname }

	*rootDir { ^this.quarkDir.dirname.dirname }

	// The version, from Breather.quark: the sidecar must be the same one.
	*version { ^version ?? { version = (this.quarkDir +/+ "Breather.quark").load[\version] } }

	*loadSynthDefs { |server| BreatherSynthDefs.load(server) }

	// Render a take offline: see BreatherRender.
	*render { |text, path, params, action, sidecarPort| ^BreatherRender.render(text, path, params, action, sidecarPort) }

	// The sidecar's voices, as Events (id, name, languages); waits, so call it from a Routine or the IDE.
	*voices { ^BreatherSidecar.voices }

	init { |argServer, argName, argParams, argSidecar, action|
		server = argServer;
		name = argName;
		params = argParams;
		sidecar = argSidecar;
		latency = server.latency ? 0.2;
		noseSample = BreatherRig.soundsDir +/+ "nose.wav";
		mouthSample = BreatherRig.soundsDir +/+ "mouth.wav";
		history = List.new;
		readyActions = [action];
		rig = BreatherRig(server);
		mirror = BreatherMirror(name, server);
		ledger = BreatherLedger(server, sidecar, name);
		ledger.requestArgs = { |entry, offset| BreathPlanner.groupRequestArgs(entry[\id], offset, params.lowLevel, markers, lang, voice) };
		ledger.onReady = { |group| this.prGroupReady(group) };
		ledger.onDropped = { this.prTextDropped };
		all[this.class.prKey(server, name)] = this;
		params.addDependant(this);
		sidecar.addDependant(this);
		sidecar.retain;
		Routine { this.prStart }.play(SystemClock);
	}

	// --- what a user calls ---------------------------------------------------------------

	ready { ^status == \running }

	freed { ^status == \freed }

	say { |text|
		this.prCheckUsable("say");
		if(text.isKindOf(String).not) {
			Error("Breather.say: give a String, not %".format(text.asCompileString)).throw
		};
		if(text.every(_.isSpace)) { "Breather %: nothing to say".format(name).warn; ^this };
		sidecar.maxTextBytes !? { |limit|
			if(text.size > limit) {
				Error("Breather.say: the text is % bytes; the sidecar takes at most % (% MB): split it".format(
					text.size, limit, limit div: (1024 * 1024))).throw
			}
		};
		ledger.add(text);
		if(this.ready) { this.prPump };
	}

	set { |... pairs|
		this.prCheckUsable("set");
		params.set(*pairs);  // checks every pair first; throws on unknown names
	}

	// Another set of parameters, from the next breath group on.
	params_ { |newParams|
		this.prCheckUsable("params_");
		newParams = BreathParams.from(newParams);
		params.removeDependant(this);
		params = newParams;
		params.addDependant(this);
		this.prParamsChanged;
	}

	preset { |presetName ... pairs| this.params = BreathParams.preset(presetName, *pairs) }

	markers_ { |string| markers = BreatherProtocol.checkMarkers(string); this.prParamsChanged }

	lang_ { |string| lang = this.prCheckWord(string, "lang"); this.prParamsChanged }

	voice_ { |string| voice = this.prCheckWord(string, "voice"); this.prParamsChanged }

	stop {
		this.prCheckUsable("stop");
		ledger.clear;
		if(this.ready) {
			this.prSendAt(this.prNow, BreathPlanner.stopMessages(rig.ids));
			ledger.freeBuffers(this.prNow + latency + BreathPlanner.stopFade + freeMargin);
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
		if(this.ready) { this.prRestartMirror };
	}

	// Run `func` once the character is ready (at once, if it is).
	whenReady { |func|
		if(this.ready) { func.value(this) } { readyActions = readyActions.add(func) };
	}

	speaking { ^ledger.hasText or: { state != \idle } }

	oscPrefix { ^"/breather/" ++ name }

	controlBus { ^rig.controlBus }

	free {
		if(this.freed) { ^this };
		generation = generation + 1;
		ServerTree.remove(this, server);
		ServerQuit.remove(this, server);
		ServerBoot.remove(this, server);
		CmdPeriod.remove(this);
		params.removeDependant(this);
		sidecar.removeDependant(this);
		// After every bundle already on its way, so that none of them makes a node again.
		ledger.free(this.prNow + latency + freeMargin);
		mirror.free;
		rig.free(this.prDelayFor(this.prNow));
		sidecar.release;
		all.removeAt(this.class.prKey(server, name));
		this.prSetStatus(\freed);
	}

	printOn { |stream| stream << "Breather(" << name.asCompileString << ")" }

	// --- lifecycle hooks -----------------------------------------------------------------

	cmdPeriod {
		// Cmd-. freed the nodes and cleared the clocks: stop, and let ServerTree rebuild.
		generation = generation + 1;
		ledger.clear;
		ledger.freeBuffers;  // the nodes are gone already
		inspiration = nil;
		breathPending = false;
		if(this.ready) { this.prSetState(\idle, this.prNow) };
	}

	doOnServerTree {
		var now = this.prNow;
		if(this.ready.not or: { rig.controlBus.isNil }) { ^this };
		// The same node IDs: the mirror goes on listening; its counter starts again.
		rig.buildNodes(params.lowLevel, now, latency);
		mirror.restart(now - epoch);
		this.prBecomeIdle(now);
	}

	doOnServerQuit {
		if(this.freed) { ^this };
		generation = generation + 1;
		rig.forget;
		// The group being fetched was not spoken: it is asked for again after the boot.
		ledger.serverLost;
		inspiration = nil;
		breathPending = false;
		this.prSetStatus(\offline);
		ServerBoot.add(this, server);
	}

	doOnServerBoot {
		ServerBoot.remove(this, server);
		if(this.freed) { ^this };
		Routine { this.prStart }.play(SystemClock);
	}

	update { |who, what ... args|
		case
		{ who === params and: { what == \params } } { this.prParamsChanged }
		{ who === sidecar and: { what == \restarted } } { if(this.freed.not) { ledger.sidecarRestarted } };
	}

	// --- private: starting ---------------------------------------------------------------

	prStart {
		var cond = CondVar.new, booted, answered = false, why;
		this.prSetStatus(\starting);
		if(server.serverRunning.not) {
			booted = false;
			server.waitForBoot({ booted = true; cond.signalAll });
			cond.waitFor(30, { booted });
			if(booted.not) { ^this.prFail("the server % did not boot in 30 s".format(server.name)) };
		};
		BreatherSynthDefs.load(server);
		// The sidecar first: starting it loads the machine, and the rig's clock starts after.
		sidecar.ensureRunning({ answered = true; cond.signalAll }, { |msg| why = msg; cond.signalAll });
		cond.waitFor(25, { answered or: { why.notNil } });
		if(answered.not) { ^this.prFail(why ? "the sidecar did not answer") };
		if(this.freed) { ^this };
		why = rig.build(noseSample, mouthSample, params.lowLevel, latency);
		if(why.notNil) { ^this.prFail(why) };
		// Time zero of the frames and events; after a reboot, frames go on from where they were.
		epoch = epoch ? rig.startedAt;
		mirror.busIndex = rig.controlBus.index;
		mirror.listen(rig.mirrorSynth.nodeID, rig.frameRate, rig.startedAt - epoch);
		// Ready once the server runs the nodes, so that a `free` comes after them.
		(rig.startedAt + latency + correctionMargin - Main.elapsedTime).max(0).wait;
		if(this.freed) { ^this };
		ServerTree.add(this, server);
		ServerQuit.add(this, server);
		CmdPeriod.add(this);
		this.prSetStatus(\running);
		this.prBecomeIdle(this.prNow);
		ledger.start;
		readyActions.do { |func| func.value(this) };
		readyActions = [];
	}

	prFail { |why|
		"Breather %: %".format(name, why).error;
		failure = why;
		this.free;
		this.prSetStatus(\failed);
		readyActions.do { |func| func.value(this) };
		readyActions = [];
	}

	prCheckUsable { |what|
		if(status == \failed) { Error("Breather.%: % could not start: %".format(what, name, failure)).throw };
		if(this.freed) { Error("Breather.%: % has been freed".format(what, name)).throw };
	}

	prCheckWord { |string, what|
		if(string.isKindOf(String).not or: { string.every { |c| c.isAlphaNum or: { "-_/".includes(c) } }.not }) {
			Error("Breather.%: give letters, digits, - _ or /, not %".format(what, string.asCompileString)).throw
		};
		^string
	}

	prSetStatus { |newStatus|
		if(status == newStatus) { ^this };
		status = newStatus;
		mirror.sendEvent("status", [newStatus, this.prNow - (epoch ? this.prNow)], 0);
		this.changed(\status, newStatus);
	}

	// --- private: the ledger's news ------------------------------------------------------

	// Start speaking when idle; the ledger keeps a group fetched ahead.
	prPump {
		if(this.ready.not) { ^this };
		ledger.pump;
		if(state == \idle and: { breathPending.not } and: { ledger.hasText }) {
			this.prScheduleInspiration(this.prNow + startLead);
		};
	}

	prGroupReady { |group|
		var now = this.prNow, plan;
		case
		{ state == \hold } { this.prExpire(now) }
		{ state == \inspiration and: { inspiration.notNil } and: { inspiration[\estimated] } } {
			// Begun on an estimate: correct the volume before the inspiration ends.
			plan = BreathPlanner.groupPlan(group[\reply], params.lowLevel, groupIndex);
			if(now < (inspiration[\end] - correctionMargin)) {
				this.prSendAt(now, BreathPlanner.adjustMessages(inspiration[\plan],
					(lengthInspiration: inspiration[\end] - inspiration[\start], volumeLung: plan[\volumeLung]),
					now - inspiration[\start], rig.ids));
				inspiration[\level] = plan[\volumeLung];
				inspiration[\estimated] = false;
			};
		};
	}

	// A text was dropped: with nothing left to say, a held breath goes back to rest.
	prTextDropped {
		if(this.ready.not or: { ledger.hasText }) { ^this };
		case
		{ state == \hold } {
			this.prSendAt(this.prNow, BreathPlanner.restMessages(rig.ids));
			this.prBecomeIdle(this.prNow);
		}
		{ breathPending } { this.prBecomeIdle(this.prNow) };
	}

	prParamsChanged { if(this.ready) { ledger.argsChanged } }

	// --- private: the state machine ------------------------------------------------------

	prSetState { |newState, time|
		if(state == newState) { ^this };
		state = newState;
		mirror.sendEvent("state", [newState, time - (epoch ? time)], this.prDelayFor(time));
		this.changed(\state, newState, time);
	}

	prAt { |time, func|
		var gen = generation;
		SystemClock.schedAbs(time, { if(gen == generation and: { this.freed.not }) { func.value(time) }; nil });
	}

	prScheduleInspiration { |time|
		generation = generation + 1;  // ends quiet breathing
		breathPending = true;
		this.prAt(time, { |t| this.prInspire(t) });
	}

	prInspire { |time|
		var low = params.lowLevel, plan, estimated = ledger.ready.not;
		breathPending = false;
		if(estimated) { lateGroups = lateGroups + 1 };
		plan = if(estimated) { BreathPlanner.estimatedPlan(low, groupIndex) } {
			BreathPlanner.groupPlan(ledger.prefetch[\reply], low, groupIndex)
		};
		inspiration = BreathPlanner.step(plan, time).putAll((start: time, plan: plan, level: plan[\volumeLung], estimated: estimated));
		inspiration[\end] = inspiration[\expiration];
		this.prSendAt(time, BreathPlanner.inspirationMessages(plan, low, rig.ids(breathNode: server.nextNodeID)));
		this.prSetState(\inspiration, time);
		this.prAt(inspiration[\end], { |t| this.prExpireOrHold(t) });
	}

	prExpireOrHold { |time|
		if(ledger.ready) { ^this.prExpire(time) };
		if(ledger.hasText.not) {
			// The text was dropped while breathing in: breathe out, with nothing to say.
			this.prSendAt(time, BreathPlanner.restMessages(rig.ids));
			^this.prBecomeIdle(time)
		};
		holds = holds + 1;
		this.prSendAt(time, BreathPlanner.holdMessages(rig.ids));
		this.prSetState(\hold, time);
		ledger.pump;
	}

	prExpire { |time|
		var group = ledger.spoken, reply = group[\reply], buf = group[\buffer], low = params.lowLevel;
		var plan = BreathPlanner.groupPlan(reply, low, groupIndex), ids;
		plan[\volumeLung] = inspiration !? { inspiration[\level] } ? plan[\volumeLung];
		plan[\inspirationStart] = inspiration !? { inspiration[\start] } ? time;
		buf !? { plan[\speechFrame] = (reply[\speechStart] * buf.sampleRate).round.asInteger };
		ids = rig.ids(speechNode: if(buf.notNil) { server.nextNodeID }, speechBuf: buf !? { buf.bufnum });
		this.prSendAt(time, BreathPlanner.expirationMessages(plan, ids));
		inspiration = nil;
		this.prSetState(\expiration, time);
		groupIndex = groupIndex + 1;
		groupsSpoken = groupsSpoken + 1;
		this.prRecordGroup(group[\entry], reply, time, plan);
		// Free the buffer once the server has played it to its end.
		buf !? { ledger.releaseBuffer(buf, time + latency + (reply[\duration] - reply[\speechStart]) + freeMargin) };
		this.prAt(BreathPlanner.step(plan, plan[\inspirationStart], time)[\end], { |t| this.prEndGroup(t) });
	}

	prEndGroup { |time|
		if(ledger.hasText) { this.prInspire(time) } { this.prBecomeIdle(time) };
	}

	prRecordGroup { |entry, reply, time, plan|
		var event = (textId: entry[\id], start: reply[\start], end: reply[\end], text: entry[\string].copyRange(reply[\start], reply[\end] - 1),
			spoken: reply[\spoken], syllables: reply[\syllables], break: reply[\break],
			time: time - epoch, duration: plan[\lengthSpeech], volume: plan[\volumeLung], status: reply[\status],
			inspiration: plan[\inspirationStart] - epoch);
		history.add(event);
		if(history.size > historySize) { history.removeAt(0) };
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

	prBecomeIdle { |time|
		var gen;
		generation = generation + 1;
		inspiration = nil;
		breathPending = false;
		rig.control !? { this.prSendAt(time, BreathPlanner.idleMessages(rig.ids)) };
		this.prSetState(\idle, time);
		gen = generation;
		this.prTidal(time + tidalDelay, gen);
		if(ledger.hasText) { this.prPump };
	}

	prTidal { |time, gen|
		var tidal = BreathPlanner.tidalPlan(params.lowLevel);
		SystemClock.schedAbs(time, {
			if(gen == generation and: { this.freed.not } and: { state == \idle }) {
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

	prRestartMirror {
		var old = rig.mirrorSynth, now = this.prNow;
		rig.buildMirror(now, latency);
		this.prSendAt(now, [old.freeMsg]);
		mirror.listen(rig.mirrorSynth.nodeID, rig.frameRate, now - epoch);
	}
}
