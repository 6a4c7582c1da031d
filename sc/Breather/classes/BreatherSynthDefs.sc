/*
BreatherSynthDefs: Breather's SynthDefs, read from synthdefs/breather-synthdefs.scd.

The file returns them as an Array. `load` (re-)reads the file and adds them to a server,
so a sound designer can edit the sounds and hear the change live, without recompiling;
`all` gives them to the offline renderer, which writes them into its Score.
*/
BreatherSynthDefs {
	classvar defs;

	*path { ^Breather.quarkDir +/+ "synthdefs/breather-synthdefs.scd" }

	*all { ^defs ?? { defs = this.path.load } }

	// Read the file again and add its SynthDefs to every running server; in a Routine, wait
	// until `server` has them.
	*load { |server|
		defs = nil;
		this.all.do { |def| def.add };
		if(server.notNil and: { server.serverRunning } and: { thisThread.isKindOf(Routine) }) { server.sync };
	}
}
