/*
BreatherRig: what one character holds on the server.

A group with, in order, a group for the players of breath sounds and speech, the control
synth that writes the control signals and the state to an audio bus (a channel each:
BreatherMirror.valueNames), and the mirror synth that samples that bus for the language
(offline: a synth that writes the frames into a buffer). Also a 1-channel bus that carries
the speech to the control synth (the mouth follows it), a 4-channel one that carries the
speech's mouth track to it (the jaw and the visemes), and its breath takes (BreatherTakes): on a real server the set it
shares with every character there that plays the same BreathSounds, offline a set of its own.
On supernova its group sits in the ParGroup the server's characters share (BreatherParallel),
so that characters run in parallel.

The rig allocates from its server's allocators and builds its messages in one place, for
a real server (`build`, `buildNodes`) and for an NRT Score alike (`allocate`,
`nodeMessages`, on a Server that never boots). Its node IDs are permanent
(`nextPermNodeID`), so the nodes that `buildNodes` makes again after Cmd-. have the same IDs
and whoever listens to them need not listen anew. `free` gives everything back, so that the
server's counts return to where they were.

It checks what a user routes (the outputs, the pan, the frame rate) and gives its control
signals as Buses (`bus`).
*/
BreatherRig {
	var <server, <controlBus, <speechBus, <mouthBus, <takes, <parallel, <group, <players, <control, <mirrorSynth;
	// Where the sound goes: `out` (the first of two channels), or breath and speech apart
	// (`breathOut`, `speechOut`, nil to follow `out`), at `pan` (-1..1).
	var <frameRate, <out = 0, <breathOut, <speechOut, <pan = 0, <startedAt, nodeIDs;

	// What a character takes at most besides its buses: its 4 nodes and its players (a
	// breath and a speech, and one of each fading out); its speech buffers (the group
	// spoken, the one fetched, one fading out); real-time memory for those synths (KB, with
	// room to spare: a control or mirror synth takes a few KB).
	classvar <nodesPerCharacter = 8, <buffersPerCharacter = 4, <memoryPerCharacter = 128;
	// Above this many characters the server talks to sclang over TCP. Over UDP every mirror
	// frame is a datagram (60 a second per character), and sclang's socket buffer (the
	// system's default, about 200 small datagrams) drops them whenever the interpreter is
	// busy for longer than it holds: 26 ms of 128 characters' frames, and with a frame a
	// /synced or a /b_info a character waits for. TCP's buffer grows, and nothing is dropped.
	classvar <udpCharacters = 16;
	// Mirror frames a second: 60 unless asked (a display's refresh rate, and a game's), up to
	// maxFrameRate (a frame a millisecond; Breather.frameRate_ refuses more). The Python package
	// holds the same (breather.protocol), and tests/python/test_protocol_sc.py compares them.
	classvar <defaultFrameRate = 60, <maxFrameRate = 1000;

	*new { |server| ^super.newCopyArgs(server).frameRate_(defaultFrameRate) }

	frameRate_ { |rate|
		if(rate.isNumber.not or: { rate.isNaN } or: { rate <= 0 } or: { rate > maxFrameRate }) {
			Error("Breather.frameRate: give frames per second, 0 < rate <= %, not %".format(maxFrameRate, rate)).throw
		};
		frameRate = rate;
	}

	out_ { |bus| out = this.class.checkOut(bus, "out") }

	// nil follows `out`.
	breathOut_ { |bus| breathOut = bus !? { this.class.checkOut(bus, "breathOut") } }

	speechOut_ { |bus| speechOut = bus !? { this.class.checkOut(bus, "speechOut") } }

	pan_ { |position|
		if(position.isNumber.not or: { position.isNaN } or: { position.abs > 1 }) {
			Error("Breather.pan: give a position -1..1, not %".format(position.asCompileString)).throw
		};
		pan = position;
	}

	// A bus index, from an Integer or a 2-channel audio Bus.
	*checkOut { |bus, what|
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

	// One control signal (BreatherMirror.valueNames) as a 1-channel audio Bus.
	bus { |name|
		var index = BreatherMirror.valueNames.indexOf(name.asSymbol);
		if(name.isKindOf(Symbol).not and: { name.isKindOf(String).not } or: { index.isNil }) {
			Error("Breather.bus: % is not a control signal; use one of %".format(name.asCompileString, BreatherMirror.valueNames)).throw
		};
		^Bus.newFrom(controlBus, index, 1)
	}

	// Audio bus channels a character takes: its control signals, its speech and its mouth track.
	*audioChannels { ^BreatherMirror.valueNames.size + 1 + this.mouthTrackChannels }

	// The mouth track's channels: viseme, visemeNext, visemeBlend, jaw (breatherMouthTrack).
	*mouthTrackChannels { ^4 }

	// ServerOptions raised where they are too small for `characters` characters on one
	// server (audio buses, nodes, buffers, real-time memory), and TCP for more than
	// udpCharacters; set them before it boots.
	*prepareOptions { |options, characters|
		// Room beyond the characters: the user's own nodes and buffers, and the breath takes.
		var hardware, spare = 256;
		if(options.isKindOf(ServerOptions).not) {
			Error("Breather.prepareOptions: give a ServerOptions, not %".format(options.asCompileString)).throw
		};
		if(characters.isKindOf(Integer).not or: { characters < 1 }) {
			Error("Breather.prepareOptions: give a number of characters, an Integer from 1, not %".format(characters.asCompileString)).throw
		};
		hardware = options.numOutputBusChannels + options.numInputBusChannels;
		options.numAudioBusChannels = options.numAudioBusChannels.max((hardware + (characters * this.audioChannels)).nextPowerOfTwo);
		options.maxNodes = options.maxNodes.max((characters * nodesPerCharacter + spare).nextPowerOfTwo);
		options.numBuffers = options.numBuffers.max((characters * buffersPerCharacter + spare).nextPowerOfTwo);
		options.memSize = options.memSize.max((characters * memoryPerCharacter).nextPowerOfTwo);
		if(characters > udpCharacters) { options.protocol = \tcp };
		^options
	}

	// Buses, buffer numbers for a set of takes of its own (`breathSounds`, a BreathSounds;
	// the default set if nil) and node IDs, without a message to the server: for an NRT Score.
	allocate { |breathSounds|
		this.prAllocateBuses;
		takes = BreatherTakes.private(server, breathSounds);
		this.prAllocateNodes;
	}

	// The messages that load every take, its first channel.
	sampleMessages { ^takes.messages }

	sounds { ^takes !? { takes.sounds } }

	noseBufs { ^takes !? { takes.noseBufs } }

	mouthBufs { ^takes !? { takes.mouthBufs } }

	buffers { ^takes !? { takes.buffers } ? [] }

	// The character's group at the tail of `target` (the default group if nil; on supernova
	// the server's ParGroup, BreatherParallel), its players group and its control synth.
	nodeMessages { |low, target|
		^[
			group.newMsg(target ? server.defaultGroup, \addToTail),
			players.newMsg(group, \addToTail),
			control.newMsg(group, [\out, controlBus.index, \speechBus, speechBus.index, \mouthBus, mouthBus.index]
				++ BreathPlanner.controlSettings(low), \addToTail)
		]
	}

	mirrorMessage { ^mirrorSynth.newMsg(group, [\in, controlBus.index, \rate, frameRate], \addToTail) }

	ids { |speechNode, speechBuf, breathNode, trackNode, trackBuf|
		var sounds = this.sounds;
		^(players: players.nodeID, control: control.nodeID, out: out, breathOut: breathOut ? out, speechOut: speechOut ? out,
			pan: pan, speechBus: speechBus.index, mouthBus: mouthBus.index, trackNode: trackNode, trackBuf: trackBuf,
			noseBufs: this.noseBufs.collect(_.bufnum), mouthBufs: this.mouthBufs.collect(_.bufnum),
			noseGains: sounds.nose.collect(_[\gain]), mouthGains: sounds.mouth.collect(_[\gain]),
			speechNode: speechNode, speechBuf: speechBuf, breathNode: breathNode)
	}

	// On a running server; call from a Routine. Returns nil when it worked, or a message
	// saying what did not.
	build { |breathSounds, low, latency|
		var why = this.prAllocateBuses;
		if(why.notNil) { this.free; ^why };
		takes = BreatherTakes.retain(server, breathSounds);
		if(takes.failure.notNil) { why = takes.failure; takes = nil; this.free; ^why };
		parallel = BreatherParallel.retain(server);
		this.prAllocateNodes;
		this.buildNodes(low, Main.elapsedTime, latency);
		if(BreatherSync.wait(server).not) { this.free; ^"the server % did not answer /sync".format(server.name) };
		^nil
	}

	// The nodes start at `time` + `latency` on the server; `startedAt` keeps `time`.
	buildNodes { |low, time, latency|
		startedAt = time;
		server.sendBundle(time + latency - thisThread.seconds,
			*((parallel !? { parallel.messages } ? []) ++ this.nodeMessages(low, parallel !? { parallel.target }) ++ [this.mirrorMessage]));
	}

	// A new mirror synth (after a change of frame rate), with a new ID, in place of the old
	// one from `time` + `latency`.
	restartMirror { |time, latency|
		var old = mirrorSynth;
		server.freePermNodeID(nodeIDs[3]);
		nodeIDs[3] = server.nextPermNodeID;
		mirrorSynth = Synth.basicNew(\breatherMirror, server, nodeIDs[3]);
		server.sendBundle(time + latency - thisThread.seconds, this.mirrorMessage, old.freeMsg);
	}

	// Free the nodes `delay` seconds from now (a bundle), or at once.
	freeNodes { |delay|
		group !? { if(server.serverRunning) { server.sendBundle(delay, group.freeMsg) } };
		nodeIDs.do { |id| server.freePermNodeID(id) };
		nodeIDs = nil;
		group = players = control = mirrorSynth = nil;
	}

	// Everything back: the nodes `delay` s from now, the takes (if no other character plays
	// them) after the nodes.
	free { |delay|
		this.freeNodes(delay);
		takes !? { takes.release(delay) };
		parallel !? { parallel.release(delay) };
		[controlBus, speechBus, mouthBus].do { |bus| bus !? { bus.free } };
		takes = parallel = controlBus = speechBus = mouthBus = nil;
	}

	// On a running server, from a Routine: other breath sounds (shared with the characters
	// that play them already); the old ones are let go of `delay` s later (after the breaths
	// that read them). Returns nil, or what failed, and then the old takes stay.
	loadSounds { |breathSounds, delay|
		var new = BreatherTakes.retain(server, breathSounds);
		if(new.failure.notNil) { ^new.failure };
		takes !? { takes.release(delay) };
		takes = new;
		^nil
	}

	// After a reboot the server has none of it: forget the numbers without freeing them.
	forget {
		BreatherTakes.forget(server);
		BreatherParallel.forget(server);
		nodeIDs = nil;
		group = players = control = mirrorSynth = takes = parallel = controlBus = speechBus = mouthBus = nil;
	}

	// The control, speech and mouth buses; a message when the server has no room for them.
	prAllocateBuses {
		controlBus = Bus.audio(server, BreatherMirror.valueNames.size);
		speechBus = Bus.audio(server, 1);
		mouthBus = Bus.audio(server, this.class.mouthTrackChannels);
		if(controlBus.isNil or: { speechBus.isNil } or: { mouthBus.isNil }) {
			^"the server has no room for % more audio bus channels (options.numAudioBusChannels is %; "
			"a character takes %)".format(this.class.audioChannels, server.options.numAudioBusChannels, this.class.audioChannels)
		};
		^nil
	}

	prAllocateNodes {
		nodeIDs = nodeIDs ?? { { server.nextPermNodeID } ! 4 };
		group = Group.basicNew(server, nodeIDs[0]);
		players = Group.basicNew(server, nodeIDs[1]);
		control = Synth.basicNew(\breatherControl, server, nodeIDs[2]);
		mirrorSynth = Synth.basicNew(\breatherMirror, server, nodeIDs[3]);
	}
}
