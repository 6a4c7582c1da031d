/*
BreatherMirror: the control signals and events of one character, sent out as OSC.

The mirror synth samples the 7-channel control bus `rate` times a second and sends each
frame to the language (SendReply); this forwards it to every client as
/breather/<name>/frame: a frame counter (int), the time of the frame in seconds since the
character started (on the server's sample clock: counter / rate), then lung, thorax,
abdomen, neck, nostril, mouth and the state (its code in BreatherProtocol.stateNames).
Events (state changes, breath groups, the character's status) go to the clients as bundles
time-tagged with the moment the server acts on them. A client asks for the schema at
/breather/<name>/handshake and gets /breather/<name>/handshake/reply.
*/
BreatherMirror {
	classvar <valueNames = #[\lung, \thorax, \abdomen, \neck, \nostril, \mouth, \state];
	var <name, <server, <clients, frameFunc, handshakeFunc;
	var <rate = 60, <frames = 0, <lastCounter = 0, counterBase = 0, timeBase = 0, <>busIndex = -1;

	*new { |name, server| ^super.newCopyArgs(name, server).init }

	init {
		clients = List.new;
		handshakeFunc = OSCFunc({ |msg, time, addr|
			var port = msg[1];
			var to = if(port.isKindOf(Integer) and: { port > 0 } and: { port < 65536 }) { NetAddr(addr.ip, port) } { addr };
			to.sendMsg(this.path("handshake/reply"), name, rate, busIndex, valueNames.size, *valueNames);
		}, this.path("handshake"), NetAddr("127.0.0.1", nil)).fix;
	}

	path { |suffix| ^"/breather/%/%".format(name, suffix).asSymbol }

	addClient { |netAddr|
		if(netAddr.isKindOf(NetAddr).not) {
			Error("Breather.addClient: give a NetAddr, not %".format(netAddr.asCompileString)).throw
		};
		if(clients.any { |c| c == netAddr }.not) { clients.add(netAddr) };
	}

	removeClient { |netAddr| clients.removeAllSuchThat { |c| c == netAddr } }

	// Listen to a (new) mirror synth that starts `startsAt` seconds after the character's
	// start. Counters and times go on from the frames forwarded before it.
	listen { |nodeID, frameRate, startsAt|
		frameFunc !? { frameFunc.free };
		rate = frameRate;
		counterBase = lastCounter;
		timeBase = startsAt;
		frameFunc = OSCFunc({ |msg|
			var count = msg.last.asInteger;
			var values = msg[3 .. 9];
			lastCounter = counterBase + count;
			frames = frames + 1;
			this.send(this.path("frame"), [lastCounter, timeBase + ((count - 1) / rate)] ++ values);
			this.changed(\frame, lastCounter, timeBase + ((count - 1) / rate), values);
		}, '/breather/frame', server.addr, argTemplate: [nodeID]).fix;
	}

	// The mirror synth was made again with the same node ID (after Cmd-.), starting
	// `startsAt` seconds after the character's start: its counter starts again from 1.
	restart { |startsAt|
		counterBase = lastCounter;
		timeBase = startsAt;
	}

	send { |path, args|
		clients.do { |client| client.sendMsg(path, *args) }
	}

	// An event, time-tagged `latency` seconds after the current logical time.
	sendEvent { |suffix, args, latency|
		var path = this.path(suffix);
		clients.do { |client| client.sendBundle(latency, [path] ++ args) };
	}

	free {
		frameFunc !? { frameFunc.free };
		handshakeFunc.free;
		frameFunc = nil;
		clients.clear;
	}
}
