/*
BreatherRig: what one character holds on the server.

A group with, in order, a group for the players of breath sounds and speech, the control
synth that writes the six control signals to a 6-channel audio bus, and the mirror
synth that samples that bus for the language. Also a 1-channel bus that carries the speech
to the control synth (the mouth follows it) and the nose and mouth breath samples. `build`
allocates everything and calls back when the server has it; `buildNodes` makes the nodes
again after Cmd-.; `free` gives everything back, so that the server's counts return to
where they were.
*/
BreatherRig {
	var <server, <controlBus, <speechBus, <noseBuf, <mouthBuf, <group, <players, <control, <mirror;
	var <>frameRate = 60, <>out = 0;

	*new { |server| ^super.newCopyArgs(server) }

	*soundsDir { ^PathName(this.filenameSymbol.asString).pathOnly +/+ "../../sounds" }

	// Call from a Routine. Returns nil when it worked, or a message saying what did not.
	build { |nosePath, mouthPath, low, epochLatency|
		var cond = CondVar.new, loaded = 0;
		[nosePath, mouthPath].do { |path|
			if(File.exists(path).not) { ^"breath sample % does not exist".format(path) };
		};
		controlBus = Bus.audio(server, 6);
		speechBus = Bus.audio(server, 1);
		noseBuf = Buffer.read(server, nosePath, action: { loaded = loaded + 1; cond.signalAll });
		mouthBuf = Buffer.read(server, mouthPath, action: { loaded = loaded + 1; cond.signalAll });
		cond.waitFor(10, { loaded == 2 });
		if(loaded < 2) { this.free; ^"the server did not load the breath samples in 10 s" };
		if(noseBuf.numFrames.isNil or: { mouthBuf.numFrames.isNil }) {
			this.free; ^"the breath samples could not be read"
		};
		this.buildNodes(low, epochLatency);
		server.sync;
		^nil
	}

	buildNodes { |low, latency|
		group = Group.basicNew(server);
		players = Group.basicNew(server);
		control = Synth.basicNew(\breatherControl, server);
		mirror = Synth.basicNew(\breatherMirror, server);
		server.sendBundle(latency,
			group.newMsg(server.defaultGroup, \addToTail),
			players.newMsg(group, \addToTail),
			control.newMsg(group, [\out, controlBus.index, \speechBus, speechBus.index]
				++ BreathPlanner.controlSettings(low), \addToTail),
			this.prMirrorMsg
		);
	}

	// A new mirror synth (after a change of frame rate); the caller frees the old one.
	buildMirror { |latency|
		mirror = Synth.basicNew(\breatherMirror, server);
		server.sendBundle(latency, this.prMirrorMsg);
	}

	prMirrorMsg { ^mirror.newMsg(group, [\in, controlBus.index, \rate, frameRate], \addToTail) }

	ids { |speechNode, speechBuf, breathNode|
		^(group: players.nodeID, control: control.nodeID, out: out, speechBus: speechBus.index,
			noseBuf: noseBuf.bufnum, mouthBuf: mouthBuf.bufnum,
			speechNode: speechNode, speechBuf: speechBuf, breathNode: breathNode)
	}

	freeNodes {
		group !? { if(server.serverRunning) { group.free } };
		group = players = control = mirror = nil;
	}

	free {
		this.freeNodes;
		[noseBuf, mouthBuf].do { |buf| buf !? { buf.free } };
		[controlBus, speechBus].do { |bus| bus !? { bus.free } };
		noseBuf = mouthBuf = controlBus = speechBus = nil;
	}

	// After a reboot the server has none of it: forget the numbers without freeing them.
	forget {
		group = players = control = mirror = noseBuf = mouthBuf = controlBus = speechBus = nil;
	}
}
