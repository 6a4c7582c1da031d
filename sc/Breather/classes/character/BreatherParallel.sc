/*
BreatherParallel: where the characters of one server put their groups, so that supernova
runs them in parallel.

Characters are independent of each other: no one reads another's buses. On supernova
(asked once per boot with /version) every character's group goes into one ParGroup at the
tail of the default group, which supernova spreads over its threads; inside a character's
group the order stays (players, control synth, mirror synth). On scsynth, which runs one
thread, the groups go to the tail of the default group as before, and there is no ParGroup.

Shared and reference-counted like the breath takes (BreatherTakes): `retain` from a
Routine, `release` by each character; the last one frees the ParGroup. Cmd-. frees the
ParGroup with every other node: the first character to rebuild sends it again
(`messages` gives its p_new once after each Cmd-.).
*/
BreatherParallel {
	// Seconds the server may take to answer /version.
	classvar <versionLimit = 2;
	classvar all;  // server -> BreatherParallel
	var <server, <program, <parGroup, users = 0, sent = false, asked;

	*initClass { all = IdentityDictionary.new }

	// From a Routine on a running server: the server's, with the caller counted in.
	*retain { |server|
		var shared = all[server];
		if(shared.isNil) {
			shared = super.newCopyArgs(server);
			all[server] = shared;  // before asking, so that those who come meanwhile wait for it
			shared.init;
		} { shared.prAwait };
		shared.prCountIn;
		^shared
	}

	// After a reboot the server has none of it: forget it without freeing its node ID.
	*forget { |server| all.removeAt(server) !? { |shared| CmdPeriod.remove(shared) } }

	init {
		asked = CondVar.new;
		program = this.class.programOf(server);
		asked.signalAll;
		if(this.parallel) {
			parGroup = ParGroup.basicNew(server, server.nextPermNodeID);
			CmdPeriod.add(this);
		};
	}

	// From a Routine: "scsynth" or "supernova", as a running server says of itself (/version;
	// "scsynth" if it does not answer).
	*programOf { |server|
		var cond = CondVar.new, name, func;
		func = OSCFunc({ |msg| name = msg[1].asString; cond.signalAll }, '/version.reply', server.addr);
		server.sendMsg('/version');
		cond.waitFor(versionLimit, { name.notNil });
		func.free;
		^if(name.notNil and: { name.toLower.contains("supernova") }) { "supernova" } { "scsynth" }
	}

	parallel { ^program == "supernova" }

	// Where a character's group goes.
	target { ^parGroup ? server.defaultGroup }

	// The ParGroup's p_new, once after it was made or Cmd-. freed it; otherwise none.
	messages {
		if(parGroup.isNil or: { sent }) { ^[] };
		sent = true;
		^[parGroup.newMsg(server.defaultGroup, \addToTail)]
	}

	cmdPeriod { sent = false }

	// One user lets go; the last frees the ParGroup `delay` s from now (after its characters' groups).
	release { |delay|
		users = (users - 1).max(0);
		if(users > 0) { ^this };
		if(all[server] === this) { all.removeAt(server) };
		CmdPeriod.remove(this);
		parGroup !? {
			if(server.serverRunning) { server.sendBundle(delay, parGroup.freeMsg) };
			server.freePermNodeID(parGroup.nodeID);
			parGroup = nil;
		};
	}

	prCountIn { users = users + 1 }

	prAwait { asked.waitFor(versionLimit * 2, { program.notNil }) }
}
