/*
Breather.render from sclang: an offline take through NRT, with the real sidecar.
*/
TestBreatherRender : UnitTest {

	test_renderWritesATakeFromSclang {
		var port = BreatherTestSupport.freeUdpPort, dir = Platform.defaultTempDir +/+ "breather-test-render-%".format(port);
		var text = "Rendered offline, this line breathes where a person would. It has no server to play on_ "
			"and it needs no sound card at all. Every breath is planned as in real time.";
		var cond = CondVar.new, paths, why, done = false, breaths;
		File.mkdir(dir);
		Breather.render(text, dir +/+ "line", nil, { |p, w| paths = p; why = w; done = true; cond.signalAll }, port);
		cond.waitFor(120, { done });
		this.assert(done, "the render finished");
		this.assert(paths.notNil, "and worked (%)".format(why));
		if(paths.isNil) { ^this };
		paths.do { |p| this.assert(File.exists(p), "% exists".format(p)) };
		breaths = File.readAllString(dir +/+ "line-breaths.json").parseJSON;
		this.assert(breaths.size >= 2, "several breath groups (%)".format(breaths.size));
		this.assertEquals(breaths.collect { |b| b["text"] }.join, text, "the groups tile the text");
		breaths.do { |b|
			this.assertEquals(b["speech_start"].asFloat, b["inspiration_end"].asFloat, "speech starts as the inspiration ends");
		};
		this.assertException({ Breather.render(42, dir +/+ "x") }, Error, "a text is a String");
		this.assertException({ Breather.render("words", "") }, Error, "a path is needed");
		this.assertException({ Breather.render("words", dir +/+ "x", [\noSuchParameter, 1]) }, Error, "params are checked");
		BreatherSidecar.forPort(port).free;
		("rm -rf" + dir.shellQuote).unixCmd(postOutput: false);
	}
}
