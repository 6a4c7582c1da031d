/*
A character on supernova (a private server on JACK) with the real sidecar: its group sits
in the server's ParGroup (BreatherParallel), it speaks a text whole, and freeing the last
character frees the ParGroup.
*/
TestBreatherSupernova : BreatherTest {
	classvar server, port, program;

	*setUpClass {
		program = Server.program;
		Server.supernova;
		server = BreatherTestSupport.bootPrivateServer(\breatherTestSupernova);
		Server.program = program;  // the other tests' servers are scsynth
		port = BreatherTestSupport.freeUdpPort;
	}

	*tearDownClass {
		BreatherSidecar.forPort(port).free;
		BreatherTestSupport.quitServer(server);
	}

	// The parent of node `id`, as the server says (/n_query).
	parentOnServer { |id|
		var cond = CondVar.new, parent, func;
		func = OSCFunc({ |msg| if(msg[1] == id) { parent = msg[2]; cond.signalAll } }, '/n_info', server.addr);
		server.sendMsg(\n_query, id);
		cond.waitFor(5, { parent.notNil });
		func.free;
		^parent
	}

	test_aCharacterPlaysOnSupernovaInTheParGroup {
		var a = this.character(server, \nova, port), b = this.character(server, \nova2, port), result, parallel;
		var text = "On supernova the characters breathe side by side, each in its own group.";
		if([a, b].any(_.isNil)) { ^this };
		parallel = a.rig.parallel;
		this.assertEquals(parallel.program, "supernova", "the server says it is supernova");
		this.assert(parallel.parGroup.isKindOf(ParGroup), "the characters' groups go into a ParGroup");
		this.assert(b.rig.parallel === parallel, "one for both");
		this.assertEquals(this.parentOnServer(a.rig.group.nodeID), parallel.parGroup.nodeID, "the server holds it there");
		result = BreatherTestSupport.speak(a, text);
		this.assert(result[\finished], "it finished speaking");
		this.assertEquals(BreatherTestSupport.joinGroups(result[\groups]), text, "every word once");
		this.assertEquals(a.holds, 0, "without a hold");
		[a, b].do(_.free);
		this.assert(parallel.parGroup.isNil, "the last one out frees the ParGroup");
	}
}
