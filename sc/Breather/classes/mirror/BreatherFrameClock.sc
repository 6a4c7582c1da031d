/*
BreatherFrameClock: when each frame of one mirror synth is on the server's output, on the
clock of the events (sclang's logical time, as the OSC time tags of the bundles that make the
server act).

The server counts samples, and its sample clock is not the system clock: JACK's dummy driver
runs measurably off it, a sound card a few parts in a million, and a driver that misses a
cycle under load jumps. So a frame's time is not counter / rate: it is measured. The mirror
sends the mirror synth a mark now and then (an n_set of its `mark` trigger, in a bundle
time-tagged T); the synth answers with the frame count and the samples since that frame's
tick at the first sample of the control block the mark ran in. The server runs a bundle in
the block that holds its time, at that block's start, so a mark's time lies on average half a
block after the block's start: the mark says that the fractional frame position
count + (since - 1 + blockSize / 2) / samplesPerFrame is at time T.

A least-squares line through the latest `window` marks, each frame count in, gives each
frame's time: it follows the server's sample clock however far it drifts from the system
clock, and the rounding to blocks averages out. A mark that lies off the line by more than
`tolerance` is held back: alone, it was run late (its bundle came after its time) and is left
out; followed by another that agrees with it, the server's clock jumped, and the line starts
again from those two, keeping its slope until its marks span `slopeSpan` seconds. Until the
first mark is answered, frame 1 is at the synth's start and frames are 1 / rate apart.

Frame counts are exact, being counted as floats to 2^24 (77 hours at 60 frames a second); the
samples since a tick are fewer than a frame's.
*/
BreatherFrameClock {
	// Marks in the line; how far one may lie off it (seconds); how long a stretch of marks
	// must be to say the slope (seconds); how many marks off the line in a row start it again.
	classvar <window = 24, <tolerance = 0.003, <slopeSpan = 0.3, <maxSuspects = 4;
	var <rate, <samplesPerFrame, <blockSize, <startTime, marks, suspects, offLine = 0, <slope, <intercept, <jumps = 0;

	// startTime: the logical time (latency included) at which the mirror synth starts on the server.
	*new { |rate, sampleRate, blockSize, startTime|
		^super.newCopyArgs(rate, sampleRate / rate, blockSize, startTime).init
	}

	init {
		marks = List.new;
		suspects = List.new;
		slope = rate.reciprocal;
		intercept = startTime - slope;  // frame 1 at the start
	}

	// A mark the server ran: sent for `time`, it found frame `count` ticked `since` samples
	// before (the synth's Sweep reads 1 at the tick itself).
	mark { |time, count, since|
		var point = [count + ((since - 1 + (blockSize / 2)) / samplesPerFrame), time];
		if(marks.notEmpty and: { (time - this.timeOf(point[0])).abs > tolerance }) {
			^this.prSuspect(point)
		};
		suspects.clear;
		offLine = 0;
		marks.add(point);
		if(marks.size > window) { marks.removeAt(0) };
		this.prFit;
	}

	// The time of frame `count` (the synth's own count, from 1).
	timeOf { |count| ^intercept + (slope * count) }

	marksUsed { ^marks.size }

	// Frames a second on the events' clock, and samples a second: what the server really runs at.
	measuredRate { ^slope.reciprocal }

	measuredSampleRate { ^samplesPerFrame / slope }

	// A mark off the line: left out if it stays alone; two in a row that agree start the line
	// again from them, and so does the last of maxSuspects in a row that do not.
	prSuspect { |point|
		var last = suspects.last;
		offLine = offLine + 1;
		if(last.notNil and: { ((point[1] - last[1]) - (slope * (point[0] - last[0]))).abs > tolerance }) {
			suspects.clear
		};
		suspects.add(point);
		if(suspects.size >= 2 or: { offLine >= maxSuspects }) {
			jumps = jumps + 1;
			marks = suspects.copy;
			suspects.clear;
			offLine = 0;
			this.prFit;
		};
	}

	prFit {
		var used = marks.copy, line;
		line = this.prLine(used);
		// Leave out the mark furthest off the line while one is off by more than the tolerance.
		while { used.size > 3 and: { line[2] > tolerance } } {
			used.removeAt(line[3]);
			line = this.prLine(used);
		};
		slope = line[0];
		intercept = line[1];
	}

	// [slope, intercept, largest residual, its index] of a least-squares line through
	// `points`; through marks too close together to say the slope, a line of the slope so far.
	prLine { |points|
		var mx, my, sxx = 0, sxy = 0, b, a, worst = 0, worstIndex = 0, span;
		span = points.maxValue { |p| p[0] } - points.minValue { |p| p[0] };
		mx = points.sum { |p| p[0] } / points.size;
		my = points.sum { |p| p[1] } / points.size;
		points.do { |p| sxx = sxx + (p[0] - mx).squared; sxy = sxy + ((p[0] - mx) * (p[1] - my)) };
		b = if(span >= (rate * slopeSpan)) { sxy / sxx } { slope };
		a = my - (b * mx);
		points.do { |p, i| var r = (p[1] - (a + (b * p[0]))).abs; if(r > worst) { worst = r; worstIndex = i } };
		^[b, a, worst, worstIndex]
	}
}
