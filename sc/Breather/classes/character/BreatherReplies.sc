/*
BreatherReplies: the mirror synths' replies from one server, handed to their mirrors.

Every mirror synth on a server sends its frames to /breather/frame and its answers to marks
to /breather/mark, with its node ID first. One responder for each address per server hands
each reply to the mirror (BreatherMirror) that listens to that node ID, found in a
dictionary: a reply costs the same whether one character or a crowd of them runs there.
(A responder per mirror, each filtering by node ID, would make every reply visit every
mirror: with 128 characters at 60 frames a second, a million visits a second.)

A mirror `listen`s to a node ID and lets it go with `ignore`; the responders are made with
the first mirror on a server and freed with the last.
*/
BreatherReplies {
	classvar all;  // server -> BreatherReplies
	var <server, mirrors, responders;

	*initClass { all = IdentityDictionary.new }

	*forServer { |server|
		var replies = all[server];
		if(replies.isNil) { replies = super.newCopyArgs(server).init; all[server] = replies };
		^replies
	}

	init {
		mirrors = IdentityDictionary.new;
		responders = [
			// The values, then the count (breatherMirror).
			OSCFunc({ |msg| mirrors[msg[1]] !? { |m| m.receiveFrame(msg.last.asInteger, msg[3 .. msg.size - 2]) } },
				'/breather/frame', server.addr).fix,
			OSCFunc({ |msg| mirrors[msg[1]] !? { |m| m.receiveMark(msg[3].asInteger, msg[4], msg[5]) } },
				'/breather/mark', server.addr).fix
		];
	}

	// Hand the replies of node `nodeID` to `mirror` (and no longer those of its old node).
	listen { |mirror, nodeID, oldNodeID|
		oldNodeID !? { if(mirrors[oldNodeID] === mirror) { mirrors.removeAt(oldNodeID) } };
		mirrors[nodeID] = mirror;
	}

	ignore { |mirror, nodeID|
		if(mirrors[nodeID] === mirror) { mirrors.removeAt(nodeID) };
		if(mirrors.isEmpty) {
			responders.do(_.free);
			all.removeAt(server);
		};
	}

	size { ^mirrors.size }
}
