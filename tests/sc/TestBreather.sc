/*
Tests of the Breather class that need a running server: each test boots a private
server on a free port and quits it.
*/
TestBreather : UnitTest {
	var server;

	setUp {
		server = BreatherTestSupport.bootPrivateServer(\breatherTestBreather);
	}

	tearDown {
		BreatherTestSupport.quitServer(server);
	}

	test_privateServerBoots {
		var cond = CondVar.new, reply;
		this.assert(server.notNil and: { server.serverRunning }, "a private scsynth boots on JACK");
		if(server.isNil) { ^this };
		OSCFunc({ |msg| reply = msg; cond.signalAll }, '/status.reply', server.addr).oneShot;
		server.sendMsg('/status');
		cond.waitFor(5, { reply.notNil });
		this.assert(reply.notNil, "the server answers /status");
		this.assertEquals(server.sampleRate, 48000.0, "the server runs at JACK's rate");
	}

	test_newHoldsServerAndName {
		var b = Breather(server, \ada);
		this.assertEquals(b.server, server, "the Breather keeps its server");
		this.assertEquals(b.name, \ada, "the Breather keeps its name");
		this.assertEquals(b.oscPrefix, "/breather/ada", "the name makes the OSC namespace");
	}

	test_badNamesAreRefused {
		this.assertException({ Breather(server, "two words") }, Error, "a name with a space is refused");
		this.assertException({ Breather(server, "") }, Error, "an empty name is refused");
		this.assertException({ Breather(server, 42) }, Error, "a number is no name");
		this.assertException({ Breather(42, \ada) }, Error, "a number is no server");
	}
}
