/*
BreatherScope: a scrolling view of one character's breathing, after Figure 4 of the paper.

Four lanes, lung, thorax, abdomen and neck, over the last `seconds` of the character's
frames, the newest on the right. Inspirations are shaded orange, speech (the expiration of a
breath group) blue and held breaths grey, as in a take's plot (NAME.png), from the state each
frame carries, so the shading lines up with the signals; each group's words are written above
its speech, each word placed by its share of the group's characters (the sidecar gives no
word times), on two rows, never over another word (a group's first words are pushed right of
the group before's last), and only where they fit whole (`wordPlaces`).

It only draws: `addFrame` and `addGroup` store what they are given (from any thread; the
mirror calls from its OSC responder), and `refresh`, from AppClock, draws it. BreatherGui
feeds it; a user may feed one from a mirror's frames as well. Times are seconds since the
character started, as in the mirror's frames and the groups' events.
*/
BreatherScope {
	classvar <lanes = #[\lung, \thorax, \abdomen, \neck];
	classvar <shades;
	classvar <wordGap = 4;  // pixels between two words on a row
	classvar <>staleSeconds = 0.5;  // frames come 60 times a second: this long without one, none come
	var <view, <>seconds = 10, frames, <groups, <draws = 0, <drawSeconds = 0, lastFrameAt = -inf;

	*initClass {
		Class.initClassTree(Color);
		// By state code (BreatherProtocol.stateNames): idle, inspiration, expiration, hold. The
		// inspiration's and the speech's are the plot's (matplotlib's tab:orange and tab:blue,
		// breather.offline.plot; held together by test_protocol_sc), less transparent on a small view.
		shades = [nil, Color(1.0, 0.498, 0.055, 0.3), Color(0.122, 0.467, 0.706, 0.22), Color(0.5, 0.5, 0.5, 0.3)];
	}

	*new { |parent, bounds| ^super.new.init(parent, bounds) }

	init { |parent, bounds|
		frames = List.new;
		groups = List.new;
		view = UserView(parent, bounds).background_(Color.white);
		view.drawFunc = { |v| this.prDraw(v) };
	}

	// A frame: its time and the mirror's values (lung, thorax, abdomen, neck, nostril, mouth, state).
	addFrame { |time, values|
		frames.add([time, values[0], values[1], values[2], values[3], values[6]]);
		lastFrameAt = Main.elapsedTime;
		// Drop old frames in bulk, not one by one: keep twice `seconds` at 60 frames a second.
		if(frames.size > (seconds * 180)) { frames = frames.copyRange(frames.size - (seconds * 120).asInteger, frames.size - 1).as(List) };
		if(frames.size > 4 and: { time < frames[frames.size - 2][0] }) {
			// The frame counter started again (a rebuilt character): the old frames go.
			frames = List[frames.last];
		};
	}

	// A breath group's event, as the character announces it (\group).
	addGroup { |event|
		groups.add(event);
		if(groups.size > 64) { groups.removeAt(0) };
	}

	frameCount { ^frames.size }

	latest { ^if(frames.isEmpty) { nil } { frames.last[0] } }

	// The state of the newest frame (a Symbol), what the server is doing now; nil before any
	// frame, or when none has come for `staleSeconds` (the character stopped, its server gone).
	latestState {
		^if(frames.isEmpty or: { (Main.elapsedTime - lastFrameAt) > staleSeconds }) { nil } {
			BreatherProtocol.stateName(frames.last[5])
		}
	}

	clear { frames = List.new; groups = List.new }

	refresh { if(view.notNil and: { view.isClosed.not }) { view.refresh } }

	// Milliseconds per draw, on average.
	drawMilliseconds { ^if(draws == 0) { 0 } { drawSeconds / draws * 1000 } }

	remove { view !? { if(view.isClosed.not) { view.remove } }; view = nil }

	// Where the groups' words between `start` and `end` seconds go on a view whose plot runs from
	// `left` to `right` pixels: [word, x, row] each. Each word at its share of its group's
	// characters, on two rows by turns, pushed right of the word before it on its row (of its
	// group or the one before) where they would run together, and left out where it would not
	// fit whole before `right`.
	wordPlaces { |start, end, left, right, font|
		var x = { |time| left + ((time - start) / (end - start) * (right - left)) };
		var ends = [-inf, -inf], places = List.new;
		groups.do { |g|
			var text = (g[\spoken] ? g[\text] ? "").asString, duration = g[\duration] ? 0, t0 = g[\time] ? start;
			var words = text.split($ ).reject(_.isEmpty), total = max(text.size, 1), offset = 0;
			if((t0 + duration) >= start and: { t0 <= end }) {
				words.do { |word, w|
					var at = text.find(word, offset: offset) ? offset, wx = x.(t0 + (at / total * duration)) + 2;
					var row = w % 2, width = word.bounds(font).width;
					offset = at + word.size;
					wx = max(wx, ends[row] + wordGap);
					if(wx >= left and: { (wx + width) <= right }) {
						places.add([word, wx, row]);
						ends[row] = wx + width;
					};
				};
			};
		};
		^places.asArray
	}

	prDraw { |v|
		var started = Main.elapsedTime;
		var bounds = v.bounds, width = bounds.width, height = bounds.height;
		var wordsHeight = 34, axisHeight = 14, left = 58;
		var plotWidth = width - left - 4, laneHeight = (height - wordsHeight - axisHeight) / lanes.size;
		var end = this.latest, start, visible, x, font = Font.sansSerif(10), small = Font.sansSerif(9);
		if(end.isNil) {
			Pen.stringAtPoint("no frames yet", (left + 8) @ (height / 2), font, Color.gray);
			^this
		};
		start = end - seconds;
		x = { |time| left + ((time - start) / seconds * plotWidth) };
		visible = frames.select { |f| f[0] >= start };
		// Shading: runs of one state.
		if(visible.notEmpty) {
			var runStart = visible[0][0], code = visible[0][5].round.asInteger;
			var shade = { |from, to, c|
				shades.clipAt(c) !? { |color|
					Pen.fillColor = color;
					Pen.fillRect(Rect(x.(from), wordsHeight, x.(to) - x.(from), height - wordsHeight - axisHeight));
				}
			};
			visible.do { |f|
				var c = f[5].round.asInteger;
				if(c != code) { shade.(runStart, f[0], code); runStart = f[0]; code = c };
			};
			shade.(runStart, end, code);
		};
		// Time grid, one line a second.
		Pen.strokeColor = Color.gray(0.85);
		Pen.width = 1;
		(start.ceil.asInteger .. end.floor.asInteger).do { |t|
			Pen.line(x.(t) @ wordsHeight, x.(t) @ (height - axisHeight));
			Pen.stroke;
			Pen.stringAtPoint("%s".format(t), (x.(t) - 6) @ (height - axisHeight + 1), small, Color.gray(0.4));
		};
		// The lanes.
		lanes.do { |lane, i|
			var top = wordsHeight + (i * laneHeight), column = i + 1;
			var low = visible.minValue { |f| f[column] } ? 0, high = visible.maxValue { |f| f[column] } ? 1;
			var span = max(high - low, if(lane == \neck) { 1 } { 0.1 }), mid = (high + low) / 2, y, lo, hi;
			lo = mid - (span * 0.55);
			hi = mid + (span * 0.55);
			y = { |value| top + laneHeight - ((value - lo) / (hi - lo) * laneHeight) };
			Pen.strokeColor = Color.gray(0.75);
			Pen.line(left @ (top + laneHeight), (left + plotWidth) @ (top + laneHeight));
			Pen.stroke;
			Pen.stringAtPoint(lane.asString, 4 @ (top + 2), font, Color.black);
			// The highest and lowest values shown.
			Pen.stringAtPoint(high.round(0.01).asString, 4 @ (top + 14), small, Color.gray(0.4));
			Pen.stringAtPoint(low.round(0.01).asString, 4 @ (top + laneHeight - 12), small, Color.gray(0.4));
			if(visible.size > 1) {
				Pen.strokeColor = [Color(0.1, 0.2, 0.7), Color(0.0, 0.5, 0.3), Color(0.6, 0.3, 0.0), Color(0.5, 0.0, 0.5)][i];
				Pen.width = 1.5;
				Pen.moveTo(x.(visible[0][0]) @ y.(visible[0][column]));
				visible.do { |f| Pen.lineTo(x.(f[0]) @ y.(f[column])) };
				Pen.stroke;
			};
		};
		// Each group's words, above its speech.
		groups.do { |g|
			var t0 = g[\time] ? start;
			if((t0 + (g[\duration] ? 0)) >= start and: { t0 <= end }) {
				Pen.strokeColor = shades[2].copy.alpha_(1);
				Pen.line(x.(t0) @ 0, x.(t0) @ wordsHeight);
				Pen.stroke;
			};
		};
		this.wordPlaces(start, end, left, left + plotWidth, font).do { |place|
			Pen.stringAtPoint(place[0], place[1] @ (2 + (place[2] * 15)), font, Color.black);
		};
		Pen.stringAtPoint("words", 4 @ 2, small, Color.gray(0.4));
		draws = draws + 1;
		drawSeconds = drawSeconds + (Main.elapsedTime - started);
	}
}
