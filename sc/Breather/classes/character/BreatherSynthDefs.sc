/*
BreatherSynthDefs: Breather's SynthDefs, read from synthdefs/breather-synthdefs.scd.

The file returns them as an Array. `ensure` gives them to a server once after each boot,
for the first character that starts there; the others wait until the server has them.
`load` (re-)reads the file and adds them to every running server, so a sound designer can
edit the sounds and hear the change live, without recompiling; `all` gives them to the
offline renderer, which writes them into its Score. (Read and sent by every character
instead, a crowd starting at once kept sclang busy for 25 ms a character.)
*/
BreatherSynthDefs {
	// How long a server may take to have them.
	classvar <syncLimit = 10;
	classvar defs, sent;  // server -> \sending or \sent, since its boot
	classvar <sends = 0;  // how many times they were sent to a server, for the tests

	*initClass {
		sent = IdentityDictionary.new;
		Class.initClassTree(ServerBoot);
		ServerBoot.add({ |server| sent.removeAt(server) }, \all);
	}

	*path { ^Breather.quarkDir +/+ "synthdefs/breather-synthdefs.scd" }

	*all { ^defs ?? { defs = this.path.load } }

	// From a Routine, on a running server: true once the server has the SynthDefs (sent now,
	// by another character, or since its boot), false if it did not say so in syncLimit s.
	*ensure { |server|
		var deadline = Main.elapsedTime + syncLimit;
		while { sent[server] == \sending and: { Main.elapsedTime < deadline } } { BreatherSync.poll.wait };
		if(sent[server] == \sent) { ^true };
		^this.prSend(server)
	}

	// Read the file again and add its SynthDefs to every running server; in a Routine, wait
	// until `server` has them.
	*load { |server|
		defs = nil;
		sent.clear;
		if(server.notNil and: { server.serverRunning } and: { thisThread.isKindOf(Routine) }) { ^this.prSend(server) };
		this.all.do { |def| def.add };
	}

	// Add them (to the SynthDescLib and every running server), and wait for `server`.
	*prSend { |server|
		var done;
		sent[server] = \sending;
		sends = sends + 1;
		this.all.do { |def| def.add };
		done = BreatherSync.wait(server, syncLimit);
		if(done) { sent[server] = \sent } { sent.removeAt(server) };
		^done
	}
}
