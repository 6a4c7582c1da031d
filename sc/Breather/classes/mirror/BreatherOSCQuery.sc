/*
BreatherOSCQuery: one character's address space over OSCQuery, served on sclang's behalf.

SuperCollider serves no HTTP and speaks no mDNS, so `Breather:publish` starts a Python
process for it (`breather oscquery`, python/src/breather/clients/oscquery.py) and feeds it: this
writes a description of one mirror client (the character's name, the format, its complete
mapping tables, the range and unit of each value from BreatherMapping.valueSpecs, the frame
rate and sclang's own port) to a JSON file, starts the process on it, and adds it as a
client of the character's mirror in that format, at 127.0.0.1 on the same port number over
UDP. The process serves the tree over HTTP on that port (each method's VALUE the latest it
received), streams values to WebSocket listeners, and advertises itself as _oscjson._tcp.

`free` (also from `unpublish`, a new `publish` and the character's `free`) removes the
client, stops the process by its pid and deletes the file; so does the library's shutdown
or recompile (ShutDown), which would otherwise leave the port held.

A process that stops by itself is posted, with its own message just above and how it ended,
and started again on the same port, as the sidecar is: the mirror client stays. sclang's
unixCmd action gets only WEXITSTATUS of a child's status, 0 for a child killed by a signal
(kill -9) as for a clean exit, so the process runs under a shell (`shellScript`) that waits
for it and exits with its status, 128 + N for signal N, and passes SIGTERM on to it; `pid` is
the shell's. Exit code 2 (the port taken, a description refused) is not retried, nor is a
process that stops within `stableSeconds` of its start `maxQuickRestarts` times in a row;
then the client is removed. A shell killed leaves the process to init, which it notices
(`breather oscquery` stops when its parent changes) before a restart needs the port.
*/
BreatherOSCQuery {
	var <character, <port, <format, <pid, <addr, file, stopping = false;
	// What became of the last process that stopped by itself (a sentence), and how many were restarted.
	var <lastExit, <restarts = 0, quickExits = 0, startedAt;
	classvar <>restartDelay = 0.5, <>stableSeconds = 10, <>maxQuickRestarts = 3;
	// `breather oscquery`'s status for arguments it refuses (the port taken, a bad description).
	const usageError = 2;
	// A shell's status for a child that a signal ended: this plus the signal's number.
	const signalled = 128;
	// The names of the signals that may end the process, by number (POSIX's, as on Linux).
	classvar signalNames;

	*initClass { signalNames = (1: "SIGHUP", 2: "SIGINT", 3: "SIGQUIT", 6: "SIGABRT", 9: "SIGKILL", 11: "SIGSEGV", 15: "SIGTERM") }

	// Publish the client `format` (and `mapping`) of `character` at `port`: throws an Error,
	// and starts nothing, for a bad port, format or mapping.
	*new { |character, port, format = \values, mapping|
		^super.new.init(character, this.checkPort(port), format, mapping)
	}

	// A publish of `character` in place of `old` (a BreatherOSCQuery, or nil): the port, format
	// and mapping are checked before the old one goes.
	*replace { |old, character, port, format, mapping|
		this.checkPort(port);
		BreatherFormat(format, mapping, character.name);
		old !? { old.free };
		^this.new(character, port, format, mapping)
	}

	*checkPort { |port|
		if(port.isKindOf(Integer).not or: { port < 1 } or: { port > 65535 }) {
			Error("Breather.publish: give a port, an Integer 1..65535 (TCP for HTTP, UDP for the mirror), not %"
				.format(port.asCompileString)).throw
		};
		^port
	}

	init { |argCharacter, argPort, argFormat, mapping|
		var made = BreatherFormat(argFormat, mapping, argCharacter.name);  // checks the format and mapping
		character = argCharacter;
		port = argPort;
		format = made.format;
		addr = NetAddr("127.0.0.1", port);
		file = Platform.defaultTempDir +/+ "breather-oscquery-%-%-%.json".format(thisProcess.pid, character.name, port);
		this.prWrite(this.description(made));
		this.prStart;
		ShutDown.add(this);
		character.addClient(addr, format, mapping);
	}

	doOnShutDown { this.free }

	// What the process is told, as an Event (written as JSON).
	description { |made|
		var specs = BreatherMapping.valueSpecs;
		^(name: character.name, format: format, oscPort: NetAddr.langPort, rate: character.frameRate,
			values: specs.collect { |spec| (min: spec.minval, max: spec.maxval, unit: spec.units) },
			tables: made.tables)
	}

	url { ^"http://127.0.0.1:%/".format(port) }

	running { ^pid.notNil }

	free {
		ShutDown.remove(this);
		stopping = true;
		if(character.freed.not) { character.removeClient(addr) };
		// SIGTERM: the process says goodbye over mDNS before it exits.
		pid !? { ["kill", "-TERM", pid.asString].unixCmd(postOutput: false) };
		pid = nil;
		File.delete(file);
	}

	printOn { |stream| stream << "BreatherOSCQuery(" << character.name.asCompileString << ", " << port << ")" }

	// The shell the process runs under (its arguments: the command and its own): its error
	// output joined to what sclang posts; SIGTERM, SIGINT and SIGHUP passed on; the process's
	// status given back, 128 + N for signal N (a `wait` a trap cut short is waited again).
	*shellScript {
		^"\"$0\" \"$@\" 2>&1 & child=$!; trap 'kill -TERM $child 2>/dev/null' TERM INT HUP; "
		"wait $child; status=$?; while kill -0 $child 2>/dev/null; do wait $child; status=$?; done; exit $status"
	}

	prStart {
		// An argument list, not a shell line: nothing given here is interpreted.
		var command = ["/bin/sh", "-c", this.class.shellScript, BreatherSidecar.command, "oscquery",
			"--description", file, "--port", port.asString, "--parent-pid", thisProcess.pid.asString];
		startedAt = SystemClock.seconds;
		pid = command.unixCmd({ |code, exitPid| this.prExited(code, exitPid) }, true);
	}

	// Why a process that was not stopped here ended, from its shell's exit status.
	*exitCause { |code|
		var number = code - signalled;
		^case
			{ number > 0 } { "killed by signal %%".format(number, signalNames[number] !? { |name| " (%)".format(name) } ? "") }
			{ code == 0 } { "it exited by itself, as on a SIGTERM or SIGINT from outside" }
			{ "exit code %; see its message above".format(code) }
	}

	prExited { |code, exitPid|
		var retry;
		if(exitPid != pid) { ^this };
		pid = nil;
		if(stopping) { ^this };
		quickExits = if(SystemClock.seconds - startedAt < stableSeconds) { quickExits + 1 } { 0 };
		retry = code != usageError and: { quickExits <= maxQuickRestarts } and: { character.freed.not };
		lastExit = "the OSCQuery server of % on port % stopped (%)".format(character.name, port, this.class.exitCause(code));
		if(retry) {
			"Breather.publish: %: starting it again".format(lastExit).warn;
			SystemClock.sched(restartDelay, {
				if(stopping.not and: { pid.isNil }) {
					restarts = restarts + 1;
					this.prStart
				};
				nil
			})
		} {
			"Breather.publish: %; it is not started again".format(lastExit).warn;
			if(character.freed.not) { character.removeClient(addr) };
		}
	}

	prWrite { |event|
		var out = File(file, "w");
		if(out.isOpen.not) { Error("Breather.publish: cannot write %".format(file)).throw };
		out.write(BreatherJSON.write(event));
		out.close;
	}
}
