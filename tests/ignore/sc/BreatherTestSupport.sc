/*
Helpers for Breather's UnitTests: free ports, private servers that boot with a time
limit, characters that are waited for, and speech that is collected; and BreatherTest, the
base of the tests that make characters, whose tearDown frees what a test left behind (the
runner calls it also when a test throws). Lives under tests/, so installing Breather never
compiles it.
*/
BreatherTest : UnitTest {
	var made;

	// A ready character, kept for tearDown; nil (and a failure) when it did not start.
	character { |server, name, port, params|
		var b;
		if(server.isNil) { this.failed(thisMethod, "the server did not boot"); ^nil };
		b = BreatherTestSupport.character(server, name, port, params);
		this.assert(b.notNil, "the character % is ready".format(name));
		b !? { this.keep(b) };
		^b
	}

	keep { |b| b !? { made = made.add(b) }; ^b }

	tearDown {
		made.do { |b| if(b.freed.not) { b.free } };
		made = nil;
	}
}

BreatherTestSupport {
	*freeUdpPort {
		var python = "BREATHER_PYTHON".getenv ? "python3";
		var out = (python.shellQuote + "-c" + ("import socket; s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM); "
			"s.bind(('127.0.0.1', 0)); print(s.getsockname()[1])").shellQuote).unixCmdGetStdOut;
		var port = out.stripWhiteSpace.asInteger;
		if(port <= 0) { Error("BreatherTestSupport: no free port (% said %)".format(python, out.quote)).throw };
		^port
	}

	// A new private server on a free port; call from a Routine. `configure` gets its
	// ServerOptions before the boot. Returns nil when it did not boot.
	*bootPrivateServer { |name = \breatherTest, limit = 20, configure|
		var server = Server(name.asSymbol, NetAddr("127.0.0.1", this.freeUdpPort));
		var cond = CondVar.new, booted = false;
		server.options.numOutputBusChannels = 2;
		server.options.numInputBusChannels = 0;
		configure.value(server.options);
		server.waitForBoot({ booted = true; cond.signalAll }, limit / 0.1, { cond.signalAll });
		cond.waitFor(limit, { booted });
		if(booted) { server.sync };
		^if(booted) { server } { nil }
	}

	*quitServer { |server, limit = 10|
		var cond = CondVar.new, quit = false;
		if(server.isNil) { ^this };
		server.quit({ quit = true; cond.signalAll }, { cond.signalAll });
		cond.waitFor(limit, { quit or: { server.serverRunning.not } });
		server.remove;
	}

	// Wait until `b` is running or has failed, for at most `limit` seconds.
	*waitForStart { |b, limit = 40|
		var cond = CondVar.new;
		b.whenReady { cond.signalAll };
		cond.waitFor(limit, { b.ready or: { b.status == \failed } });
		^b
	}

	// A character that is ready, or nil after `limit` seconds.
	*character { |server, name, sidecarPort, params, limit = 40|
		var cond = CondVar.new, b = Breather(server, name, params, sidecarPort);
		b.whenReady { cond.signalAll };
		cond.waitFor(limit, { b.ready or: { b.status == \failed } });
		^if(b.ready) { b } { b.free; nil }
	}

	// Say a text and wait until the character is idle again; returns the states it went
	// through and the breath groups it spoke (as Events).
	*speak { |b, text, limit = 60|
		var cond = CondVar.new, states = List.new, groups = List.new, watcher;
		watcher = { |who, what, arg1|
			if(what == \state) { states.add(arg1); cond.signalAll };
			if(what == \group) { groups.add(arg1) };
		};
		b.addDependant(watcher);
		b.say(text);
		cond.waitFor(limit, { b.speaking.not and: { b.state == \idle } and: { states.notEmpty } });
		b.removeDependant(watcher);
		^(states: states.asArray, groups: groups.asArray, finished: b.speaking.not)
	}

	*joinGroups { |groups|
		^groups.inject("", { |text, g| text ++ g[\text] })
	}

	// Node and allocator counts, to compare before and after a character.
	*counts { |server|
		var cond = CondVar.new, status;
		var bus = Bus.audio(server, 1), busIndex = bus.index, buf = server.bufferAllocator.alloc(1);
		var func = OSCFunc({ |msg| status = msg; cond.signalAll }, '/status.reply', server.addr).oneShot;
		bus.free;
		server.bufferAllocator.free(buf);
		server.sendMsg('/status');
		cond.waitFor(5, { status.notNil });
		func.free;
		^(synths: status !? { status[3] }, groups: status !? { status[4] }, nextBus: busIndex, nextBuffer: buf)
	}
}
