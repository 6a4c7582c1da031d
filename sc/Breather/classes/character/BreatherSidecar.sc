/*
BreatherSidecar: the Python sidecar, as SuperCollider sees it.

One instance per port, shared by every character that uses it. It starts the process
(`breather serve`) when no sidecar answers, watches it with a ping every second, and
restarts it when it stops answering; characters learn of a restart through
`addDependant` (the message \restarted) and send their texts again. Requests carry random
ids (so that no other local process can guess one and reflect its datagrams into sclang)
and their replies are matched by id; every responder listens only to 127.0.0.1 at the
sidecar's port. Messages are built and read by BreatherProtocol (python/PROTOCOL.md).

A text reaches the sidecar as a file: it is written into the sidecar's private inbox
(named in every pong) and loaded with one request, so that texts of any size up to the
sidecar's limit arrive whole, with no pieces to lose and no checksum to compute on the
clock. A sidecar of another version than the class library is refused with a clear message.
*/
BreatherSidecar {
	// defaultPort: the sidecar asked when none is given, clear of scsynth's 57110 and sclang's
	// 57120; `breather serve` takes it by default (breather.protocol.DEFAULT_PORT, held to it by
	// tests/python/test_protocol_sc.py).
	classvar <all, <>executable, <>extraArgs, <>defaultPort = 57140;
	// Request ids are drawn from 1..maxId: positive int32s.
	classvar maxId = 2147483647;
	// A running sidecar answers a ping in milliseconds: half a second tells a missing one.
	classvar <startPingTimeout = 0.5;
	// A sidecar being started is not started again for this long (Python starts in about 1 s).
	classvar <startGrace = 3;
	// Requests time out by one sweep of the pending ones this often, not by an item on the
	// clock each: an item stays in sclang's scheduler queue (1365 items in all) until its
	// time, answered or not, and a crowd's requests would fill it.
	classvar <timeoutSweep = 0.05;
	var <port, <addr, <pid, <startedHere = false, <restarts = 0;
	var <version, <inbox, <maxTextBytes;
	var responders, pending, watcher, sweeping = false, misses = 0, starting = false, starts = 0, users = 0, fileCounter = 0;
	var replacing = false;
	// A process stopped here that has not exited yet, and since when: until it exits, a pong
	// from it would be taken for a living sidecar's (a character freed, another made at once).
	var dying, dyingSince;
	// How long a start waits for that process to exit, and how often it looks.
	classvar <dyingLimit = 2, <dyingPoll = 0.02;
	var <>pingInterval = 1, <>missesBeforeRestart = 2;
	// Seconds from each request to its reply, the latest `keptReplyTimes` for each address:
	// how quickly the sidecar answers under the load of the moment (a crowd, a benchmark).
	classvar <keptReplyTimes = 4096;
	var <replyTimes;

	*initClass { all = IdentityDictionary.new; extraArgs = [] }

	*forPort { |port|
		var sidecar;
		port = (port ? defaultPort);
		if(port.isKindOf(Integer).not or: { port < 1 } or: { port > 65535 }) {
			Error("BreatherSidecar: % is not a port".format(port.asCompileString)).throw
		};
		sidecar = all[port];
		if(sidecar.isNil) { sidecar = super.new.init(port); all[port] = sidecar };
		^sidecar
	}

	*default { ^this.forPort(defaultPort) }

	// The `breather` command: $BREATHER_SIDECAR, the project's .venv, or the PATH.
	*command {
		var venv = Breather.rootDir +/+ ".venv/bin/breather";
		^executable ?? { "BREATHER_SIDECAR".getenv } ?? {
			if(File.exists(venv)) { venv } { "breather" }
		}
	}

	// The voices the sidecar's TTS knows, as Events (id, name, languages): from
	// `breather voices`, one voice a line, id TAB name TAB languages (comma-separated).
	*voices {
		var out = (this.command.shellQuote + "voices").unixCmdGetStdOut;
		^out.split($\n).reject(_.isEmpty).collect { |line|
			var fields = line.split($\t);
			// id, name, languages and the engine (empty when an engine does not say).
			if([3, 4].includes(fields.size).not) { Error("BreatherSidecar.voices: `breather voices` said %".format(line.quote)).throw };
			(id: fields[0], name: fields[1], languages: fields[2].split($,).reject(_.isEmpty), engine: fields[3] ? "")
		}
	}

	init { |argPort|
		port = argPort;
		CmdPeriod.add(this);
		addr = NetAddr("127.0.0.1", port);
		pending = IdentityDictionary.new;
		replyTimes = IdentityDictionary.new;
		responders = BreatherProtocol.replies.keys.asArray.collect { |path|
			OSCFunc({ |msg| this.prDispatch(msg) }, path, addr).fix
		};
	}

	// Users keep the sidecar: the last `release` stops the watcher and a process we started.
	retain { users = users + 1; this.prWatch }

	release {
		users = (users - 1).max(0);
		if(users == 0) { this.stop }
	}

	// Send a request; `onReply` gets the reply as an Event (BreatherProtocol.parse),
	// `onError` a code and a message: the sidecar's error code, or \timeout.
	request { |path, values, onReply, onError, timeout = 5|
		var id, message;
		while { id = maxId.rand + 1; pending[id].notNil };
		message = BreatherProtocol.message(path, id, values);
		pending[id] = (reply: onReply, error: onError, path: path.asSymbol, sent: Main.elapsedTime, timeout: timeout);
		addr.sendMsg(*message);
		this.prSweep;
		^id
	}

	// While requests are pending, every timeoutSweep seconds: those past their time out.
	prSweep {
		if(sweeping) { ^this };
		sweeping = true;
		SystemClock.sched(timeoutSweep, {
			var now = Main.elapsedTime;
			pending.keys.asArray.do { |id|
				var waiting = pending[id];
				if(waiting.notNil and: { now - waiting[\sent] >= waiting[\timeout] }) {
					pending.removeAt(id);
					// A failing callback must not stop the sweep, which every request relies on.
					{ waiting[\error].value(\timeout, "no answer from the sidecar in % s".format(waiting[\timeout])) }
						.try { |error| error.reportError }
				}
			};
			if(pending.isEmpty) { sweeping = false; nil } { timeoutSweep }
		});
	}

	cancel { |id| pending.removeAt(id) }

	ping { |onPong, onSilence, timeout = 1|
		^this.request('/breather/ping', [], { |pong|
			version = pong[\version];
			inbox = pong[\inbox];
			maxTextBytes = pong[\maxTextBytes];
			onPong.value(pong)
		}, onSilence, timeout)
	}

	// Call `onReady` once the sidecar answers, starting it first if nothing answers;
	// `onFail` gets a message when none answers, or one of another version.
	ensureRunning { |onReady, onFail, limit = 20|
		var checked;
		if(dying.notNil and: { Main.elapsedTime - dyingSince < dyingLimit }) {
			^SystemClock.sched(dyingPoll, { this.ensureRunning(onReady, onFail, limit); nil })
		};
		checked = { |pong|
			if(pong[\version] == Breather.version) { onReady.value(pong) } {
				onFail.value("the sidecar on port % is version %, the class library %: stop it, "
					"or run `make setup` so that both are the same".format(port, pong[\version], Breather.version))
			}
		};
		// A process started here that is still running is busy, not missing: wait for it
		// (the watcher restarts one that stays silent), do not kill it for a start of its own.
		this.ping(checked, {
			if(this.prRunningHere.not) { this.start };
			this.prAwaitPong(checked, onFail, limit);
		}, startPingTimeout);
	}

	start {
		var command, thisStart;
		if(starting) { ^this };
		starting = true;
		thisStart = starts = starts + 1;
		if(startedHere and: { pid.notNil }) { this.prTerminate(pid) };
		// An argument list, not a shell line: nothing in extraArgs is interpreted. The
		// sidecar writes its own log (`breather serve --help`).
		command = [this.class.command, "serve", "--host", "127.0.0.1", "--port", port.asString,
			"--parent-pid", thisProcess.pid.asString] ++ extraArgs.collect(_.asString);
		pid = command.unixCmd({ |code, exitPid|
			if(exitPid == pid) { pid = nil };
			if(exitPid == dying) { dying = nil };
		}, false);
		startedHere = true;
		// The grace of this start, not of one before a stop.
		SystemClock.sched(startGrace, { if(thisStart == starts) { starting = false }; nil });
	}

	// Stop a process we started, by its own pid; leave one somebody else started.
	stop {
		watcher !? { watcher.stop; watcher = nil };
		starting = false;  // a start after this one is a start, not the same one again
		if(startedHere and: { pid.notNil }) {
			dying = pid;
			dyingSince = Main.elapsedTime;
			this.prTerminate(pid);
		};
		pid = nil;
		startedHere = false;
	}

	// Hand a whole text to the sidecar: a file in its inbox, then one request. `onError`
	// gets a code and a message, and is called at once for a text over the sidecar's limit.
	sendText { |textId, string, onOk, onError|
		var name, file;
		if(inbox.isNil) { ^onError.value(\timeout, "the sidecar has not answered yet") };
		if(string.size > maxTextBytes) {
			^onError.value("too-large", "the text is % bytes; the sidecar takes at most % (% MB)"
				.format(string.size, maxTextBytes, maxTextBytes div: (1024 * 1024)))
		};
		fileCounter = fileCounter + 1;
		name = "%-%-%.txt".format(thisProcess.pid, fileCounter, (maxId.rand + 1));
		file = File(inbox +/+ name, "w");
		if(file.isOpen.not) { ^onError.value("bad-text", "cannot write the text into % ".format(inbox)) };
		file.write(string);
		file.close;
		this.request('/breather/text/load', [textId, name, string.size], onOk, onError, 10);
	}

	forget { |textId| this.request('/breather/text/forget', [textId], nil, nil) }

	// Cmd-. cleared the clocks: nothing pending will time out (the watcher, a SkipJack, goes
	// on). The characters waiting for answers stop too (BreatherLifecycle:cmdPeriod).
	cmdPeriod {
		pending.clear;
		starting = false;
		sweeping = false;
	}

	free {
		CmdPeriod.remove(this);
		this.stop;
		responders.do(_.free);
		pending.clear;
		all.removeAt(port);
	}

	prDispatch { |msg|
		var reply = BreatherProtocol.parse(msg), waiting;
		if(reply.isNil) { "BreatherSidecar: a malformed reply: %".format(msg).warn; ^this };
		waiting = pending.removeAt(reply[\id]);
		if(waiting.isNil) { ^this };  // late, cancelled, or somebody else's
		this.prTimed(waiting);
		if(msg[0] == '/breather/error') {
			waiting[\error].value(reply[\code], reply[\message])
		} {
			waiting[\reply].value(reply)
		}
	}

	prTimed { |waiting|
		var times = replyTimes[waiting[\path]] ?? { List.new };
		replyTimes[waiting[\path]] = times;
		times.add(Main.elapsedTime - waiting[\sent]);
		if(times.size > keptReplyTimes) { times.removeAt(0) };
	}

	prRunningHere { ^startedHere and: { pid.notNil } }

	// SIGTERM, not sclang's killProcessByID (SIGKILL): the sidecar then stops its TTS workers
	// and empties its inbox before it exits.
	prTerminate { |id| ["kill", "-TERM", id.asString].unixCmd(postOutput: false) }

	prAwaitPong { |onReady, onFail, limit|
		var deadline = SystemClock.seconds + limit;
		var try;
		try = {
			this.ping(onReady, {
				if(SystemClock.seconds < deadline) { try.value } {
					onFail.value("the sidecar (%) did not answer on port % within % s"
						.format(this.class.command, port, limit))
				}
			}, startPingTimeout)
		};
		try.value;
	}

	// A ping every pingInterval, on SystemClock, by a SkipJack (which Cmd-. does not stop).
	prWatch {
		if(watcher.notNil) { ^this };
		watcher = SkipJack({
			this.ping({ misses = 0 }, {
				// While a process is being started or replaced, its silence is not a miss.
				misses = if(starting or: { replacing }) { 0 } { misses + 1 };
				if(misses >= missesBeforeRestart) {
					misses = 0;
					this.prReplace;
				}
			}, pingInterval * 0.8);
		}, { pingInterval }, name: "BreatherSidecar %".format(port), clock: SystemClock);
	}

	// A sidecar that stopped answering gets dyingLimit more to answer (it may have been
	// stopped for a moment, or been busy): one that does is kept. One that does not, if it was
	// started here, is killed (SIGKILL: a stopped process takes no SIGTERM, and holds its port
	// until it is gone), and a new one starts once it has exited, so that the port is free.
	prReplace {
		replacing = true;
		this.prAwaitPong({ replacing = false }, {
			var old = if(this.prRunningHere) { pid }, deadline = Main.elapsedTime + dyingLimit;
			restarts = restarts + 1;
			old !? { thisProcess.platform.killProcessByID(old) };
			Routine {
				while { old.notNil and: { pid == old } and: { Main.elapsedTime < deadline } } { dyingPoll.wait };
				if(pid == old) { pid = nil };  // gone all the same: SIGKILL cannot be refused
				replacing = false;
				if(watcher.notNil) {  // not stopped meanwhile
					this.start;
					this.prAwaitPong({ this.changed(\restarted) }, { |why| why.warn }, 20);
				};
			}.play(SystemClock);
		}, dyingLimit);
	}
}
