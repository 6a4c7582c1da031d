/*
BreatherGui: the control window of one character (`b.gui`; `Breather.gui` opens them all).

On the left, the abstract parameters of BreathParams as sliders with their ControlSpecs and
units, quiet breathing below them, then the low-level parameters: each shows its value and
whether Equation 1 derives it or it is pinned; its button pins it at the value shown, or
unpins it, and moving its slider pins it there. Above them the state, the status and a
preset menu: the built-in presets (BreathParams.presets) and your own (BreatherUserPresets),
with a field and a button to save the parameters as a preset of your own.

On the right, a text field with Say, Skip, Interrupt (now, at the end of the word, at the
end of the group), Clear and Stop; the group being spoken and the queue; and a
BreatherScope, the live scrolling view of lung, thorax, abdomen and neck. The state shown is
the scope's, the newest frame's. The window resizes: the playing side takes the room.
Skip, Interrupt and Clear are called only where the character has them (`respondsTo`), and
are greyed out where it does not.

It works on the character's public API alone: `set`, `params` (pin, unpin, lowLevel),
`preset`, `params_`, `say`, `stop`, `state`, `status` and the ledger's `entries`, and it
listens as a dependant of the character (\state, \group, \status), of its params (\params)
and of its mirror (\frame). Those notifications only store what they bring; a SkipJack on
AppClock (which Cmd-. does not stop), `rate` times a second, brings the views up to date and
redraws the scope. Closing the window (or `close`, or freeing the character) removes the
three dependants and stops the SkipJack; the character goes on playing.
*/
BreatherGui {
	// Open windows, by character.
	classvar <all;
	// Redraws a second.
	classvar <>defaultRate = 15;
	var <character, <window, <scope, <sliders, <lowSliders, <pinButtons;
	var <stateView, <statusView, <countsView, <presetMenu, <presetField, <saveButton;
	var <textView, <sayButton, <skipButton, <interruptButton, <interruptMenu, <clearButton, <stopButton;
	var <nowView, <queueView, <messageView, <>rate;
	var watcher, frameWatcher, paramsWatcher, watchedParams, watchedMirror, refresher;
	var font, paramsDirty = true, lastState, lastStatus, lastQueue, lastGroup, <ticks = 0, <openSeconds, openedAt;

	*initClass { all = IdentityDictionary.new }

	// The character's window: brought to the front when it is open already.
	*new { |character, bounds|
		var open;
		if(character.isKindOf(Breather).not) {
			Error("BreatherGui: give a Breather, not %".format(character.asCompileString)).throw
		};
		if(character.freed) { Error("BreatherGui: % has been freed".format(character.name)).throw };
		open = all[character];
		if(open.notNil and: { open.isOpen }) { open.front; ^open };
		^super.new.init(character, bounds)
	}

	// A window for every character, in the order of their names.
	*showAll {
		^Breather.all.values.asArray.reject(_.freed).sort { |a, b| a.name <= b.name }.collect { |b| this.new(b) }
	}

	*closeAll { all.values.asArray.do(_.close) }

	isOpen { ^window.notNil and: { window.isClosed.not } }

	front { if(this.isOpen) { window.front } }

	// Bring the views up to date now (from AppClock), without waiting for the next tick.
	refresh { this.prTick }

	// Redraws a second since the window opened.
	drawRate { ^if(openedAt.isNil) { 0 } { scope.draws / max(Main.elapsedTime - openedAt, 1e-3) } }

	// Qt closes a window a moment later: the dependants and the refresh go at once.
	close {
		this.prCleanUp;
		if(this.isOpen) { window.close };
	}

	init { |argCharacter, bounds|
		var started = Main.elapsedTime;
		character = argCharacter;
		rate = defaultRate;
		font = Font.sansSerif(10);
		sliders = IdentityDictionary.new;
		lowSliders = IdentityDictionary.new;
		pinButtons = IdentityDictionary.new;
		bounds = bounds ?? { Rect(80, 80, 1000, 600) };
		window = Window("Breather: %".format(character.name), bounds);
		window.view.background = Color.gray(0.93);
		this.prMakeParameterViews(window.view, Rect(0, 0, 470, bounds.height));
		this.prMakePlayingViews(window.view, Rect(470, 0, bounds.width - 470, bounds.height));
		window.onClose = { this.prCleanUp };
		all[character] = this;
		this.prWatch;
		this.prTick;
		window.front;
		refresher = SkipJack({ this.prTry { this.prTick } }, { rate.reciprocal }, name: "BreatherGui %".format(character.name));
		openedAt = Main.elapsedTime;
		openSeconds = openedAt - started;
	}

	// --- what the views do -------------------------------------------------------------------

	say { |text|
		text = text ? textView.string;
		this.prTry { character.say(text) };
	}

	skip { if(character.respondsTo(\skip)) { this.prTry { character.skip } } }

	interrupt { |when|
		when = when ?? { [\now, \word, \group][interruptMenu.value] };
		if(character.respondsTo(\interrupt)) { this.prTry { character.interrupt(when) } };
	}

	clear { if(character.respondsTo(\clear)) { this.prTry { character.clear } } }

	stop { this.prTry { character.stop } }

	// A built-in preset (a Symbol in BreathParams.presets) or one of your own (BreatherUserPresets).
	loadPreset { |name|
		name = name.asSymbol;
		this.prTry {
			if(BreathParams.presets[name].notNil) { character.preset(name) } {
				character.params = BreatherUserPresets.load(name)
			};
			this.prMessage("preset %".format(name));
		};
	}

	savePreset { |name|
		name = name ? presetField.string.stripWhiteSpace;
		this.prTry {
			var path = BreatherUserPresets.save(name, character.params);
			this.prMessage("saved %".format(path));
			this.prFillPresetMenu;
		};
	}

	// --- private -----------------------------------------------------------------------------

	// The parameters keep their width and run down the window's height (`resize` 4); the playing
	// side takes the rest: its text, lines and list as wide as it is, its scope all that is left.
	prMakeParameterViews { |parent, rect|
		var view = CompositeView(parent, rect).resize_(4), flow, width = rect.width - 16;
		view.addFlowLayout(8 @ 8, 4 @ 3);
		flow = view.decorator;
		StaticText(view, 150 @ 22).string_(character.name.asString).font_(Font.sansSerif(16, true));
		stateView = StaticText(view, 110 @ 22).align_(\center).font_(Font.sansSerif(12, true));
		statusView = StaticText(view, 90 @ 22).align_(\center).font_(font);
		countsView = StaticText(view, 90 @ 22).font_(Font.sansSerif(9)).stringColor_(Color.gray(0.3));
		flow.nextLine;
		presetMenu = PopUpMenu(view, 190 @ 22).font_(font).action_({ |menu|
			if(menu.value > 0) { this.loadPreset(menu.item.asString.replace("mine: ", "")) };
		});
		this.prFillPresetMenu;
		presetField = TextField(view, 150 @ 22).font_(font).string_("my-preset");
		saveButton = Button(view, 100 @ 22).font_(font).states_([["Save preset"]]).action_({ this.savePreset });
		flow.nextLine;
		this.prHeading(view, "Abstract parameters (Equation 1's inputs)", width);
		(BreathParams.abstractKeys ++ [nil] ++ BreathParams.extraKeys).do { |key|
			if(key.isNil) { this.prHeading(view, "Quiet breathing", width) } {
				sliders[key] = EZSlider(view, width @ 20, key.asString, this.prSpec(key),
					{ |ez| this.prTry { character.set(key, ez.value) } },
					character.params[key], false, 160, 52, 80).font_(font);
			};
		};
		this.prHeading(view, "Low-level parameters: derived by Equation 1, or pinned (click)", width);
		BreathParams.lowLevelKeys.do { |key|
			pinButtons[key] = Button(view, 56 @ 20).states_([
				["Eq. 1", Color.black, Color.gray(0.85)],
				["pinned", Color.white, Color(0.85, 0.45, 0.1)]
			]).action_({ |button| this.prPin(key, button.value == 1) }).font_(font);
			lowSliders[key] = EZSlider(view, (width - 60) @ 20, key.asString, this.prSpec(key),
				{ |ez| this.prTry { character.params.pin(key, ez.value) } },
				character.params[key], false, 130, 52, 80).font_(font);
		};
	}

	prMakePlayingViews { |parent, rect|
		var view = CompositeView(parent, rect).resize_(5), flow, width = rect.width - 16;
		var buttonWidth = (width - 20) / 6;
		view.addFlowLayout(8 @ 8, 4 @ 4);
		flow = view.decorator;
		textView = TextView(view, width @ 58).resize_(2)
			.string_("Hello there. I was wondering_ whether you could help me. I seem to have lost my way.");
		textView.font = Font.sansSerif(12);
		flow.nextLine;
		sayButton = Button(view, buttonWidth @ 24).font_(font).states_([["Say"]]).action_({ this.say });
		skipButton = Button(view, buttonWidth @ 24).font_(font).states_([["Skip"]]).action_({ this.skip })
			.enabled_(character.respondsTo(\skip));
		interruptButton = Button(view, buttonWidth @ 24).font_(font).states_([["Interrupt"]]).action_({ this.interrupt })
			.enabled_(character.respondsTo(\interrupt));
		interruptMenu = PopUpMenu(view, buttonWidth @ 24).font_(font).items_(["now", "at word", "at group"])
			.enabled_(character.respondsTo(\interrupt));
		clearButton = Button(view, buttonWidth @ 24).font_(font).states_([["Clear"]]).action_({ this.clear })
			.enabled_(character.respondsTo(\clear));
		stopButton = Button(view, buttonWidth @ 24).font_(font).states_([["Stop", Color.white, Color(0.7, 0.15, 0.1)]])
			.action_({ this.stop });
		flow.nextLine;
		nowView = StaticText(view, width @ 20).resize_(2).string_("speaking: —").font_(Font.sansSerif(11));
		flow.nextLine;
		queueView = ListView(view, width @ 62).resize_(2).font_(Font.sansSerif(10)).selectionMode_(\none);
		flow.nextLine;
		messageView = StaticText(view, width @ 18).resize_(2).font_(Font.sansSerif(10)).stringColor_(Color.gray(0.3));
		flow.nextLine;
		scope = BreatherScope(view, width @ (rect.height - flow.top - 8));
		scope.view.resize = 5;
	}

	prHeading { |view, string, width|
		view.decorator.nextLine;
		StaticText(view, width @ 18).string_(string).font_(Font.sansSerif(11, true));
		view.decorator.nextLine;
	}

	// The spec, with the unit in it for the slider to show.
	prSpec { |key| ^BreathParams.specs[key].copy.units_(BreathParams.units[key] ? "") }

	prFillPresetMenu {
		var mine = [];
		try { mine = BreatherUserPresets.names } { |error| this.prMessage(error.errorString) };
		presetMenu.items = ["preset…"] ++ BreathParams.presets.keys.asArray.sort.collect(_.asString)
			++ mine.collect { |name| "mine: %".format(name) };
		presetMenu.value = 0;
	}

	prPin { |key, pin|
		this.prTry {
			if(pin) { character.params.pin(key, character.params.lowLevel[key]) } { character.params.unpin(key) }
		};
	}

	prTry { |func|
		try(func) { |error|
			this.prMessage(error.errorString.replace("ERROR: ", ""));
			error.errorString.postln;
		};
	}

	prMessage { |string| if(this.isOpen) { messageView.string = string } }

	prWatch {
		watcher = { |who, what, arg1|
			case
			{ what == \group } { scope.addGroup(arg1); lastGroup = arg1 }
			{ what == \status and: { arg1 == \freed } } { AppClock.sched(0, { this.close; nil }) };
		};
		frameWatcher = { |who, what, counter, time, values| if(what == \frame) { scope.addFrame(time, values) } };
		paramsWatcher = { |who, what| if(what == \params) { paramsDirty = true } };
		character.addDependant(watcher);
		this.prWatchParams;
		watchedMirror = character.mirror;
		watchedMirror.addDependant(frameWatcher);
	}

	// The character may be given another BreathParams (a preset): follow it.
	prWatchParams {
		watchedParams !? { watchedParams.removeDependant(paramsWatcher) };
		watchedParams = character.params;
		watchedParams.addDependant(paramsWatcher);
		paramsDirty = true;
	}

	prCleanUp {
		refresher !? { refresher.stop };
		refresher = nil;
		character.removeDependant(watcher);
		watchedParams !? { watchedParams.removeDependant(paramsWatcher) };
		watchedMirror !? { watchedMirror.removeDependant(frameWatcher) };
		watchedParams = nil;
		watchedMirror = nil;
		if(all[character] === this) { all.removeAt(character) };
	}

	prTick {
		var state, status, queue;
		if(this.isOpen.not) { ^this };
		ticks = ticks + 1;
		if(character.params !== watchedParams) { this.prWatchParams };
		if(paramsDirty) { paramsDirty = false; this.prShowParams };
		// The newest frame's state, not the character's: the language runs ahead of the server by
		// its latency, and the label shows what the scope beside it does.
		state = scope.latestState ? character.state;
		if(state != lastState) {
			lastState = state;
			stateView.string = state.asString;
			stateView.background = BreatherScope.shades.clipAt(BreatherProtocol.stateCode(state)) ?? { Color.gray(0.85) };
		};
		status = character.status;
		if(status != lastStatus) {
			lastStatus = status;
			statusView.string = status.asString;
			statusView.stringColor = if(status == \running) { Color(0, 0.45, 0) } { Color(0.7, 0.1, 0.1) };
		};
		countsView.string = "groups %  holds %".format(character.groupsSpoken, character.holds);
		lastGroup !? { |g|
			nowView.string = "last group: %".format((g[\spoken] ? g[\text]).asString.stripWhiteSpace.quote);
			lastGroup = nil;
		};
		queue = this.prQueue;
		if(queue != lastQueue) {
			lastQueue = queue;
			queueView.items = if(queue.isEmpty) { ["(the queue is empty)"] } { queue };
		};
		scope.refresh;
	}

	// What is left to say of each text: the one being spoken first.
	prQueue {
		^character.ledger.entries.collect { |entry|
			var rest = entry[\string].copyRange(entry[\offset], entry[\size] - 1);
			if(rest.size > 90) { rest.keep(90) ++ "…" } { rest }
		}
	}

	prShowParams {
		var params = character.params, low = params.lowLevel;
		sliders.keysValuesDo { |key, ez| ez.value = params[key] };
		lowSliders.keysValuesDo { |key, ez|
			var pinned = params.isPinned(key);
			ez.value = low[key];
			pinButtons[key].value = pinned.binaryValue;
			ez.numberView.background = if(pinned) { Color(1, 0.9, 0.8) } { Color.white };
		};
	}
}
