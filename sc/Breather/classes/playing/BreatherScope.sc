/*
BreatherScope: a scrolling view of one character's breathing, after Figure 4 of the paper.

Four lanes, lung, thorax, abdomen and neck, over the last `seconds` of the character's
frames, the newest on the right. Inspirations are shaded blue, speech (the expiration of a
breath group) orange and held breaths grey, from the state each frame carries, so the
shading lines up with the signals; each group's words are written above its speech, each
word placed by its share of the group's characters (the sidecar gives no word times).

It only draws: `addFrame` and `addGroup` store what they are given (from any thread; the
mirror calls from its OSC responder), and `refresh`, from AppClock, draws it. BreatherGui
feeds it; a user may feed one from a mirror's frames as well. Times are seconds since the
character started, as in the mirror's frames and the groups' events.
*/
BreatherScope {
	classvar <lanes = #[\lung, \thorax, \abdomen, \neck];
	classvar <shades;
	var <view, <>seconds = 10, frames, <groups, <draws = 0, <drawSeconds = 0;

	*initClass {
		Class.initClassTree(Color);
		// By state code (BreatherProtocol.stateNames): idle, inspiration, expiration, hold.
		shades = [nil, Color(0.35, 0.55, 1.0, 0.25), Color(1.0, 0.6, 0.2, 0.28), Color(0.5, 0.5, 0.5, 0.3)];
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

	clear { frames = List.new; groups = List.new }

	refresh { if(view.notNil and: { view.isClosed.not }) { view.refresh } }

	// Milliseconds per draw, on average.
	drawMilliseconds { ^if(draws == 0) { 0 } { drawSeconds / draws * 1000 } }

	remove { view !? { if(view.isClosed.not) { view.remove } }; view = nil }

	prDraw { |v|
		var started = Main.elapsedTime;
		var bounds = v.bounds, width = bounds.width, height = bounds.height;
		var wordsHeight = 34, axisHeight = 14, left = 58;
		var plotWidth = width - left - 4, laneHeight = (height - wordsHeight - axisHeight) / lanes.size;
		var end = this.latest, start, visible, x, font = Font.sansSerif(10), small = Font.sansSerif(9), charWidth = 6;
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
		groups.do { |g, n|
			var text = (g[\spoken] ? g[\text] ? "").asString, duration = g[\duration] ? 0, t0 = g[\time] ? start;
			var words = text.split($ ).reject(_.isEmpty), total = max(text.size, 1), offset = 0, ends;
			if((t0 + duration) >= start and: { t0 <= end }) {
				Pen.strokeColor = Color(1.0, 0.5, 0.1);
				Pen.line(x.(t0) @ 0, x.(t0) @ wordsHeight);
				Pen.stroke;
				// Each word at its share of the group's characters, on two rows by turns, and
				// pushed right of the word before it on its row where they would run together.
				ends = [-inf, -inf];
				words.do { |word, w|
					var at = text.find(word, offset: offset) ? offset, wx = x.(t0 + (at / total * duration)) + 2;
					var row = w % 2;
					offset = at + word.size;
					wx = max(wx, ends[row] + 4);
					ends[row] = wx + (word.size * charWidth);
					if(wx >= left and: { wx <= (left + plotWidth) }) {
						Pen.stringAtPoint(word, wx @ (2 + (row * 15)), font, Color.black);
					};
				};
			};
		};
		Pen.stringAtPoint("words", 4 @ 2, small, Color.gray(0.4));
		draws = draws + 1;
		drawSeconds = drawSeconds + (Main.elapsedTime - started);
	}
}
