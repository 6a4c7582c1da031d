/*
BreatherSync: wait, from a Routine, until a server has done the asynchronous commands sent
to it before (/sync, answered by /synced), or has said what a buffer holds (/b_query,
answered by /b_info), without waiting forever for a lost answer.

`Server:sync` waits for its one /synced with no time-out. The answer is a UDP datagram, and
sclang's socket drops datagrams when they come faster than it reads them: a crowd's mirror
frames (60 a second per character) fill its receive buffer (the system's default, about 200
small datagrams) whenever the interpreter is busy for a few tens of milliseconds. A character
whose /synced was dropped then never started. Here a /sync that has no answer after `retry`
seconds is sent again (the server answers the new one once everything before it is done,
so one answer of any of them will do), until `limit` seconds have gone. A buffer's
/b_query is asked again in the same way (`info`), once the server has done what came before:
Buffer.read's own answer, lost, left a character waiting for its speech for good.

The wait polls every `poll` seconds instead of waiting on a condition with a time-out: each
woken wait with a time-out leaves an item in sclang's scheduler queue until its time-out,
and a crowd starting at once would fill that queue.
*/
BreatherSync {
	classvar <retry = 1, <poll = 0.005;

	// True once the server has answered, false after `limit` seconds without an answer.
	*wait { |server, limit = 10|
		var ids = Set.new, answered = false, func;
		func = OSCFunc({ |msg| if(ids.includes(msg[1])) { answered = true } }, '/synced', server.addr);
		this.prAsk(limit, {
			var id = UniqueID.next;
			ids.add(id);
			server.sendMsg(\sync, id);
		}, { answered });
		func.free;
		^answered
	}

	// True once the server has said what each of `buffers` (a Buffer or an Array of them, on
	// one server) holds, their numFrames and so on then set, after everything sent to it
	// before (a read, say) is done; false after `limit` seconds.
	*info { |buffers, limit = 10|
		var waiting = buffers.asArray.as(IdentitySet);
		if(waiting.isEmpty) { ^true };
		if(this.wait(buffers.asArray.first.server, limit).not) { ^false };
		this.prAsk(limit, { waiting.copy.do { |buf| buf.updateInfo({ waiting.remove(buf) }) } }, { waiting.isEmpty });
		^waiting.isEmpty
	}

	// `ask`, and again every `retry` seconds, until `done` or `limit` seconds have gone.
	*prAsk { |limit, ask, done|
		var deadline = Main.elapsedTime + limit, resent;
		while { done.value.not and: { Main.elapsedTime < deadline } } {
			ask.value;
			resent = Main.elapsedTime + retry;
			while { done.value.not and: { Main.elapsedTime < resent.min(deadline) } } { poll.wait };
		};
	}
}
