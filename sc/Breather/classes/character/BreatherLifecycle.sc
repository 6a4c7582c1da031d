/*
BreatherLifecycle: the life of one character, apart from its breathing.

It holds the character's `status`: \starting, \running, \offline (the server went away;
the character comes back by itself when it boots again), \failed or \freed. It starts the
character (boots the server if it must, adds the SynthDefs, makes sure a sidecar of the
same version answers, then lets the character build its rig), and it owns the hooks that
keep the character alive: ServerTree (rebuild the nodes after Cmd-.), CmdPeriod, ServerQuit
and ServerBoot. Each hook is added in one place and removed in `free`. At each step it
works on the character's parts (Breather's rig, mirror, ledger, state machine and glides):
builds them on the server, stops them on Cmd-. and builds their nodes again, forgets them
when the server goes. The character (Breather) is told of its status (`lifeChanged`) and
gives back what it holds when it is freed or fails to start (`lifeTearDown`).
*/
BreatherLifecycle {
	// How long a server may take to boot, and a sidecar to answer, before the start fails.
	classvar <bootLimit = 30, <sidecarLimit = 25;
	var <character, <server, <sidecar, <status = \starting, <failure, readyActions;
	// Time zero of the character's frames and events: its first start (logical time); after a
	// reboot, frames go on from where they were.
	var <epoch;

	*new { |character, server, sidecar, action| ^super.newCopyArgs(character, server, sidecar).init(action) }

	init { |action| readyActions = [action] }

	ready { ^status == \running }

	// Freed, or failed to start (and so freed): nothing more will happen to it.
	freed { ^status == \freed or: { status == \failed } }

	// Run `func` once the character is ready, or failed to start (at once, if it is either).
	whenReady { |func|
		if(this.ready or: { this.freed }) { func.value(character) } { readyActions = readyActions.add(func) };
	}

	start { Routine { this.prStart }.play(SystemClock) }

	free {
		this.prRemoveHooks;
		if(this.freed.not) { this.prSet(\freed) };
	}

	// Cmd-. freed the nodes and cleared the clocks (and with them a glide's steps): stop,
	// and wait for ServerTree to build the nodes again.
	cmdPeriod {
		var machine = character.machine;
		if(this.ready.not) { ^this };
		character.glides.clear;
		machine.reset;
		character.ledger.clear;
		character.ledger.freeBuffers;  // the nodes are gone already
		character.mirror.pause;
		machine.setState(\idle, machine.now);
	}

	// The same node IDs: the mirror goes on listening; its counter starts again.
	doOnServerTree {
		var now = character.machine.now;
		if(this.ready.not) { ^this };
		character.rig.buildNodes(character.lowLevel, now, character.latency);
		character.mirror.restart(now);
		character.machine.becomeIdle(now);
	}

	doOnServerQuit {
		var cuts;
		if(this.freed) { ^this };
		this.prRemoveHooks;
		character.machine.reset;
		character.mirror.pause;
		character.rig.forget;
		// The group being fetched was not spoken: it is asked for again after the boot.
		character.ledger.serverLost;
		// Nor was the end of one the server died in: it is spoken again from the word it cut.
		cuts = character.machine.serverLost(character.mirror.heardUntil);
		cuts.do { |report| character.lifeCut(report) };
		this.prSet(\offline);
		ServerBoot.add(this, server);
	}

	doOnServerBoot {
		ServerBoot.remove(this, server);
		if(this.freed.not) { this.start };
	}

	prStart {
		var cond = CondVar.new, booted = server.serverRunning, answered = false, why;
		this.prSet(\starting);
		if(booted.not) {
			server.waitForBoot({ booted = true; cond.signalAll });
			cond.waitFor(bootLimit, { booted });
			if(booted.not) { ^this.prFail("the server % did not boot in % s".format(server.name, bootLimit)) };
		};
		if(BreatherSynthDefs.ensure(server).not) {
			^this.prFail("the server % did not take the SynthDefs in % s".format(server.name, BreatherSynthDefs.syncLimit))
		};
		// The sidecar first: starting it loads the machine, and the rig's clock starts after.
		sidecar.ensureRunning({ answered = true; cond.signalAll }, { |msg| why = msg; cond.signalAll });
		cond.waitFor(sidecarLimit, { answered or: { why.notNil } });
		if(answered.not) { ^this.prFail(why ? "the sidecar did not answer") };
		if(this.freed) { ^this };
		why = this.prBuild;  // waits until the server runs the nodes
		if(why.notNil) { ^this.prFail(why) };
		if(this.freed) { ^this };
		ServerTree.add(this, server);
		ServerQuit.add(this, server);
		CmdPeriod.add(this);
		this.prSet(\running);
		character.machine.becomeIdle(character.machine.now);
		character.ledger.start;
		this.prRunReadyActions;
	}

	// On a running server, from a Routine: the rig and the mirror. Returns nil or what failed.
	prBuild {
		var rig = character.rig, mirror = character.mirror, latency = character.latency;
		var why = rig.build(character.breathSounds, character.lowLevel, latency);
		if(why.notNil) { ^why };
		epoch = epoch ? rig.startedAt;
		mirror.busIndex = rig.controlBus.index;
		mirror.epoch = epoch;
		mirror.latency = latency;
		mirror.listen(rig.mirrorSynth.nodeID, rig.frameRate, rig.startedAt);
		// Ready once the server runs the nodes, so that a `free` comes after them.
		(rig.startedAt + latency + BreatherStateMachine.correctionMargin - Main.elapsedTime).max(0).wait;
		^nil
	}

	prFail { |why|
		"Breather %: %".format(character.name, why).error;
		failure = why;
		this.prSet(\failed);  // while the mirror's clients can still be told
		character.lifeTearDown;
		this.prRunReadyActions;
	}

	prRunReadyActions {
		readyActions.do { |func| func.value(character) };
		readyActions = [];
	}

	prRemoveHooks {
		ServerTree.remove(this, server);
		ServerQuit.remove(this, server);
		ServerBoot.remove(this, server);
		CmdPeriod.remove(this);
	}

	prSet { |newStatus|
		if(status == newStatus) { ^this };
		status = newStatus;
		character.lifeChanged(newStatus);
	}
}
