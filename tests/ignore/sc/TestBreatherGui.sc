/*
The control window (BreatherGui) on a live character, headless (QT_QPA_PLATFORM=offscreen):
it opens, its sliders and pin buttons change the parameters, Say speaks, presets save and
load as data, and closing it leaves no dependant behind while the character plays on.
BreatherUserPresets is tested without a server.
*/
TestBreatherGui : BreatherTest {
	classvar server, port;
	var presetDir, savedDir;

	*setUpClass {
		server = BreatherTestSupport.bootPrivateServer(\breatherTestGui);
		port = BreatherTestSupport.freeUdpPort;
	}

	*tearDownClass {
		BreatherGui.closeAll;
		BreatherSidecar.forPort(port).free;
		BreatherTestSupport.quitServer(server);
	}

	setUp {
		savedDir = BreatherUserPresets.dir;
		presetDir = PathName.tmp +/+ "breather-presets-%-%".format(thisProcess.pid, 1000000.rand);
		BreatherUserPresets.dir = presetDir;
	}

	tearDown {
		BreatherGui.closeAll;
		BreatherUserPresets.dir = savedDir;
		File.deleteAll(presetDir);
		super.tearDown;
	}

	character { |name = \gui, params| ^super.character(server, name, port, params) }

	// Wait (in the test's Routine) until `test` holds, at most `limit` seconds; whether it does.
	waitUntil { |limit, test|
		var deadline = Main.elapsedTime + limit;
		while { test.value.not and: { Main.elapsedTime < deadline } } { 0.01.wait };
		^test.value
	}

	// The dependants the window adds: of the character, its params and its mirror.
	dependantCounts { |b| ^[b.dependants.size, b.params.dependants.size, b.mirror.dependants.size] }

	test_windowOpens {
		var b = this.character, g, opened;
		if(b.isNil) { ^this };
		g = b.gui;
		this.assert(g.isKindOf(BreatherGui) and: { g.isOpen }, "b.gui opens a window");
		this.assert(g.window.name.contains(b.name.asString), "named after the character: %".format(g.window.name));
		"BreatherGui: the window opened in % ms".format((g.openSeconds * 1000).round(0.1)).postln;
		this.assert(b.gui === g, "b.gui again brings the same window forward");
		opened = Breather.gui;
		this.assert(opened.includes(g), "Breather.gui shows every character's window");
		this.assertEquals(opened.size, Breather.all.values.reject(_.freed).size, "one window per character");
		this.assertEquals(g.sliders.keys.asArray.sort, (BreathParams.abstractKeys ++ BreathParams.extraKeys).sort,
			"a slider for each abstract parameter");
		this.assertEquals(g.lowSliders.keys.asArray.sort, BreathParams.lowLevelKeys.copy.sort,
			"and for each low-level one");
		this.assertEquals(g.sliders[\capacityLung].controlSpec.units, "%", "the sliders show their units");
		this.assertEquals(g.skipButton.enabled, b.respondsTo(\skip), "Skip is there when the character can skip");
		this.assertEquals(g.interruptButton.enabled, b.respondsTo(\interrupt), "Interrupt, when it can interrupt");
		this.assertEquals(g.clearButton.enabled, b.respondsTo(\clear), "Clear, when it can clear");
		g.close;
		this.assert(g.isOpen.not, "close closes it");
		this.assert(b.ready, "the character plays on");
	}

	test_aSliderChangesTheParameter {
		var b = this.character, g;
		if(b.isNil) { ^this };
		g = b.gui;
		g.sliders[\capacityLung].valueAction = 90;
		this.assertFloatEquals(b.params[\capacityLung], 90, "the capacityLung slider sets capacityLung");
		this.assertFloatEquals(b.lowLevel[\lengthInspiration], 0.9, "and Equation 1 follows");
		g.sliders[\speakingLoudness].valueAction = 2;
		this.assertFloatEquals(b.params[\speakingLoudness], 2, "an exponential slider too");
		b.set(\mouthVsNose, 0.7);
		g.refresh;
		this.assertFloatEquals(g.sliders[\mouthVsNose].value, 0.7, "a change from code moves the slider");
		this.assertFloatEquals(g.lowSliders[\amplitudeSoundNose].value, 0.7 * 0.5, "and the derived values below it");
		this.assertEquals(g.pinButtons[\amplitudeSoundNose].value, 0, "shown as derived by Equation 1");
	}

	test_pinningShowsUpInLowLevel {
		var b = this.character, g;
		if(b.isNil) { ^this };
		g = b.gui;
		g.pinButtons[\lengthInspiration].valueAction = 1;
		this.assert(b.params.isPinned(\lengthInspiration), "the button pins lengthInspiration");
		this.assertFloatEquals(b.lowLevel[\lengthInspiration], 0.6, "at the value it had");
		g.sliders[\capacityLung].valueAction = 120;
		this.assertFloatEquals(b.lowLevel[\lengthInspiration], 0.6, "Equation 1 no longer moves it");
		g.lowSliders[\lengthInspiration].valueAction = 1.5;
		this.assertFloatEquals(b.lowLevel[\lengthInspiration], 1.5, "its slider sets the pinned value");
		g.lowSliders[\volumeThorax].valueAction = 0.2;
		this.assert(b.params.isPinned(\volumeThorax), "moving a derived slider pins it");
		this.assertFloatEquals(b.lowLevel[\volumeThorax], 0.2, "there");
		g.refresh;
		this.assertEquals(g.pinButtons[\volumeThorax].value, 1, "and its button shows it pinned");
		g.pinButtons[\lengthInspiration].valueAction = 0;
		this.assert(b.params.isPinned(\lengthInspiration).not, "the button unpins it");
		this.assertFloatEquals(b.lowLevel[\lengthInspiration], 1.2, "and Equation 1 derives it again");
		b.params.unpin(\volumeThorax);
		g.refresh;
		this.assertEquals(g.pinButtons[\volumeThorax].value, 0, "an unpin from code shows in the window");
	}

	test_saySpeaks {
		var b = this.character(\sayer), g, cond = CondVar.new, states = List.new, groups = List.new, watcher, started;
		var text = "Hello there, my friend. I was wondering_ whether you could help me find the station.";
		if(b.isNil) { ^this };
		g = b.gui;
		watcher = { |who, what, arg1|
			if(what == \state) { states.add(arg1); cond.signalAll };
			if(what == \group) { groups.add(arg1) };
		};
		b.addDependant(watcher);
		g.textView.string = text;
		started = Main.elapsedTime;
		g.sayButton.doAction;
		cond.waitFor(60, { b.speaking.not and: { b.state == \idle } and: { states.notEmpty } });
		b.removeDependant(watcher);
		this.assertEquals(states.asArray, ([\inspiration, \expiration] ! groups.size).flat ++ [\idle],
			"Say: in and out for each group, then idle: %".format(states));
		this.assert(groups.size >= 2, "the text took more than one breath (%)".format(groups.size));
		this.assertEquals(BreatherTestSupport.joinGroups(groups), text, "all of the text, once");
		g.refresh;
		this.assertEquals(g.scope.groups.size, groups.size, "the scope has each group's words");
		this.assert(g.scope.frameCount > 100, "and the mirror's frames (%)".format(g.scope.frameCount));
		this.assert(g.scope.draws > 10, "it drew them (% times)".format(g.scope.draws));
		"BreatherGui: % draws in % s, % a second (rate %), % ms a draw".format(g.scope.draws,
			(Main.elapsedTime - started).round(0.1), g.drawRate.round(0.1), g.rate, g.scope.drawMilliseconds.round(0.01)).postln;
		this.assert(g.nowView.string.contains("station"), "the last group is shown: %".format(g.nowView.string));
	}

	test_theStateShownIsTheServersNotTheLanguages {
		var b = this.character(\stateShown), g, frameAt, labelAt, changedAt, frames, poll;
		if(b.isNil) { ^this };
		g = b.gui;
		frames = { |who, what, counter, time, values|
			if(what == \frame and: { frameAt.isNil } and: { values[6].round == 1 }) { frameAt = Main.elapsedTime }
		};
		b.mirror.addDependant(frames);
		b.addDependant({ |who, what, state| if(what == \state and: { state == \inspiration } and: { changedAt.isNil }) {
			changedAt = Main.elapsedTime } });
		poll = Routine { loop {
			if(labelAt.isNil and: { g.stateView.string == "inspiration" }) { labelAt = Main.elapsedTime };
			0.005.wait
		} }.play(AppClock);
		b.say("Hello there, my friend.");
		this.waitUntil(20) { labelAt.notNil and: { frameAt.notNil } };
		poll.stop;
		b.mirror.removeDependant(frames);
		this.assert(changedAt.notNil and: { frameAt.notNil } and: { labelAt.notNil }, "the breath was seen");
		if(labelAt.notNil and: { frameAt.notNil }) {
			"BreatherGui: the language's state changed % ms before the server's frames; the label % ms after them"
				.format(((frameAt - changedAt) * 1000).round(1), ((labelAt - frameAt) * 1000).round(1)).postln;
			this.assert(labelAt >= (frameAt - 0.01), "the label changes with the frames, not the language's state ahead of them");
			this.assert((labelAt - frameAt) < ((2 / g.rate) + 0.05), "and within a redraw or two of them");
		};
	}

	test_theWindowReflowsWhenResized {
		// Smaller, not larger: the headless screen (Qt's offscreen platform) is no larger than the window.
		var b = this.character(\reflowing), g, scope, slider, text, grown = -200 @ -100;
		if(b.isNil) { ^this };
		g = b.gui;
		0.5.wait;  // shown and laid out: Qt resizes the views from their geometry then
		scope = g.scope.view.bounds;
		text = g.textView.bounds;
		slider = g.sliders[\capacityLung].view.bounds;
		g.window.bounds = g.window.bounds.resizeBy(grown.x, grown.y);
		this.waitUntil(5) { g.scope.view.bounds.width != scope.width };
		this.assertEquals(g.scope.view.bounds.width - scope.width, grown.x, "the scope takes the width it is given");
		this.assertEquals(g.scope.view.bounds.height - scope.height, grown.y, "and the height");
		this.assertEquals(g.textView.bounds.width - text.width, grown.x, "the text field as wide as the side");
		this.assertEquals(g.sliders[\capacityLung].view.bounds.width, slider.width, "the parameters keep their width");
	}

	test_theScopesWordsNeverOverprintAndFitWhole {
		var window = Window("words", Rect(0, 0, 400, 200)), scope = BreatherScope(window, Rect(0, 0, 400, 200));
		var font = Font.sansSerif(10), places, right = 390;
		// Two groups back to back, each saying more than fits in its time: the second group's first
		// words run into the first group's last ones, and the last words run past the right edge.
		scope.addGroup((time: 0, duration: 1, spoken: "alpha beta gamma delta epsilon zeta"));
		scope.addGroup((time: 1, duration: 1, spoken: "eta theta iota kappa lambda mu"));
		scope.addGroup((time: 2.8, duration: 1, spoken: "nu xi omicron pi rho sigma"));
		places = scope.wordPlaces(0, 3, 50, right, font);
		this.assert(places.size > 6, "most words are shown (% of 18)".format(places.size));
		this.assert(places.any { |p| p[0] == "eta" }, "the second group's first word is shown");
		[0, 1].do { |row|
			var mine = places.select { |p| p[2] == row }.sort { |a, b| a[1] <= b[1] };
			mine.doAdjacentPairs { |a, b|
				this.assert((a[1] + a[0].bounds(font).width) <= b[1], "'%' and '%' do not overprint".format(a[0], b[0]));
			};
		};
		places.do { |p|
			this.assert((p[1] + p[0].bounds(font).width) <= right, "'%' fits before the right edge".format(p[0]));
		};
		window.close;
	}

	test_theScopesShadesAreThePlotsColours {
		// The plot's (breather.offline.plot): inspirations matplotlib's tab:orange, speech tab:blue.
		var inspiration = BreatherScope.shades[BreatherProtocol.stateCode(\inspiration)];
		var speech = BreatherScope.shades[BreatherProtocol.stateCode(\expiration)];
		this.assert(inspiration.red > inspiration.blue, "inspiration orange: %".format(inspiration));
		this.assert(speech.blue > speech.red, "speech blue: %".format(speech));
	}

	test_theQueueIsShown {
		var b = this.character(\queuer), g;
		if(b.isNil) { ^this };
		g = b.gui;
		g.say("The first line is spoken now.");
		g.say("The second line waits its turn.");
		g.refresh;
		this.assertEquals(g.queueView.items.size, 2, "two texts in the queue: %".format(g.queueView.items));
		this.assert(g.queueView.items[1].contains("second"), "the second waits");
		g.stop;
		g.refresh;
		this.assertEquals(g.queueView.items, ["(the queue is empty)"], "Stop empties it");
	}

	// The SkipJacks refreshing a window of `b`.
	refreshers { |b| ^SkipJack.all.select { |j| j.name == "BreatherGui %".format(b.name) } }

	test_closingLeavesNothingBehind {
		var b = this.character(\closer), g, before, firstParams, ticks, result;
		if(b.isNil) { ^this };
		before = this.dependantCounts(b);
		g = b.gui;
		this.assertEquals(this.dependantCounts(b), before + 1, "the window listens to the character, its params and its mirror");
		this.assert(this.refreshers(b).size == 1, "an open window refreshes by a SkipJack, which goes on after Cmd-.");
		firstParams = b.params;
		g.loadPreset(\calm);
		g.refresh;
		this.assert(b.params !== firstParams, "a preset gives the character other params");
		this.assertFloatEquals(g.sliders[\capacityLung].value, 110, "the window follows them");
		this.assertEquals(firstParams.dependants.size, 0, "and no longer listens to the old ones");
		before = [before[0], b.params.dependants.size - 1, before[2]];
		g.window.close;  // as the close box does
		0.5.wait;
		this.assert(g.isOpen.not, "the window closed");
		this.assertEquals(this.dependantCounts(b), before, "no dependant of the character, params or mirror is left");
		this.assert(BreatherGui.all[b].isNil, "the window is out of the registry");
		this.assert(this.refreshers(b).isEmpty, "and its SkipJack stopped");
		ticks = g.ticks;
		0.3.wait;
		this.assertEquals(g.ticks, ticks, "its Routine stopped");
		this.assert(b.ready, "the character plays on");
		result = BreatherTestSupport.speak(b, "I am still here.");
		this.assert(result[\finished] and: { result[\groups].size == 1 }, "and speaks");
		g = b.gui;
		this.assert(g.isOpen, "a new window opens after the old one closed");
		b.free;
		0.3.wait;
		this.assert(g.isOpen.not, "freeing the character closes its window");
		this.assert(BreatherGui.all[b].isNil, "and forgets it");
	}

	test_presetMenuSavesAndLoadsYourOwn {
		var b = this.character(\presets), g, index;
		if(b.isNil) { ^this };
		g = b.gui;
		b.set(\capacityLung, 150, \mouthVsNose, 0.9, \lengthInspiration, 1.3);
		g.presetField.string = "deep-slow";
		g.saveButton.doAction;
		this.assert(File.exists(presetDir +/+ "deep-slow.preset"), "Save writes a file in the user folder");
		index = g.presetMenu.items.indexOfEqual("mine: deep-slow");
		this.assert(index.notNil, "the menu lists it: %".format(g.presetMenu.items));
		g.presetMenu.valueAction = g.presetMenu.items.indexOfEqual("anxious");
		this.assertFloatEquals(b.params[\capacityLung], 35, "a built-in preset from the menu");
		this.assert(b.params.isPinned(\lengthInspiration).not, "with none of the old pins");
		g.presetMenu.valueAction = index;
		this.assertFloatEquals(b.params[\capacityLung], 150, "your own preset from the menu");
		this.assertFloatEquals(b.params[\mouthVsNose], 0.9, "all of it");
		this.assert(b.params.isPinned(\lengthInspiration), "pins included");
		this.assertFloatEquals(b.lowLevel[\lengthInspiration], 1.3, "at their values");
		g.presetField.string = "../escape";
		g.saveButton.doAction;
		this.assert(File.exists(presetDir.dirname +/+ "escape.preset").not, "a bad name writes nothing");
		this.assert(g.messageView.string.contains("letters"), "and says why: %".format(g.messageView.string));
	}

	test_presetsAreDataNotCode {
		var path, params, before;
		params = BreathParams(\capacityLung, 77, \prosodyRate, 1.3).pin(\lengthInspiration, 1.1);
		path = BreatherUserPresets.save(\mine, params);
		this.assertEquals(path, presetDir +/+ "mine.preset", "a file per preset");
		this.assert(File.readAllString(path).contains("capacityLung 77"), "written as name value lines");
		this.assertEquals(BreatherUserPresets.names, [\mine], "listed by name");
		params = BreatherUserPresets.load(\mine);
		this.assertFloatEquals(params[\capacityLung], 77, "read back");
		this.assertFloatEquals(params[\prosodyRate], 1.3, "every value");
		this.assert(params.isPinned(\lengthInspiration), "a low-level value is pinned");
		this.assertFloatEquals(params.lowLevel[\lengthInspiration], 1.1, "at its value");
		topEnvironment[\breatherPresetRan] = nil;
		[
			"capacityLung 50\ntopEnvironment.put('breatherPresetRan', true)",
			"capacityLung { topEnvironment.put('breatherPresetRan', true) }.value",
			"capacityLung 1+1",
			"capacityLung 0x10",
			"unknownThing 3",
			"capacityLung 900",
			"capacityLung nan"
		].do { |text|
			File.use(presetDir +/+ "bad.preset", "w", { |f| f.write(text) });
			this.assertException({ BreatherUserPresets.load(\bad) }, Error, "refused: %".format(text.quote));
		};
		this.assert(topEnvironment[\breatherPresetRan].isNil, "nothing in a preset file is run");
		File.use(presetDir +/+ "ok.preset", "w", { |f| f.write("# a comment\n\n  capacityLung   44  \r\nmouthVsNose .5\nspeakingLoudness 1e0\n") });
		params = BreatherUserPresets.load(\ok);
		this.assertFloatEquals(params[\capacityLung], 44, "comments, blank lines and spaces are allowed");
		this.assertFloatEquals(params[\mouthVsNose], 0.5, "numbers as people write them");
		this.assertException({ BreatherUserPresets.save("a/b", params) }, Error, "a name with a slash is refused");
		this.assertException({ BreatherUserPresets.load(\missing) }, Error, "a missing preset is an Error");
	}
}
