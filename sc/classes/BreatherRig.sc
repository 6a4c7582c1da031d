/*
BreatherRig: what one character holds on the server.

A group with, in order, a group for the players of breath sounds and speech, the control
synth that writes the six control signals and the state to a 7-channel audio bus, and the mirror
synth that samples that bus for the language. Also a 1-channel bus that carries the speech
to the control synth (the mouth follows it) and the nose and mouth breath samples. `build`
allocates everything and calls back when the server has it; `buildNodes` makes the nodes
again after Cmd-.; `free` gives everything back, so that the server's counts return to
where they were.
*/
BreatherRig {
	var <server, <controlBus, <speechBus, <noseBuf, <mouthBuf, <group, <players, <control, <mirror;
	var <>frameRate = 60, <>out = 0, <startedAt;

	*new { |server| ^super.newCopyArgs(server) }

	*soundsDir { ^PathName(this.filenameSymbol.asString).pathOnly +/+ "../../sounds" }

	// Call from a Routine. Returns nil when it worked, or a message saying what did not.
	build { |nosePath, mouthPath, low, latency|
		var cond = CondVar.new, loaded = 0;
		[nosePath, mouthPath].do { |path|
			if(File.exists(path).not) { ^"breath sample % does not exist".format(path) };
		};
		controlBus = Bus.audio(server, BreatherMirror.valueNames.size);
		speechBus = Bus.audio(server, 1);
		noseBuf = Buffer.read(server, nosePath, action: { loaded = loaded + 1; cond.signalAll });
		mouthBuf = Buffer.read(server, mouthPath, action: { loaded = loaded + 1; cond.signalAll });
		cond.waitFor(10, { loaded == 2 });
		if(loaded < 2) { this.free; ^"the server did not load the breath samples in 10 s" };
		if(noseBuf.numFrames.isNil or: { mouthBuf.numFrames.isNil }) {
			this.free; ^"the breath samples could not be read"
		};
		this.buildNodes(low, Main.elapsedTime, latency);
		server.sync;
		^nil
	}

	// The nodes start at `time` + `latency` on the server; `startedAt` keeps `time`.
	buildNodes { |low, time, latency|
		startedAt = time;
		group = Group.basicNew(server);
		players = Group.basicNew(server);
		control = Synth.basicNew(\breatherControl, server);
		mirror = Synth.basicNew(\breatherMirror, server);
		server.sendBundle(time + latency - thisThread.seconds,
			group.newMsg(server.defaultGroup, \addToTail),
			players.newMsg(group, \addToTail),
			control.newMsg(group, [\out, controlBus.index, \speechBus, speechBus.index]
				++ BreathPlanner.controlSettings(low), \addToTail),
			this.prMirrorMsg
		);
	}

	// A new mirror synth (after a change of frame rate); the caller frees the old one.
	buildMirror { |time, latency|
		mirror = Synth.basicNew(\breatherMirror, server);
		server.sendBundle(time + latency - thisThread.seconds, this.prMirrorMsg);
	}

	prMirrorMsg { ^mirror.newMsg(group, [\in, controlBus.index, \rate, frameRate], \addToTail) }

	ids { |speechNode, speechBuf, breathNode|
		^(group: players.nodeID, control: control.nodeID, out: out, speechBus: speechBus.index,
			noseBuf: noseBuf.bufnum, mouthBuf: mouthBuf.bufnum,
			speechNode: speechNode, speechBuf: speechBuf, breathNode: breathNode)
	}

	// Free the nodes `delay` seconds from now (a bundle), or at once.
	freeNodes { |delay|
		group !? { if(server.serverRunning) { server.sendBundle(delay, group.freeMsg) } };
		group = players = control = mirror = nil;
	}

	free { |delay|
		var buffers = [noseBuf, mouthBuf].select(_.notNil);
		this.freeNodes(delay);
		if(delay.isNil) { buffers.do(_.free) } {
			// Once the nodes that read them are gone; their numbers stay taken until then.
			SystemClock.sched(delay + 0.1, { buffers.do(_.free); nil });
		};
		[controlBus, speechBus].do { |bus| bus !? { bus.free } };
		noseBuf = mouthBuf = controlBus = speechBus = nil;
	}

	// After a reboot the server has none of it: forget the numbers without freeing them.
	forget {
		group = players = control = mirror = noseBuf = mouthBuf = controlBus = speechBus = nil;
	}
}
