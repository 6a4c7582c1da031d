/*
BreatherMirror: the control signals and events of one character, sent out as OSC.

The mirror synth samples the control bus (a channel a value: `valueNames`) `rate` times a second and sends each
frame to the language (SendReply; the server's BreatherReplies hands it here); this sends it on to every client, in the client's format
(BreatherFormat: \breather, \values, \vmc or \vrchat), as one bundle time-tagged with the
moment the frame's values are on the server's output: the clock of the events, which are
bundles time-tagged with the moment the server acts on them. Those moments come from the
server's sample clock, not from when frames arrive: every `markInterval` seconds the mirror
sends the synth a mark, a time-tagged n_set that the synth answers with its frame count, and
a BreatherFrameClock maps frame counts to times by the marks. So frames and events stay
together however far the sample clock drifts from the system clock.

In the \breather format a frame is /breather/<name>/frame: a counter (int, from 1, with no
gaps across rebuilt mirror synths), the frame's time in seconds since the character started
(its time tag less the latency, on the clock of the events' own times), then lung, thorax,
abdomen, neck, nostril, mouth, the state (its code in BreatherProtocol.stateNames), and the
mouth's shape from the speech's phonemes (they came last, so that older clients read the
first seven as before): jaw (0..1), viseme (BreatherProtocol.visemes, as its index),
visemeNext (the shape it blends into) and visemeBlend (0..1, visemeNext's weight).
A client asks for the schema at /breather/<name>/handshake and gets
/breather/<name>/handshake/reply.
*/
BreatherMirror {
	classvar <valueNames = #[\lung, \thorax, \abdomen, \neck, \nostril, \mouth, \state,
		\jaw, \viseme, \visemeNext, \visemeBlend];
	// Seconds between marks, and how many come at first, a tenth of a second apart.
	classvar <markInterval = 0.5, <quickMarks = 10;
	var <name, <server, clients, handshakeFunc;
	var <rate = 60, <frames = 0, <lastCounter = 0, counterBase = 0, <>busIndex = -1;
	// The time frames and events count from (logical time), and the latency of the bundles.
	var <>epoch = 0, <>latency = 0.2;
	var <clock, nodeID, markTimes, nextMark = 1, firstMark = 1, markGeneration = 0;
	// The logical time whose values the last frame carried (its time tag less the latency):
	// how far the server is known to have played; nil before the first frame.
	var <heardUntil;

	*new { |name, server| ^super.newCopyArgs(name, server).init }

	init {
		clients = List.new;
		markTimes = IdentityDictionary.new;
		handshakeFunc = OSCFunc({ |msg, time, addr|
			var port = msg[1];
			var to = if(port.isKindOf(Integer) and: { port > 0 } and: { port < 65536 }) { NetAddr(addr.ip, port) } { addr };
			to.sendMsg(this.path("handshake/reply"), name, rate, busIndex, valueNames.size, *valueNames);
		}, this.path("handshake"), NetAddr("127.0.0.1", nil)).fix;
	}

	path { |suffix| ^"/breather/%/%".format(name, suffix).asSymbol }

	// Add a client in a format, or give a client already added another format. With no
	// NetAddr, the format's default port on 127.0.0.1 (\vmc 39539, \vrchat 9000). Returns the
	// NetAddr. A bad format or mapping throws an Error and changes nothing.
	addClient { |netAddr, format = \breather, mapping|
		var made = BreatherFormat(format, mapping, name);
		if(netAddr.isNil) {
			if(made.defaultPort.isNil) {
				Error("Breather.addClient: give a NetAddr; format % has no default port".format(made.format.asCompileString)).throw
			};
			netAddr = NetAddr("127.0.0.1", made.defaultPort);
		};
		if(netAddr.isKindOf(NetAddr).not) {
			Error("Breather.addClient: give a NetAddr, not %".format(netAddr.asCompileString)).throw
		};
		this.removeClient(netAddr);
		clients.add((addr: netAddr, format: made));
		^netAddr
	}

	removeClient { |netAddr| clients.removeAllSuchThat { |c| c[\addr] == netAddr } }

	clients { ^clients.collect { |c| c[\addr] } }

	// The BreatherFormat a client gets, or nil.
	formatOf { |netAddr| ^clients.detect { |c| c[\addr] == netAddr } !? { |c| c[\format] } }

	// Listen to a (new) mirror synth, sent to the server at logical time `startTime` (so
	// running from startTime + latency). Counters go on from the frames forwarded before it.
	// The synth's replies come through the server's BreatherReplies.
	listen { |argNodeID, frameRate, startTime|
		BreatherReplies.forServer(server).listen(this, argNodeID, nodeID);
		nodeID = argNodeID;
		rate = frameRate;
		this.restart(startTime);
	}

	// The mirror synth was made (again, with the same node ID after Cmd-.) at `startTime`:
	// its own count starts again from 1, and the counter sent goes on.
	restart { |startTime|
		counterBase = lastCounter;
		clock = BreatherFrameClock(rate, server.sampleRate ? 48000, server.options.blockSize, startTime + latency);
		firstMark = nextMark;
		this.prMarks(startTime);
	}

	// No marks while the server has no mirror synth (after Cmd-. or a lost server).
	pause { markGeneration = markGeneration + 1 }

	// A message to every client in the \breather format, at once.
	send { |path, args|
		clients.do { |c| if(c[\format].format == \breather) { c[\addr].sendMsg(path, *args) } }
	}

	// An event, time-tagged `delay` seconds after the current logical time, to every client
	// whose format takes it.
	sendEvent { |suffix, args, delay|
		var path = this.path(suffix);
		clients.do { |c| if(c[\format].sendsEvent(suffix)) { c[\addr].sendBundle(delay, [path] ++ args) } };
	}

	free {
		this.pause;
		nodeID !? { BreatherReplies.forServer(server).ignore(this, nodeID) };
		nodeID = nil;
		handshakeFunc.free;
		clients.clear;
	}

	// A frame from the mirror synth: its own count and the values.
	receiveFrame { |count, values|
		var tag = clock.timeOf(count), time = tag - latency - epoch, delay = tag - thisThread.seconds;
		lastCounter = counterBase + count;
		frames = frames + 1;
		heardUntil = tag - latency;
		clients.do { |c| c[\addr].sendBundle(delay, *c[\format].frameMessages(lastCounter, time, values)) };
		this.changed(\frame, lastCounter, time, values, tag);
	}

	// The first mark goes with the synth (logical time `startTime`, the same time tag as its
	// s_new, which the server runs first), the next `quickMarks` a tenth of a second apart so
	// that the first frames are soon timed well, then one about every markInterval: each a
	// random part of a control block later, so that where marks fall in their blocks averages out.
	prMarks { |startTime|
		var gen, block = server.options.blockSize / (server.sampleRate ? 48000), made = 1;
		this.pause;
		gen = markGeneration;
		this.prMark(startTime);
		SystemClock.schedAbs(startTime + 0.1, {
			if(gen == markGeneration) {
				this.prMark(thisThread.seconds);
				made = made + 1;
				if(made <= quickMarks) { 0.1 } { markInterval } + block.rand
			} { nil }
		});
	}

	prMark { |time|
		var id = nextMark;
		nextMark = nextMark + 1;
		markTimes[id] = time + latency;
		markTimes.removeAt(id - 64);  // one the server never answered
		server.sendBundle(time + latency - thisThread.seconds, [\n_set, nodeID, \mark, id]);
	}

	// The synth's answer to mark `id`: the last frame's count and the samples since its tick.
	receiveMark { |id, count, since|
		var time = markTimes.removeAt(id);
		if(time.notNil and: { id >= firstMark }) { clock.mark(time, count, since) };
	}
}
