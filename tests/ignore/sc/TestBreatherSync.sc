/*
BreatherSync against a stand-in server that drops the first answer, and one that never
answers; and the protocol Breather.prepareOptions picks for a crowd. The stand-in is sclang's
own port: its /sync and /b_query responders drop or answer, and its answers come from the
address the stand-in Server has, as a real server's would.
*/
TestBreatherSync : UnitTest {
	var responders;

	tearDown { responders.do(_.free); responders = nil }

	// A Server whose address is sclang's own port; `answer` gets each /sync's id and its
	// count, `query` (if given) each /b_query's buffer number and its count.
	standIn { |answer, query|
		var server = Server(\breatherSyncStandIn, NetAddr("127.0.0.1", NetAddr.langPort)), syncs = 0, queries = 0;
		responders = [
			OSCFunc({ |msg| syncs = syncs + 1; answer.value(server, msg[1], syncs) }, '/sync', server.addr),
			OSCFunc({ |msg| queries = queries + 1; query.value(server, msg[1], queries) }, '/b_query', server.addr)
		];
		^server
	}

	test_aLostBufferInfoIsAskedForAgain {
		var asked = 0, buf, told, server = this.standIn({ |s, id| s.addr.sendMsg('/synced', id) }, { |s, bufnum, count|
			asked = count;
			if(count > 1) { s.addr.sendMsg('/b_info', bufnum, 4800, 1, 48000.0) }
		});
		buf = Buffer(server, nil, nil, 0);
		told = BreatherSync.info(buf, 5);
		this.assert(told, "the second /b_query was answered");
		this.assertEquals(asked, 2, "the first, whose answer was lost, was asked again once");
		this.assertEquals(buf.numFrames, 4800, "and the buffer knows what it holds");
	}

	test_aBufferThatIsNeverToldOfGivesUp {
		var buf, told, started = Main.elapsedTime;
		var server = this.standIn({ |s, id| s.addr.sendMsg('/synced', id) });
		buf = Buffer(server, nil, nil, 1);
		told = BreatherSync.info(buf, 1.5);
		this.assert(told.not, "no /b_info: false");
		this.assert(Main.elapsedTime - started < 2, "after the limit");
	}

	test_aLostAnswerIsAskedForAgain {
		var seen = 0, started = Main.elapsedTime, answered, took;
		var server = this.standIn({ |s, id, count| seen = count; if(count > 1) { s.addr.sendMsg('/synced', id) } });
		answered = BreatherSync.wait(server, 5);
		took = Main.elapsedTime - started;
		this.assert(answered, "the second /sync was answered");
		this.assertEquals(seen, 2, "the first, whose answer was lost, was sent again once");
		this.assert(took >= BreatherSync.retry and: { took < (BreatherSync.retry + 0.5) },
			"after % s without an answer (took % s)".format(BreatherSync.retry, took.round(0.001)));
	}

	test_anAnswerToAnyOfTheSyncsWillDo {
		var ids = List.new, answered;
		// The answer to the first comes only after the second was sent.
		var server = this.standIn({ |s, id, count| ids.add(id); if(count == 2) { s.addr.sendMsg('/synced', ids[0]) } });
		answered = BreatherSync.wait(server, 5);
		this.assert(answered, "the late answer to the first /sync ends the wait");
		this.assertEquals(ids.size, 2, "two were sent");
	}

	test_aSilentServerIsGivenUpOn {
		var started = Main.elapsedTime, answered, took, server = this.standIn({ });
		answered = BreatherSync.wait(server, 2.5);
		took = Main.elapsedTime - started;
		this.assert(answered.not, "no answer: false");
		this.assert(took >= 2.5 and: { took < 3 }, "after the limit (% s)".format(took.round(0.001)));
	}

	test_aSyncAnswerForSomebodyElseDoesNotCount {
		var answered, server = this.standIn({ |s, id| s.addr.sendMsg('/synced', id + 1000000) });
		answered = BreatherSync.wait(server, 1.5);
		this.assert(answered.not, "an answer to another id is not ours");
	}

	test_aCrowdTalksToItsServerOverTCP {
		var udp = Breather.prepareOptions(ServerOptions.new, BreatherRig.udpCharacters);
		var tcp = Breather.prepareOptions(ServerOptions.new, BreatherRig.udpCharacters + 1);
		this.assertEquals(udp.protocol, \udp, "% characters: UDP, as SuperCollider's default".format(BreatherRig.udpCharacters));
		this.assertEquals(tcp.protocol, \tcp, "one more: TCP, which drops nothing");
	}
}
