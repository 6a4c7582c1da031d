/*
BreatherSidecar: the Python sidecar, as SuperCollider sees it.

One instance per port, shared by every character that uses it. It starts the process
(`breather serve`) when no sidecar answers, watches it with a ping every second, and
restarts it when it stops answering; characters learn of a restart through
`addDependant` (the message \restarted) and send their texts again. Requests carry ids and
their replies are matched by id; every responder listens only to 127.0.0.1 at the
sidecar's port. The protocol is python/PROTOCOL.md.
*/
BreatherSidecar {
	classvar <all, <>executable, <>extraArgs = "", <>defaultPort = 57140;
	var <port, <addr, <pid, <startedHere = false, <restarts = 0;
	var responders, pending, nextId = 0, watcher, misses = 0, starting = false, users = 0;
	var <>pingInterval = 1, <>missesBeforeRestart = 2;

	*initClass { all = IdentityDictionary.new }

	*forPort { |port|
		var sidecar;
		port = (port ? defaultPort).asInteger;
		if(port < 1 or: { port > 65535 }) { Error("BreatherSidecar: % is not a port".format(port)).throw };
		sidecar = all[port];
		if(sidecar.isNil) { sidecar = super.new.init(port); all[port] = sidecar };
		^sidecar
	}

	*default { ^this.forPort(defaultPort) }

	// The `breather` command: $BREATHER_SIDECAR, the project's .venv, or the PATH.
	*command {
		var venv = PathName(this.filenameSymbol.asString).pathOnly +/+ "../../.venv/bin/breather";
		^executable ?? { "BREATHER_SIDECAR".getenv } ?? {
			if(File.exists(venv)) { PathName(venv).fullPath.standardizePath } { "breather" }
		}
	}

	init { |argPort|
		port = argPort;
		CmdPeriod.add(this);
		addr = NetAddr("127.0.0.1", port);
		pending = IdentityDictionary.new;
		responders = ['/breather/pong', '/breather/text/ok', '/breather/text/forgotten',
			'/breather/group/reply', '/breather/error'].collect { |path|
			OSCFunc({ |msg| this.prDispatch(msg) }, path, addr).fix
		};
	}

	// Users keep the sidecar: the last `release` stops the watcher and a process we started.
	retain { users = users + 1; this.prWatch }

	release {
		users = (users - 1).max(0);
		if(users == 0) { this.stop }
	}

	request { |path, args, onReply, onError, timeout = 5|
		var id = nextId = nextId + 1 % 2147483647;
		pending[id] = (reply: onReply, error: onError);
		addr.sendMsg(path, id, 0, *args);
		SystemClock.sched(timeout, {
			var waiting = pending.removeAt(id);
			waiting !? { waiting[\error].value(\timeout, "no answer from the sidecar in % s".format(timeout)) };
			nil
		});
		^id
	}

	cancel { |id| pending.removeAt(id) }

	ping { |onPong, onSilence, timeout = 1|
		this.request('/breather/ping', [], onPong, onSilence, timeout)
	}

	// Call `onReady` once the sidecar answers, starting it first if nothing answers.
	ensureRunning { |onReady, onFail, limit = 20|
		this.ping({ |msg| onReady.value(msg) }, {
			this.start;
			this.prAwaitPong(onReady, onFail, limit);
		}, 0.5);
	}

	start {
		var cmd;
		if(starting) { ^this };
		starting = true;
		if(startedHere and: { pid.notNil }) { ("kill" + pid).unixCmd(postOutput: false) };
		cmd = "exec % serve --host 127.0.0.1 --port % --parent-pid % % >> % 2>&1".format(
			this.class.command.shellQuote, port, thisProcess.pid, extraArgs, this.logPath.shellQuote);
		pid = cmd.unixCmd({ |code, exitPid| if(exitPid == pid) { pid = nil } }, false);
		startedHere = true;
		SystemClock.sched(3, { starting = false; nil });
	}

	// Where a sidecar started here writes what it says.
	logPath { ^Platform.defaultTempDir +/+ "breather-sidecar-%.log".format(port) }

	// Stop a process we started, by its own pid; leave one somebody else started.
	stop {
		watcher !? { watcher.stop; watcher = nil };
		if(startedHere and: { pid.notNil }) { ("kill" + pid).unixCmd(postOutput: false) };
		pid = nil;
		startedHere = false;
	}

	// Send a whole text: pieces of bytes, then its length and Adler-32 checksum.
	sendText { |textId, string, onOk, onError, tries = 3|
		var bytes = Int8Array.newFrom(string.ascii);
		var sum = this.class.checksum(bytes);
		var piece = 4096;
		Routine {
			(0, piece .. bytes.size - 1).do { |offset, i|
				addr.sendMsg('/breather/text/piece', 0, 0, textId, offset,
					bytes.copyRange(offset, (offset + piece - 1).min(bytes.size - 1)));
				if(i % 32 == 31) { 0.002.wait };  // pace long texts: UDP buffers are small
			};
			this.request('/breather/text/end', [textId, bytes.size, sum], onOk, { |code, message|
				if(tries > 1 and: { [\timeout, "incomplete-text", "checksum"].includes(code) }) {
					this.sendText(textId, string, onOk, onError, tries - 1)
				} { onError.value(code, message) }
			});
		}.play(SystemClock);
	}

	forget { |textId| this.request('/breather/text/forget', [textId], nil, nil) }

	// A /breather/group/reply message as an Event (see python/PROTOCOL.md).
	*groupReply { |msg|
		^(status: msg[3].asString, start: msg[4], end: msg[5], syllables: msg[6],
			break: msg[7].asString, spoken: msg[8].asString, path: msg[9].asString, duration: msg[10],
			speechStart: msg[11], speechEnd: msg[12], message: msg[13].asString)
	}

	*checksum { |bytes|
		var a = 1, b = 0;
		bytes.do { |byte|
			a = (a + byte.bitAnd(255)) % 65521;
			b = (b + a) % 65521;
		};
		^(b.asHexString(4) ++ a.asHexString(4)).toLower
	}

	// Cmd-. cleared the clocks: nothing pending will time out, and the watcher stopped.
	// The characters waiting for answers stop too (Breather:cmdPeriod).
	cmdPeriod {
		pending.clear;
		starting = false;
		watcher = nil;
		if(users > 0) { this.prWatch };
	}

	free {
		CmdPeriod.remove(this);
		this.stop;
		responders.do(_.free);
		pending.clear;
		all.removeAt(port);
	}

	prDispatch { |msg|
		var id = msg[1], waiting = pending.removeAt(id);
		if(waiting.isNil) { ^this };  // late, cancelled, or somebody else's
		if(msg[0] == '/breather/error') {
			waiting[\error].value(msg[2].asString, msg[3].asString)
		} {
			waiting[\reply].value(msg)
		}
	}

	prAwaitPong { |onReady, onFail, limit|
		var deadline = SystemClock.seconds + limit;
		var try;
		try = {
			this.ping(onReady, {
				if(SystemClock.seconds < deadline) { try.value } {
					onFail.value("the sidecar (%) did not answer on port % within % s"
						.format(this.class.command, port, limit))
				}
			}, 0.5)
		};
		try.value;
	}

	prWatch {
		if(watcher.notNil) { ^this };
		watcher = Routine {
			loop {
				pingInterval.wait;
				this.ping({ misses = 0 }, {
					misses = misses + 1;
					if(misses >= missesBeforeRestart and: { starting.not }) {
						misses = 0;
						restarts = restarts + 1;
						this.start;
						this.prAwaitPong({ this.changed(\restarted) }, { |why| why.warn }, 20);
					}
				}, pingInterval * 0.8);
			}
		}.play(SystemClock);
	}
}
