/*
Breather: a speech-breathing instrument for one virtual character.

A Breather belongs to one server and has a name; the name is the character's OSC
namespace (/breather/<name>/...) and must be safe to put in an OSC address. This first
version holds only the identity of a character; the state machine, the control buses and
the sidecar arrive in later versions (see the help file).
*/
Breather {
	classvar <version = "0.1.0";
	var <server, <name;

	*new { |server, name = \breather|
		^super.new.init(server, name)
	}

	*checkName { |name|
		var string;
		if(name.isKindOf(Symbol).not and: { name.isKindOf(String).not }) {
			Error("Breather: a name must be a Symbol or String, not %".format(name.class.name)).throw
		};
		string = name.asString;
		if(string.isEmpty or: { string.every { |c| c.isAlphaNum or: { c == $_ } or: { c == $- } }.not }) {
			Error("Breather: name % may hold only letters, digits, _ and -".format(string.quote)).throw
		};
		^string.asSymbol
	}

	init { |argServer, argName|
		server = argServer ? Server.default;
		if(server.isKindOf(Server).not) {
			Error("Breather: server must be a Server, not %".format(argServer.class.name)).throw
		};
		name = this.class.checkName(argName);
	}

	oscPrefix { ^"/breather/" ++ name }

	printOn { |stream| stream << "Breather(" << name.asCompileString << ")" }
}
