/*
BreatherRig: what one character holds on the server.

A group with, in order, a group for the players of breath sounds and speech, the control
synth that writes the six control signals and the state to a 7-channel audio bus, and the
mirror synth that samples that bus for the language (offline: a synth that writes the
frames into a buffer). Also a 1-channel bus that carries the speech to the control synth
(the mouth follows it) and the nose and mouth breath samples.

The rig allocates from its server's allocators and builds its messages in one place, for
a real server (`build`, `buildNodes`) and for an NRT Score alike (`allocate`,
`nodeMessages`, on a Server that never boots). Its node IDs are permanent
(`nextPermNodeID`), so the nodes that `buildNodes` makes again after Cmd-. have the same IDs
and whoever listens to them need not listen anew. `free` gives everything back, so that the
server's counts return to where they were.
*/
BreatherRig {
	var <server, <controlBus, <speechBus, <noseBuf, <mouthBuf, <group, <players, <control, <mirrorSynth;
	// The breath samples are freed this long after the nodes that read them.
	classvar <bufferMargin = 0.1;
	var <>frameRate = 60, <>out = 0, <startedAt, nodeIDs;

	*new { |server| ^super.newCopyArgs(server) }

	*soundsDir { ^Breather.rootDir +/+ "sounds" }

	// Buses, buffer numbers and node IDs, without a message to the server.
	allocate {
		controlBus = Bus.audio(server, BreatherMirror.valueNames.size);
		speechBus = Bus.audio(server, 1);
		noseBuf = Buffer(server);
		mouthBuf = Buffer(server);
		nodeIDs = nodeIDs ?? { { server.nextPermNodeID } ! 4 };
		group = Group.basicNew(server, nodeIDs[0]);
		players = Group.basicNew(server, nodeIDs[1]);
		control = Synth.basicNew(\breatherControl, server, nodeIDs[2]);
		mirrorSynth = Synth.basicNew(\breatherMirror, server, nodeIDs[3]);
	}

	sampleMessages { |nosePath, mouthPath|
		^[noseBuf.allocReadMsg(nosePath), mouthBuf.allocReadMsg(mouthPath)]
	}

	// The character's group at the tail of `target`, its players group and its control synth.
	nodeMessages { |low, target|
		^[
			group.newMsg(target ? server.defaultGroup, \addToTail),
			players.newMsg(group, \addToTail),
			control.newMsg(group, [\out, controlBus.index, \speechBus, speechBus.index]
				++ BreathPlanner.controlSettings(low), \addToTail)
		]
	}

	mirrorMessage { ^mirrorSynth.newMsg(group, [\in, controlBus.index, \rate, frameRate], \addToTail) }

	ids { |speechNode, speechBuf, breathNode|
		^(players: players.nodeID, control: control.nodeID, out: out, speechBus: speechBus.index,
			noseBuf: noseBuf.bufnum, mouthBuf: mouthBuf.bufnum,
			speechNode: speechNode, speechBuf: speechBuf, breathNode: breathNode)
	}

	// On a running server; call from a Routine. Returns nil when it worked, or a message
	// saying what did not.
	build { |nosePath, mouthPath, low, latency|
		var cond = CondVar.new, loaded = 0;
		[nosePath, mouthPath].do { |path|
			if(File.exists(path).not) { ^"breath sample % does not exist".format(path) };
		};
		this.allocate;
		noseBuf.allocRead(nosePath);
		mouthBuf.allocRead(mouthPath);
		server.sync;
		// Their sizes, from the server: zero frames when a file could not be read.
		[noseBuf, mouthBuf].do { |buf| buf.updateInfo({ loaded = loaded + 1; cond.signalAll }) };
		cond.waitFor(10, { loaded == 2 });
		if(loaded < 2) { this.free; ^"the server did not load the breath samples in 10 s" };
		if(noseBuf.numFrames.isNil or: { noseBuf.numFrames == 0 } or: { mouthBuf.numFrames.isNil } or: { mouthBuf.numFrames == 0 }) {
			this.free; ^"the breath samples could not be read"
		};
		this.buildNodes(low, Main.elapsedTime, latency);
		server.sync;
		^nil
	}

	// The nodes start at `time` + `latency` on the server; `startedAt` keeps `time`.
	buildNodes { |low, time, latency|
		startedAt = time;
		server.sendBundle(time + latency - thisThread.seconds, *(this.nodeMessages(low) ++ [this.mirrorMessage]));
	}

	// A new mirror synth (after a change of frame rate), with a new ID; the caller frees the old one.
	buildMirror { |time, latency|
		server.freePermNodeID(nodeIDs[3]);
		nodeIDs[3] = server.nextPermNodeID;
		mirrorSynth = Synth.basicNew(\breatherMirror, server, nodeIDs[3]);
		server.sendBundle(time + latency - thisThread.seconds, this.mirrorMessage);
	}

	// Free the nodes `delay` seconds from now (a bundle), or at once.
	freeNodes { |delay|
		group !? { if(server.serverRunning) { server.sendBundle(delay, group.freeMsg) } };
		nodeIDs.do { |id| server.freePermNodeID(id) };
		nodeIDs = nil;
		group = players = control = mirrorSynth = nil;
	}

	free { |delay|
		var buffers = [noseBuf, mouthBuf].select(_.notNil);
		this.freeNodes(delay);
		if(delay.isNil) { buffers.do(_.free) } {
			// Once the nodes that read them are gone; their numbers stay taken until then.
			SystemClock.sched(delay + bufferMargin, { buffers.do(_.free); nil });
		};
		[controlBus, speechBus].do { |bus| bus !? { bus.free } };
		noseBuf = mouthBuf = controlBus = speechBus = nil;
	}

	// After a reboot the server has none of it: forget the numbers without freeing them.
	forget {
		nodeIDs = nil;
		group = players = control = mirrorSynth = noseBuf = mouthBuf = controlBus = speechBus = nil;
	}
}
