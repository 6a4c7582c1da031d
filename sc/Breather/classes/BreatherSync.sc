/*
BreatherSync: wait, from a Routine, until a server has done the asynchronous commands sent
to it before (/sync, answered by /synced), without waiting forever for a lost answer.

`Server:sync` waits for its one /synced with no time-out. The answer is a UDP datagram, and
sclang's socket drops datagrams when they come faster than it reads them: a crowd's mirror
frames (60 a second per character) fill its receive buffer (the system's default, about 200
small datagrams) whenever the interpreter is busy for a few tens of milliseconds. A character
whose /synced was dropped then never started. Here a /sync that has no answer after `retry`
seconds is sent again (the server answers the new one once everything before it is done,
so one answer of any of them will do), until `limit` seconds have gone.

The wait polls every `poll` seconds instead of waiting on a condition with a time-out: each
woken wait with a time-out leaves an item in sclang's scheduler queue until its time-out,
and a crowd starting at once would fill that queue.
*/
BreatherSync {
	classvar <retry = 1, <poll = 0.005;

	// True once the server has answered, false after `limit` seconds without an answer.
	*wait { |server, limit = 10|
		var ids = Set.new, answered = false, deadline = Main.elapsedTime + limit, id, resent, func;
		func = OSCFunc({ |msg| if(ids.includes(msg[1])) { answered = true } }, '/synced', server.addr);
		while { answered.not and: { Main.elapsedTime < deadline } } {
			id = UniqueID.next;
			ids.add(id);
			server.sendMsg(\sync, id);
			resent = Main.elapsedTime + retry;
			while { answered.not and: { Main.elapsedTime < resent.min(deadline) } } { poll.wait };
		};
		func.free;
		^answered
	}
}
