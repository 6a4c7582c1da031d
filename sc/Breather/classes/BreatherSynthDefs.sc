/*
BreatherSynthDefs: Breather's SynthDefs, read from synthdefs/breather-synthdefs.scd.

The file returns them as an Array. `load` (re-)reads the file and adds them to a server,
so a sound designer can edit the sounds and hear the change live, without recompiling;
`all` gives them to the offline renderer, which writes them into its Score. `ensure` adds
them to a server once per boot (its process id says which boot), so that a crowd of
characters starting on one server compiles and sends them once, not once a character.
*/
BreatherSynthDefs {
	// Server -> its pid when it got them (a remote server, whose pid is unknown, gets them every time).
	classvar defs, sentTo;

	*path { ^Breather.quarkDir +/+ "synthdefs/breather-synthdefs.scd" }

	*all { ^defs ?? { defs = this.path.load } }

	// Read the file again and add its SynthDefs to every running server; in a Routine, wait
	// until `server` has them.
	*load { |server|
		defs = nil;
		sentTo = IdentityDictionary.new;
		this.all.do { |def| def.add };
		this.prSent(server);
	}

	// What a character starting calls: the SynthDefs on `server`, loaded unless this boot of
	// it has them already.
	*ensure { |server|
		if(defs.isNil or: { sentTo.isNil }) { ^this.load(server) };
		if(server.pid.isNil or: { sentTo[server] != server.pid }) {
			defs.do { |def| def.add };
			this.prSent(server);
		};
	}

	*prSent { |server|
		if(server.notNil and: { server.serverRunning } and: { thisThread.isKindOf(Routine) }) {
			server.sync;
			sentTo[server] = server.pid;
		};
	}
}
