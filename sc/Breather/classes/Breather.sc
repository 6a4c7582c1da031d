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
*/
Breather {
	classvar <all, version, defaultSounds;
	// The latency when the server has none: SuperCollider's own default.
	classvar <defaultLatency = 0.2;
	var <server, <name, <params, <sidecar, <rig, <mirror, <ledger, <life, <machine, <epoch;
	var <latency, <voice = "", <markers = "", <lang = "", <style, <seed, sounds, midi, <published;
	// lead: seconds from a `say` (to an idle character) to its first inspiration, in
	// logical time; glides: low-level key -> [from, start, end] (glide, morph).
	var <lead = 0, glides, glideTicking = false;
	// Which parameters glide (glide): each is a low-level key it moves.
	classvar <glideKeys;

	*initClass {
		all = IdentityDictionary.new;
		glideKeys = IdentityDictionary[
			\speakingLoudness -> [\speakingLoudness],
			\amplitudeNeckMotion -> [\amplitudeNeckMotion],
			\amplitudeBreathingSound -> [\amplitudeSoundNose, \amplitudeSoundMouth]
		];
	}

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

	// A crowd on one server: `options` (a ServerOptions, before the boot) with room for
	// `characters` characters. Returns the options.
	*prepareOptions { |options, characters|
		if(options.isKindOf(ServerOptions).not) {
			Error("Breather.prepareOptions: give a ServerOptions, not %".format(options.asCompileString)).throw
		};
		if(characters.isKindOf(Integer).not or: { characters < 1 }) {
			Error("Breather.prepareOptions: give a number of characters, an Integer from 1, not %".format(characters.asCompileString)).throw
		};
		^BreatherRig.prepareOptions(options, characters)
	}

	// Render a take offline: see BreatherRender.
	*render { |text, path, params, action, sidecarPort, style, seed, breathSounds|
		^BreatherRender.render(text, path, params, action, sidecarPort, style, seed, breathSounds ? defaultSounds)
	}

	// In-breath recordings for every character (BreathSounds: a folder of nose* and mouth*
	// files): those made later, and at once those running with the default set. nil goes
	// back to the checkout's own. Throws, and changes nothing, when the folder will not do.
	*loadBreathSounds { |path|
		var loaded = path !? { BreathSounds.from(path) };
		defaultSounds = loaded;
		all.do { |character| if(character.prUsesDefaultSounds) { character.prLoadSounds(nil) } };
		^loaded
	}

	*breathSounds { ^defaultSounds ? BreathSounds.default }

	// Characters take turns ([[ada, "Are you coming?"], [bob, "In a minute."]]), each
	// breathing in before it answers (BreatherConversation). Returns the conversation, playing.
	*converse { |turns, overlap = 0| ^BreatherConversation(turns, overlap).play }

	// The sidecar's voices, as Events (id, name, languages). Runs `breather voices`: sclang
	// waits for it (about a second).
	*voices { ^BreatherSidecar.voices }

	// A control window for every character (BreatherGui).
	*gui { ^BreatherGui.showAll }

	init { |argServer, argName, argParams, argSidecar, action|
		server = argServer;
		name = argName;
		params = argParams;
		sidecar = argSidecar;
		style = BreatherProtocol.defaultStyle;
		latency = server.latency ? defaultLatency;
		seed = BreathVariation.seedFor(name);
		rig = BreatherRig(server);
		mirror = BreatherMirror(name, server);
		ledger = BreatherLedger(server, sidecar, name);
		ledger.requestArgs = { |entry, offset|
			BreathPlanner.groupRequestArgs(entry[\id], offset, this.lowLevel, markers, lang, voice, style, entry[\serial])
		};
		machine = BreatherStateMachine(this);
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

	// The low-level parameters the planner works from: Equation 1's, the placement style and
	// the seed, with any glide or morph where it has got to.
	lowLevel { ^this.lowLevelAt(Main.elapsedTime) }

	lowLevelAt { |time|
		var low = params.lowLevel.put(\style, style).put(\seed, seed);
		glides !? {
			glides.keysValuesDo { |key, g|
				var f = (time - g[1]) / (g[2] - g[1]).max(1e-9);
				if(f < 1) { low[key] = this.class.prBlend(key, g[0], low[key], f.clip(0, 1)) };
			};
		};
		^low
	}

	*prBlend { |key, from, to, f|
		var spec = BreathParams.specs[key];
		if(from.isNumber.not or: { to.isNumber.not }) { ^to };
		// Exponential parameters (loudness, rates, lengths) glide by ratios, the others linearly.
		^if(spec.notNil and: { spec.warp.isKindOf(ExponentialWarp) } and: { from > 0 } and: { to > 0 }) {
			from * ((to / from) ** f)
		} { from + ((to - from) * f) }
	}

	// Seconds from `say` to the first inspiration: 0 (at once, on an estimated plan that the
	// group corrects when it comes) or up to 2 (BreatherStateMachine.startLead, 0.25, lets the
	// first group come back before the breath).
	lead_ { |seconds|
		if(seconds.isNumber.not or: { seconds.isNaN } or: { seconds < 0 } or: { seconds > 2 }) {
			Error("Breather.lead: give seconds, 0..2, not %".format(seconds.asCompileString)).throw
		};
		lead = seconds;
	}

	// Glide `name` to `value` over `seconds`: speakingLoudness (the speech's gain, and the
	// breaths' from one breath to the next), amplitudeNeckMotion (the neck, on the server)
	// and amplitudeBreathingSound (each breath's level, breath by breath). The new value
	// shapes the groups (lengthUtterance follows speakingLoudness) from the next group on,
	// as with `set`.
	glide { |name, value, seconds|
		var keys, now = Main.elapsedTime, from;
		this.prCheckUsable("glide");
		if(name.isKindOf(Symbol).not and: { name.isKindOf(String).not }) {
			Error("Breather.glide: give a parameter's name, not %".format(name.asCompileString)).throw
		};
		keys = glideKeys[name.asSymbol];
		if(keys.isNil) {
			Error("Breather.glide: % does not glide; these do: %; set the others with set (they apply from the next group)"
				.format(name.asCompileString, glideKeys.keys.asArray.sort)).throw
		};
		this.prCheckSeconds("glide", seconds);
		from = this.lowLevelAt(now);
		params.set(name.asSymbol, value);  // checks the value; throws and changes nothing
		keys.do { |key| this.prGlides[key] = [from[key], now, now + seconds] };
		this.prTickGlides(now);
	}

	// From preset (or BreathParams) `from` to `to` over `seconds`: every parameter moves,
	// the body's amplitudes and the speech's gain continuously, the shape of the groups
	// (lengths, budgets, rates) at each group, from where the morph has got to. The
	// character's params become `to`: a `set` during the morph changes where it goes.
	morph { |from, to, seconds|
		var now = Main.elapsedTime, a, b, low;
		this.prCheckUsable("morph");
		a = this.prPresetParams(from);
		b = this.prPresetParams(to);
		this.prCheckSeconds("morph", seconds);
		low = a.lowLevel;
		glides = IdentityDictionary.new;
		low.keysValuesDo { |key, value| if(value.isNumber) { glides[key] = [value, now, now + seconds] } };
		this.prSetParams(b);
		this.prTickGlides(now);
	}

	gliding { ^glides.notNil and: { glides.notEmpty } }

	holds { ^machine.holds }

	lateGroups { ^machine.lateGroups }

	groupsSpoken { ^machine.groupsSpoken }

	// Queue `text`. quant (as Patterns take it: a number of beats, [quant, phase,
	// timingOffset] or a Quant) puts its first inspiration on that grid of `clock`
	// (TempoClock.default), on the server to the sample.
	say { |text, quant, clock|
		var entry;
		this.prCheckUsable("say");
		if(quant.notNil and: { quant.isNumber.not and: { quant.isKindOf(Quant).not }
			and: { quant.isArray.not or: { quant.every(_.isNumber).not } } }) {
			Error("Breather.say: quant must be a number of beats, [quant, phase, timingOffset] or a Quant, not %"
				.format(quant.asCompileString)).throw
		};
		quant = quant !? { quant.asQuant };
		if(quant.notNil and: { quant.quant.isNaN or: { quant.quant.abs == inf } }) {
			Error("Breather.say: quant must be finite, not %".format(quant.quant)).throw
		};
		clock = clock ? TempoClock.default;
		if(clock.isKindOf(TempoClock).not) {
			Error("Breather.say: clock must be a TempoClock, not %".format(clock.asCompileString)).throw
		};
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
		entry = ledger.add(text);
		quant !? { entry[\quant] = quant; entry[\clock] = clock };
		machine.pump;
	}

	// Stop the text being spoken: \now (a fade of BreathPlanner.interruptFade, then the lung
	// falls back to rest), at the end of the current \word, or of the current \group. Texts
	// queued after it go on. Returns what was not spoken, an Event (textId, text, offset:
	// the byte where it begins, remainder: the string from there, when, time), also sent to
	// dependants as \interrupted and to the mirror's clients as /interrupted [textId,
	// offset, remainder]; nil when nothing was being said.
	interrupt { |when = \now|
		var report, entry;
		this.prCheckUsable("interrupt");
		if([\now, \word, \group].includes(when).not) {
			Error("Breather.interrupt: when must be \\now, \\word or \\group, not %".format(when.asCompileString)).throw
		};
		report = if(this.ready) { machine.interrupt(when) } {
			entry = ledger.entries.first;
			entry !? {
				ledger.dropText(entry);
				(textId: entry[\id], text: entry[\string], offset: entry[\offset],
					remainder: entry[\string].copyToEnd(entry[\offset]), when: when, time: nil)
			}
		};
		report !? {
			mirror.sendEvent("interrupted", [report[\textId], report[\offset], report[\remainder]], 0);
			this.changed(\interrupted, report);
		};
		^report
	}

	// The rest of the group being spoken fades out (BreathPlanner.interruptFade), and the
	// next group of the text (or the next text) follows at once; while breathing in for a
	// group, that group is skipped whole. Returns what was skipped, an Event (textId, offset,
	// skipped), also sent to dependants as \skipped; nil when no group was being spoken or
	// breathed for (BreatherStateMachine.skip).
	skip {
		var skipped;
		this.prCheckUsable("skip");
		if(this.ready.not) { ^nil };
		skipped = machine.skip;
		skipped !? { this.changed(\skipped, skipped) };
		^skipped
	}

	// The texts queued and not yet begun go; the one being spoken finishes. Returns their
	// strings.
	clear {
		this.prCheckUsable("clear");
		^ledger.clearQueue.collect(_[\string])
	}

	queue { ^ledger.entries.collect { |entry| entry[\string].copyToEnd(entry[\offset]) } }

	set { |... pairs|
		this.prCheckUsable("set");
		params.set(*pairs);  // checks every pair first; throws on unknown names
		// A value set ends its glide.
		glides !? { pairs.pairsDo { |key| (glideKeys[key.asSymbol] ? [key.asSymbol]).do { |k| glides.removeAt(k) } } };
	}

	// Another set of parameters, from the next breath group on.
	params_ { |newParams|
		this.prCheckUsable("params_");
		newParams = BreathParams.from(newParams);
		glides = nil;
		this.prSetParams(newParams);
	}

	prSetParams { |newParams|
		params.removeDependant(this);
		params = newParams;
		params.addDependant(this);
		this.prParamsChanged;
	}

	preset { |presetName ... pairs| this.params = BreathParams.preset(presetName, *pairs) }

	markers_ { |string| markers = BreatherProtocol.checkMarkers(string); this.prParamsChanged }

	lang_ { |string| lang = this.prCheckWord(string, "lang"); this.prParamsChanged }

	voice_ { |string| voice = this.prCheckWord(string, "voice"); this.prParamsChanged }

	// Where breaths are placed, from the next group on: \reading (the default), \spontaneous or \paper.
	style_ { |name| style = BreatherProtocol.checkStyle(name); this.prParamsChanged }

	// The seed of the breaths' variation (BreathVariation), from the next group on.
	seed_ { |value| seed = BreathVariation.checkSeed(value); this.prParamsChanged }

	// The in-breath recordings this character plays: a BreathSounds, or a folder of them;
	// nil for the set all characters share (Breather.loadBreathSounds). A folder that will not
	// do throws at once; one the server cannot read is posted and the old sounds stay.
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

	// Mirror frames and events to a client, in a format (BreatherFormat) and with a mapping
	// (BreatherMapping) of its own; returns the NetAddr.
	addClient { |netAddr, format = \breather, mapping|
		this.prCheckUsable("addClient");
		^mirror.addClient(netAddr, format, mapping)
	}

	removeClient { |netAddr| mirror.removeClient(netAddr) }

	// Publish what a client of `format` (and `mapping`) gets over OSCQuery: the tree at
	// http://127.0.0.1:port/, advertised as _oscjson._tcp (BreatherOSCQuery). Replaces an
	// earlier publish; returns the BreatherOSCQuery. A bad port, format or mapping throws.
	publish { |port, format = \values, mapping|
		var made;
		this.prCheckUsable("publish");
		BreatherOSCQuery.checkPort(port);
		BreatherFormat(format, mapping, name);  // checked before the old one goes
		this.unpublish;
		made = BreatherOSCQuery(this, port, format, mapping);
		published = made;
		^made
	}

	unpublish { published !? { published.free }; published = nil }

	clients { ^mirror.clients.copy }

	// Seconds from a bundle's logical time to when the server acts on it; the mirror's time tags go with it.
	latency_ { |seconds| latency = seconds; mirror.latency = seconds }

	frameRate { ^rig.frameRate }

	frameRate_ { |rate|
		if(rate.isNumber.not or: { rate <= 0 } or: { rate > BreatherRig.maxFrameRate }) {
			Error("Breather.frameRate: give frames per second, 0 < rate <= %, not %".format(BreatherRig.maxFrameRate, rate)).throw
		};
		rig.frameRate = rate;
		if(this.ready) { this.prRestartMirror };
	}

	// Run `func` once the character is ready, or failed to start (at once, if it is ready).
	whenReady { |func| life.whenReady(func) }

	// The control window (BreatherGui): sliders, presets, Say, the queue and a live scope.
	gui { |bounds| ^BreatherGui(this, bounds) }

	speaking { ^ledger.hasText or: { this.state != \idle } }

	oscPrefix { ^"/breather/" ++ name }

	controlBus { ^rig.controlBus }

	free {
		if(this.freed) { ^this };
		life.free;  // first, so that the mirror's clients hear of it
		this.lifeTearDown;
	}

	printOn { |stream| stream << "Breather(" << name.asCompileString << ")" }

	// --- routing: where the sound goes, and the control signals as buses -------------------

	// The first of the two channels (or a 2-channel audio Bus) the character plays to, from
	// the next breath and group on.
	out { ^rig.out }

	out_ { |bus| rig.out = this.prCheckOut(bus, "out") }

	// The breath sounds and the speech apart (stems, e.g. for effects on one only); nil
	// follows `out`.
	breathOut { ^rig.breathOut }

	breathOut_ { |bus| rig.breathOut = bus !? { this.prCheckOut(bus, "breathOut") } }

	speechOut { ^rig.speechOut }

	speechOut_ { |bus| rig.speechOut = bus !? { this.prCheckOut(bus, "speechOut") } }

	// The stereo position, -1 (left) .. 1 (right).
	pan { ^rig.pan }

	pan_ { |position|
		if(position.isNumber.not or: { position.isNaN } or: { position.abs > 1 }) {
			Error("Breather.pan: give a position -1..1, not %".format(position.asCompileString)).throw
		};
		rig.pan = position;
	}

	// One control signal as a 1-channel audio Bus: \lung, \thorax, \abdomen, \neck,
	// \nostril, \mouth or \state (BreatherMirror.valueNames). Read it with In.ar; after a
	// reboot of the server ask again, since the buses are taken anew.
	bus { |name|
		var index = BreatherMirror.valueNames.indexOf(name.asSymbol);
		if(name.isKindOf(Symbol).not and: { name.isKindOf(String).not } or: { index.isNil }) {
			Error("Breather.bus: % is not a control signal; use one of %".format(name.asCompileString, BreatherMirror.valueNames)).throw
		};
		if(this.ready.not) { Error("Breather.bus: % is not running (status %)".format(this.name, this.status)).throw };
		^Bus.newFrom(rig.controlBus, index, 1)
	}

	// --- MIDI (BreatherMIDI) ----------------------------------------------------------------

	// Controller `cc` on `chan` (nil for any) sets `param` through its ControlSpec.
	mapMIDI { |param, cc, chan, src| this.prCheckUsable("mapMIDI"); ^this.midi.map(param, cc, chan, src) }

	// The next controller that moves sets `param`.
	learnMIDI { |param, chan, action| this.prCheckUsable("learnMIDI"); ^this.midi.learn(param, chan, action) }

	unmapMIDI { |param| midi !? { midi.unmap(param) } }

	// A note-on says the next line of `lines`.
	mapLines { |lines, note, chan| this.prCheckUsable("mapLines"); ^this.midi.mapLines(lines, note, chan) }

	midi { ^midi ?? { midi = BreatherMIDI(this) } }

	// --- what its life tells it (BreatherLifecycle) ----------------------------------------

	// On a running server, from a Routine: the rig and the mirror. Returns nil or what failed.
	lifeBuild {
		var why = rig.build(this.breathSounds, this.lowLevel, latency);
		if(why.notNil) { ^why };
		// Time zero of the frames and events; after a reboot, frames go on from where they were.
		epoch = epoch ? rig.startedAt;
		mirror.busIndex = rig.controlBus.index;
		mirror.epoch = epoch;
		mirror.latency = latency;
		mirror.listen(rig.mirrorSynth.nodeID, rig.frameRate, rig.startedAt);
		// Ready once the server runs the nodes, so that a `free` comes after them.
		(rig.startedAt + latency + BreatherStateMachine.correctionMargin - Main.elapsedTime).max(0).wait;
		^nil
	}

	lifeStarted {
		machine.becomeIdle(machine.now);
		ledger.start;
	}

	// Cmd-. freed the nodes and cleared the clocks: stop, and wait for lifeRebuild.
	lifeCmdPeriod {
		// Cmd-. cleared the clocks, and with them a glide's steps: the glides end.
		glides = nil;
		glideTicking = false;
		machine.reset;
		ledger.clear;
		ledger.freeBuffers;  // the nodes are gone already
		mirror.pause;
		machine.setState(\idle, machine.now);
	}

	lifeRebuild {
		var now = machine.now;
		// The same node IDs: the mirror goes on listening; its counter starts again.
		rig.buildNodes(this.lowLevel, now, latency);
		mirror.restart(now);
		machine.becomeIdle(now);
	}

	lifeServerLost {
		machine.reset;
		mirror.pause;
		rig.forget;
		// The group being fetched was not spoken: it is asked for again after the boot.
		ledger.serverLost;
	}

	lifeChanged { |status|
		mirror.sendEvent("status", [status, machine.now - (epoch ? machine.now)], 0);
		this.changed(\status, status);
	}

	// Give back all that the character holds, once: from `free`, or when its start failed.
	lifeTearDown {
		machine.reset;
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

	prCheckSeconds { |what, seconds|
		if(seconds.isNumber.not or: { seconds.isNaN } or: { seconds < 0 } or: { seconds == inf }) {
			Error("Breather.%: give the seconds it takes, a finite number >= 0, not %".format(what, seconds.asCompileString)).throw
		};
	}

	prPresetParams { |preset|
		^case
		{ preset.isKindOf(BreathParams) } { preset }
		{ preset.isKindOf(Symbol) or: { preset.isKindOf(String) } } { BreathParams.preset(preset) }
		{ Error("Breather.morph: give a preset's name or a BreathParams, not %".format(preset.asCompileString)).throw }
	}

	prGlides { ^glides ?? { glides = IdentityDictionary.new } }

	// While anything glides: a step to the server every BreathPlanner.glideStep s, in logical time.
	prTickGlides { |time|
		if(glideTicking) { ^this };
		glideTicking = true;
		SystemClock.schedAbs(time, { |t|
			var live = this.freed.not and: { glides.notNil } and: { glides.notEmpty };
			if(live and: { this.ready } and: { rig.control.notNil }) {
				machine.sendAt(t, BreathPlanner.glideMessages(this.lowLevelAt(t), rig.ids));
			};
			if(live) { glides.copy.keysValuesDo { |key, g| if(t >= g[2]) { glides.removeAt(key) } } };
			if(live and: { glides.notEmpty }) { BreathPlanner.glideStep } { glideTicking = false; nil }
		});
	}

	prCheckWord { |string, what|
		if(string.isKindOf(String).not or: { string.every { |c| c.isAlphaNum or: { "-_/".includes(c) } }.not }) {
			Error("Breather.%: give letters, digits, - _ or /, not %".format(what, string.asCompileString)).throw
		};
		^string
	}

	// A bus index, from an Integer or a 2-channel audio Bus.
	prCheckOut { |bus, what|
		var index = if(bus.isKindOf(Bus)) {
			if(bus.rate != \audio or: { bus.numChannels < 2 }) {
				Error("Breather.%: give an audio Bus of 2 channels, not %".format(what, bus)).throw
			};
			bus.index
		} { bus };
		if(index.isKindOf(Integer).not or: { index < 0 }) {
			Error("Breather.%: give a bus number (an Integer from 0) or a 2-channel audio Bus, not %".format(what, bus.asCompileString)).throw
		};
		^index
	}

	prParamsChanged { if(this.ready) { ledger.argsChanged } }

	prUsesDefaultSounds { ^sounds.isNil and: { this.freed.not } }

	// New takes on the server for a running character; the old ones go after the breath
	// that may be playing them. Before it runs, `lifeBuild` loads them anyway.
	prLoadSounds { |breathSounds|
		if(this.ready.not) { ^this };
		Routine {
			var why = rig.loadSounds(breathSounds ? this.class.breathSounds,
				machine.delayFor(machine.now) + BreathPlanner.maxBreathSeconds);
			why !? { "Breather %: %; the old breath sounds stay".format(name, why).error };
		}.play(SystemClock);
	}

	prRestartMirror {
		var old = rig.mirrorSynth, now = machine.now;
		rig.buildMirror(now, latency);
		machine.sendAt(now, [old.freeMsg]);
		mirror.listen(rig.mirrorSynth.nodeID, rig.frameRate, now);
	}
}
