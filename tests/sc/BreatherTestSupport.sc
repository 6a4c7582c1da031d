/*
Helpers for Breather's UnitTests: free ports and private servers that boot with a time
limit. Lives under tests/, so installing Breather never compiles it.
*/
BreatherTestSupport {
	*freeUdpPort {
		var python = "BREATHER_PYTHON".getenv ? "python3";
		var out = (python.shellQuote + "-c" + ("import socket; s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM); "
			"s.bind(('127.0.0.1', 0)); print(s.getsockname()[1])").shellQuote).unixCmdGetStdOut;
		var port = out.stripWhiteSpace.asInteger;
		if(port <= 0) { Error("BreatherTestSupport: no free port (% said %)".format(python, out.quote)).throw };
		^port
	}

	// A new private server on a free port; call from a Routine. Returns nil when it did not boot.
	*bootPrivateServer { |name = \breatherTest, limit = 20|
		var server = Server(name.asSymbol, NetAddr("127.0.0.1", this.freeUdpPort));
		var cond = CondVar.new, booted = false;
		server.options.numOutputBusChannels = 2;
		server.options.numInputBusChannels = 0;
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
}
