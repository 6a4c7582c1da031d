/*
BreatherFrameClock, without a server: marks made on a simulated server clock give each frame
its time on the events' clock, through drift, the rounding to control blocks, and a late mark.
*/
TestBreatherFrameClock : UnitTest {
	// A server whose sample clock runs `ratio` times the events' clock, started at `start`:
	// the mark it answers for time `t` (run at the start of the block that holds it).
	mark { |clock, t, start, ratio, sampleRate = 48000, rate = 60|
		var sample = ((t - start) * sampleRate * ratio), block = (sample / 64).floor * 64;
		var spf = sampleRate / rate, count = (block / spf).floor + 1;
		clock.mark(t, count, block - ((count - 1) * spf) + 1);
	}

	// The true time of frame `count` on that server.
	truth { |count, start, ratio| ^start + ((count - 1) / 60 / ratio) }

	test_beforeAnyMarkFramesAreOneOverRateApart {
		var clock = BreatherFrameClock(60, 48000, 64, 100);
		this.assertFloatEquals(clock.timeOf(1), 100, "frame 1 at the start");
		this.assertFloatEquals(clock.timeOf(61), 101, "60 frames a second");
	}

	test_marksFollowADriftingSampleClock {
		var start = 1000, ratio = 1.002, clock = BreatherFrameClock(60, 48000, 64, start), worst = 0;
		// A mark about every half second, a random part of a block later each time.
		(0, 0.5 .. 600).do { |t, i|
			t = start + t + (i.odd.if(0.4, 0.9) * 64 / 48000);
			this.mark(clock, t, start, ratio);
			if(i > 20) { worst = max(worst, (clock.timeOf(36000) - this.truth(36000, start, ratio)).abs) };
		};
		"frame clock: measured % samples a second for 48096".format(clock.measuredSampleRate).postln;
		this.assertFloatEquals(clock.measuredSampleRate, 48000 * ratio, "it measures the server's sample rate", 1);
		this.assert((clock.timeOf(36000) - this.truth(36000, start, ratio)).abs < 0.0005,
			"frame 36000 (10 minutes) within half a millisecond of its time");
		this.assert((clock.timeOf(36001) - clock.timeOf(36000) - (1 / 60 / ratio)).abs < 1e-6, "frames a measured period apart");
	}

	test_aLateMarkIsLeftOut {
		var start = 0, clock = BreatherFrameClock(60, 48000, 64, start), before;
		(0, 0.5 .. 10).do { |t, i| this.mark(clock, t + (i * 0.00037), start, 1) };
		before = clock.timeOf(700);
		// The server ran this mark 40 ms after its time: it came late.
		clock.mark(10.5, 631 + 2, 500);
		this.assert((clock.timeOf(700) - before).abs < 0.0005, "one late mark moves no frame (% ms)".format((clock.timeOf(700) - before) * 1000));
	}

	test_aJumpOfTheServersClockIsFollowedAtTheSecondMark {
		var start = 0, clock = BreatherFrameClock(60, 48000, 64, start), jump = 0.05, truth;
		// The server's sample clock loses 50 ms at 10 s (a missed cycle): frames after it are later.
		(0, 0.5 .. 20).do { |t, i|
			var shifted = if(t >= 10) { start + jump } { start };
			this.mark(clock, t + (i * 0.00037), shifted, 1.0001);
			if(t == 10) { this.assert((clock.timeOf(900) - this.truth(900, start, 1.0001)).abs < 0.001, "one mark off the line moves nothing yet") };
		};
		truth = this.truth(1300, start + jump, 1.0001);
		this.assert((clock.timeOf(1300) - truth).abs < 0.001, "after the jump, frames follow the new line (% ms off)".format((clock.timeOf(1300) - truth) * 1000));
		this.assertEquals(clock.jumps, 1, "one jump");
		this.assertFloatEquals(clock.measuredSampleRate, 48004.8, "the slope kept across the jump", 2);
	}
}
