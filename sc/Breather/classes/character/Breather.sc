/*
Breather: a speech-breathing instrument for one virtual character, and what a user calls.

`Breather(s, \ada)` starts a character (BreatherLifecycle: the server, a sidecar that
answers), builds its rig on the server (BreatherRig) and starts quiet breathing. `say`
queues a text with the character's ledger (BreatherLedger), which fetches its breath
groups; the state machine (BreatherStateMachine) breathes in before each group and speaks
it on the breath out, while the control signals and events are mirrored to any OSC client
(BreatherMirror). Two fields say where a character is: `status`, its life (\starting,
\running, \offline, \failed, \freed), and `state`, its breathing (\idle, \inspiration,
\expiration, \hold).

This class checks what a user gives it, keeps the registry of characters (one name per
server), and wires the parts together; it keeps the parts' state in none of its own fields.
Its settings (voice, lang, markers, style, seed) are a BreatherSettings, its glides and
morphs a BreatherGlides; routing and the control buses are the rig's, the default breath
sounds BreatherTakes'.
*/
Breather {
	classvar <all, version;
	// The latency when the server has none: SuperCollider's own default.
	classvar <defaultLatency = 0.2;
	var <server, <name, <params, <sidecar, <rig, <mirror, <ledger, <life, <machine, <glides;
	var <latency, <settings, sounds, midi, <published;
	// Seconds from a `say` (to an idle character) to its first inspiration, in logical time.
	var <lead = 0;

	*initClass { all = IdentityDictionary.new }

	// The parameters that glide (glide).
	*glideKeys { ^BreatherGlides.keys }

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

	// The quark (sc/Breather; this file is its classes/character/Breather.sc), and the checkout.
	*quarkDir { ^this.filenameSymbol.asString.dirname.dirname.dirname }
	*rootDir { ^this.quarkDir.dirname.dirname }

	// The version, from Breather.quark: the sidecar must be the same one.
	*version { ^version ?? { version = (this.quarkDir +/+ "Breather.quark").load[\version] } }
	*loadSynthDefs { |server| BreatherSynthDefs.load(server) }

	// Room for a crowd on one server, in `options` before the boot (BreatherRig).
	*prepareOptions { |options, characters| ^BreatherRig.prepareOptions(options, characters) }

	// Render a take offline: see BreatherRender.
	*render { |text, path, params, action, sidecarPort, style, seed, breathSounds|
		^BreatherRender.render(text, path, params, action, sidecarPort, style, seed, breathSounds ? BreatherTakes.defaultSounds)
	}

	// The default in-breaths (BreatherTakes.loadDefault), at once for the characters that play
	// them. A folder is measured in the background (BreathSounds.read), so that the characters
	// keep their time; `action` gets the BreathSounds, or nil and why not.
	*loadBreathSounds { |path, action|
		if(path.isKindOf(String)) {
			^BreathSounds.read(path, { |sounds, why|
				if(sounds.isNil) { action.value(nil, why) } { this.prShareBreathSounds(sounds, action) }
			})
		};
		^this.prShareBreathSounds(path, action)
	}

	*prShareBreathSounds { |sounds, action|
		var loaded = BreatherTakes.loadDefault(sounds);
		all.do { |character| if(character.prUsesDefaultSounds) { character.prLoadSounds(nil) } };
		action.value(loaded);
		^loaded
	}

	*breathSounds { ^BreatherTakes.defaultSounds }

	// Characters take turns, each breathing in before it answers (BreatherConversation).
	*converse { |turns, overlap = 0| ^BreatherConversation(turns, overlap).play }

	// The sidecar's voices, as Events; sclang waits for `breather voices` (about a second).
	*voices { ^BreatherSidecar.voices }

	// A control window for every character (BreatherGui).
	*gui { ^BreatherGui.showAll }

	init { |argServer, argName, argParams, argSidecar, action|
		server = argServer;
		name = argName;
		params = argParams;
		sidecar = argSidecar;
		latency = server.latency ? defaultLatency;
		settings = BreatherSettings(BreathVariation.seedFor(name));
		glides = BreatherGlides({ |time|
			if(this.ready and: { rig.control.notNil }) {
				machine.sendAt(time, BreathPlanner.glideMessages(this.lowLevelAt(time), rig.ids))
			}
		});
		rig = BreatherRig(server);
		mirror = BreatherMirror(name, server);
		ledger = BreatherLedger(server, sidecar, name);
		ledger.requestArgs = { |entry, offset| settings.groupRequestArgs(entry[\id], offset, this.lowLevel, entry[\serial]) };
		machine = BreatherStateMachine(server, rig, ledger, this);
		ledger.onReady = { |group| machine.groupReady(group) };
		ledger.onDropped = { machine.textDropped };
		all[this.class.prKey(server, name)] = this;
		params.addDependant(this);
		sidecar.addDependant(this);
		sidecar.retain;
		life = BreatherLifecycle(this, server, sidecar, action);
		life.start;
	}

	// --- what a user calls ---------------------------------------------------------------

	status { ^life.status }
	failure { ^life.failure }
	ready { ^life.ready }
	freed { ^life.freed }
	history { ^ledger.history }
	state { ^machine.state }

	// Time zero of its frames and events (logical time), from its first start.
	epoch { ^life.epoch }

	// The planner's low-level parameters (BreatherSettings.lowLevel), glides where they have got to.
	lowLevel { ^this.lowLevelAt(Main.elapsedTime) }
	lowLevelAt { |time| ^glides.apply(settings.lowLevel(params), time) }

	// 0 breathes in at once, on an estimate; BreatherStateMachine.startLead waits for the first group.
	lead_ { |seconds|
		if(seconds.isNumber.not or: { seconds.isNaN } or: { seconds < 0 } or: { seconds > 2 }) {
			Error("Breather.lead: give seconds, 0..2, not %".format(seconds.asCompileString)).throw
		};
		lead = seconds;
	}

	// The value shapes the groups from the next one on, as with `set`; the sound glides now.
	glide { |name, value, seconds|
		var keys, now = Main.elapsedTime, from;
		this.prCheckUsable("glide");
		keys = BreatherGlides.keysOf(name);
		BreatherGlides.checkSeconds("glide", seconds);
		from = this.lowLevelAt(now);
		params.set(name.asSymbol, value);  // checks the value; throws and changes nothing
		glides.glide(keys, from, seconds, now);
	}

	// Every parameter moves from preset `from` to `to`; the params become `to` at once.
	morph { |from, to, seconds|
		var now = Main.elapsedTime, a, b;
		this.prCheckUsable("morph");
		a = this.prPresetParams(from);
		b = this.prPresetParams(to);
		BreatherGlides.checkSeconds("morph", seconds);
		glides.morph(a.lowLevel, seconds, now);
		this.prSetParams(b);
	}

	gliding { ^glides.gliding }
	holds { ^machine.holds }
	lateGroups { ^machine.lateGroups }
	groupsSpoken { ^machine.groupsSpoken }

	// `quant` puts the first inspiration on the grid of `clock` (BreatherStateMachine.checkQuant).
	say { |text, quant, clock, at|
		var entry;
		this.prCheckUsable("say");
		quant = BreatherStateMachine.checkQuant(quant);
		clock = BreatherStateMachine.checkClock(clock);
		at = BreatherStateMachine.checkAt(at, quant);
		if(text.isKindOf(String).not) {
			Error("Breather.say: give a String, not %".format(text.asCompileString)).throw
		};
		if(text.every(_.isSpace)) { "Breather %: nothing to say".format(name).warn; ^this };
		entry = ledger.add(text);  // throws for a text over the sidecar's limit
		quant !? { entry[\quant] = quant; entry[\clock] = clock };
		at !? { entry[\at] = at };
		machine.pump;
	}

	// Returns what was not spoken (BreatherLedger.interruptReport), or nil.
	interrupt { |when = \now|
		var report;
		this.prCheckUsable("interrupt");
		if([\now, \word, \group].includes(when).not) {
			Error("Breather.interrupt: when must be \\now, \\word or \\group, not %".format(when.asCompileString)).throw
		};
		report = if(this.ready) { machine.interrupt(when) } { ledger.dropFirst(when) };
		report !? { this.announce(\interrupted, [report[\textId], report[\offset], report[\remainder]], 0, report) };
		^report
	}

	// Returns what was skipped (BreatherStateMachine.skip), or nil.
	skip {
		var skipped;
		this.prCheckUsable("skip");
		if(this.ready.not) { ^nil };
		skipped = machine.skip;
		skipped !? { this.changed(\skipped, skipped) };
		^skipped
	}

	// The texts not yet begun go (their strings are returned); the one being spoken finishes.
	clear {
		this.prCheckUsable("clear");
		^ledger.clearQueue.collect(_[\string])
	}

	queue { ^ledger.entries.collect { |entry| entry[\string].copyToEnd(entry[\offset]) } }

	set { |... pairs|
		this.prCheckUsable("set");
		params.set(*pairs);  // checks every pair first; throws on unknown names
		glides.end(pairs[0, 2..]);  // a value set ends its glide
	}

	// Another set of parameters, from the next breath group on.
	params_ { |newParams|
		this.prCheckUsable("params_");
		newParams = BreathParams.from(newParams);
		glides.clear;
		this.prSetParams(newParams);
	}

	prSetParams { |newParams|
		params.removeDependant(this);
		params = newParams;
		params.addDependant(this);
		this.prParamsChanged;
	}

	preset { |presetName ... pairs| this.params = BreathParams.preset(presetName, *pairs) }

	// The settings (BreatherSettings), each checked, from the next group on.
	voice { ^settings.voice }
	voice_ { |string| settings.voice = string; this.prParamsChanged }
	lang { ^settings.lang }
	lang_ { |string| settings.lang = string; this.prParamsChanged }
	markers { ^settings.markers }
	markers_ { |string| settings.markers = string; this.prParamsChanged }

	// Where breaths are placed: \reading (the default), \spontaneous or \paper.
	style { ^settings.style }
	style_ { |name| settings.style = name; this.prParamsChanged }

	// The seed of the breaths' variation (BreathVariation).
	seed { ^settings.seed }
	seed_ { |value| settings.seed = value; this.prParamsChanged }

	// A BreathSounds or a folder of them; nil for the default set. One the server cannot read
	// is posted, and the old sounds stay.
	breathSounds_ { |value|
		var loaded = value !? { BreathSounds.from(value) };
		this.prCheckUsable("breathSounds_");
		sounds = loaded;
		this.prLoadSounds(loaded);
	}

	breathSounds { ^sounds ? this.class.breathSounds }

	stop {
		this.prCheckUsable("stop");
		ledger.clear;
		if(this.ready) {
			machine.stop;
			ledger.freeBuffers(machine.now + latency + BreathPlanner.stopFade + BreatherStateMachine.freeMargin);
		};
	}

	// Frames and events to a client, in a format (BreatherFormat) and mapping of its own.
	addClient { |netAddr, format = \breather, mapping|
		this.prCheckUsable("addClient");
		^mirror.addClient(netAddr, format, mapping)
	}

	removeClient { |netAddr| mirror.removeClient(netAddr) }

	// The tree a client of `format` gets, over OSCQuery (BreatherOSCQuery), in place of an earlier one.
	publish { |port, format = \values, mapping|
		this.prCheckUsable("publish");
		^published = BreatherOSCQuery.replace(published, this, port, format, mapping)
	}

	unpublish { published !? { published.free }; published = nil }
	clients { ^mirror.clients.copy }

	// Seconds from a bundle's logical time to the server's; the mirror's time tags follow.
	latency_ { |seconds| latency = seconds; mirror.latency = seconds }
	frameRate { ^rig.frameRate }

	frameRate_ { |rate|
		var now;
		rig.frameRate = rate;  // checks it
		if(this.ready) {
			now = machine.now;
			rig.restartMirror(now, latency);
			mirror.listen(rig.mirrorSynth.nodeID, rig.frameRate, now);
		};
	}

	whenReady { |func| life.whenReady(func) }
	gui { |bounds| ^BreatherGui(this, bounds) }
	speaking { ^ledger.hasText or: { this.state != \idle } }
	controlBus { ^rig.controlBus }

	free {
		if(this.freed) { ^this };
		life.free;  // first, so that the mirror's clients hear of it
		this.lifeTearDown;
	}

	printOn { |stream| stream << "Breather(" << name.asCompileString << ")" }

	// --- routing (BreatherRig checks it): from the next breath and group on -----------------

	out { ^rig.out }
	out_ { |bus| rig.out = bus }

	// The breath sounds and the speech apart; nil follows `out`.
	breathOut { ^rig.breathOut }
	breathOut_ { |bus| rig.breathOut = bus }
	speechOut { ^rig.speechOut }
	speechOut_ { |bus| rig.speechOut = bus }
	pan { ^rig.pan }
	pan_ { |position| rig.pan = position }

	// One control signal (BreatherMirror.valueNames) as a Bus; after a reboot, ask again.
	bus { |name|
		if(this.ready.not) { Error("Breather.bus: % is not running (status %)".format(this.name, this.status)).throw };
		^rig.bus(name)
	}

	// --- MIDI (BreatherMIDI) ----------------------------------------------------------------

	mapMIDI { |param, cc, chan, src| this.prCheckUsable("mapMIDI"); ^this.midi.map(param, cc, chan, src) }
	learnMIDI { |param, chan, action| this.prCheckUsable("learnMIDI"); ^this.midi.learn(param, chan, action) }
	unmapMIDI { |param| midi !? { midi.unmap(param) } }
	mapLines { |lines, note, chan| this.prCheckUsable("mapLines"); ^this.midi.mapLines(lines, note, chan) }
	midi { ^midi ?? { midi = BreatherMIDI(this) } }

	// --- what its life tells it (BreatherLifecycle) ----------------------------------------

	lifeChanged { |status| this.announce(\status, [status, machine.now - (this.epoch ? machine.now)], 0, status) }

	// The server died in a group: what it cut (BreatherLedger.cutReport) is spoken again after the boot.
	lifeCut { |report| this.announce(\cut, [report[\textId], report[\offset], report[\unsaid]], 0, report) }

	// To the mirror's clients (`mirrorArgs`, `delay` s from now) and to the dependants (`changedArgs`).
	announce { |what, mirrorArgs, delay ... changedArgs|
		mirror.sendEvent(what.asString, mirrorArgs, delay);
		this.changed(what, *changedArgs);
	}

	// Give back all that the character holds, once: from `free`, or when its start failed.
	lifeTearDown {
		machine.reset;
		glides.clear;
		params.removeDependant(this);
		sidecar.removeDependant(this);
		// After every bundle already on its way, so that none of them makes a node again.
		ledger.free(machine.now + latency + BreatherStateMachine.freeMargin);
		this.unpublish;
		mirror.free;
		midi !? { midi.free };
		rig.free(machine.delayFor(machine.now));
		sidecar.release;
		all.removeAt(this.class.prKey(server, name));
	}

	update { |who, what ... args|
		case
		{ who === params and: { what == \params } } { this.prParamsChanged }
		{ who === sidecar and: { what == \restarted } } { if(this.freed.not) { ledger.sidecarRestarted } };
	}

	// --- private -----------------------------------------------------------------------

	prCheckUsable { |what|
		if(this.status == \failed) { Error("Breather.%: % could not start: %".format(what, name, this.failure)).throw };
		if(this.freed) { Error("Breather.%: % has been freed".format(what, name)).throw };
	}

	prPresetParams { |preset|
		^case
		{ preset.isKindOf(BreathParams) } { preset }
		{ preset.isKindOf(Symbol) or: { preset.isKindOf(String) } } { BreathParams.preset(preset) }
		{ Error("Breather.morph: give a preset's name or a BreathParams, not %".format(preset.asCompileString)).throw }
	}

	prParamsChanged { if(this.ready) { ledger.argsChanged } }
	prUsesDefaultSounds { ^sounds.isNil and: { this.freed.not } }

	// New takes for a running character (before, its start loads them); the old ones go after
	// the breath that may be playing them.
	prLoadSounds { |breathSounds|
		if(this.ready.not) { ^this };
		Routine {
			var why = rig.loadSounds(breathSounds ? this.class.breathSounds,
				machine.delayFor(machine.now) + BreathPlanner.maxBreathSeconds);
			why !? { "Breather %: %; the old breath sounds stay".format(name, why).error };
		}.play(SystemClock);
	}
}
