/*
BreatherLifecycle: the life of one character, apart from its breathing.

It holds the character's `status`: \starting, \running, \offline (the server went away;
the character comes back by itself when it boots again), \failed or \freed. It starts the
character (boots the server if it must, adds the SynthDefs, makes sure a sidecar of the
same version answers, then lets the character build its rig), and it owns the hooks that
keep the character alive: ServerTree (rebuild the nodes after Cmd-.), CmdPeriod, ServerQuit
and ServerBoot. Each hook is added in one place and removed in `free`. The character
(Breather) is told of each step through its `life...` methods.
*/
BreatherLifecycle {
	// How long a server may take to boot, and a sidecar to answer, before the start fails.
	classvar <bootLimit = 30, <sidecarLimit = 25;
	var <character, <server, <sidecar, <status = \starting, <failure, readyActions;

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

	cmdPeriod { if(this.ready) { character.lifeCmdPeriod } }

	doOnServerTree { if(this.ready) { character.lifeRebuild } }

	doOnServerQuit {
		if(this.freed) { ^this };
		this.prRemoveHooks;
		character.lifeServerLost;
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
		why = character.lifeBuild;  // waits until the server runs the nodes
		if(why.notNil) { ^this.prFail(why) };
		if(this.freed) { ^this };
		ServerTree.add(this, server);
		ServerQuit.add(this, server);
		CmdPeriod.add(this);
		this.prSet(\running);
		character.lifeStarted;
		this.prRunReadyActions;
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
