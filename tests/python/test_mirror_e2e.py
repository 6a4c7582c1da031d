"""End to end: a real character (sclang, scsynth on JACK, the sidecar) mirrors to this process.

The take (conftest's `mirrored`) is about forty seconds of speech. Here the breather format:
the handshake, the frames, and how frames and events line up in time, read from the
bundles' time tags by this independent receiver. Needs a JACK server: ``make test`` runs
pytest inside tests/harness/with-jack.sh.
"""

from __future__ import annotations

import re
from itertools import pairwise

import pytest
from mirror_sync import drift, frames_of, tag, tag_steps, transitions
from sclang import MIRROR_TEXT

from breather.protocol import DEFAULT_FRAME_RATE, MIRROR_VALUES, State

pytestmark = [pytest.mark.realtime, pytest.mark.sclang, pytest.mark.tts]

RATE = DEFAULT_FRAME_RATE


def clock_jumps(output: str) -> int:
    """How often the mirror's frame clock saw the server's sample clock jump (tests/e2e/mirror.scd)."""
    found = re.search(r"E2E CLOCK .* jumps (\d+)", output)
    assert found, output[-2000:]
    return int(found.group(1))
PERIOD = 1 / RATE
BLOCK = 64 / 48000


def test_the_handshake_gives_the_schema(mirrored):
    assert mirrored.handshake is not None
    name, rate, bus, count, *names = mirrored.handshake
    assert name == "e2e" and rate == RATE and count == len(MIRROR_VALUES) and bus >= 0
    assert names == list(MIRROR_VALUES)


def test_frames_come_at_the_frame_rate_with_no_gaps(mirrored):
    frames = frames_of(mirrored.of("breather"))
    assert len(frames) > RATE * 30
    counters = [f.params[0] for f in frames]
    assert counters == list(range(counters[0], counters[0] + len(counters))), "frame counters are contiguous"
    span = max(f.arrived for f in frames) - min(f.arrived for f in frames)
    assert abs((len(frames) - 1) / span - RATE) < 3, "frames arrive at 60 per second of wall time"


def test_frames_are_bundles_tagged_a_frame_apart(mirrored):
    frames = frames_of(mirrored.of("breather"))
    assert all(f.tag is not None for f in frames), "every frame comes in a time-tagged bundle"
    steps = tag_steps(frames)
    off = [step for step in steps if abs(step - PERIOD) >= 0.002]
    jumps = clock_jumps(mirrored.output)
    print(f"frame tag steps: {min(steps) * 1000:.3f} .. {max(steps) * 1000:.3f} ms (1/rate {PERIOD * 1000:.3f} ms); "
          f"the server's clock jumped {jumps} times")
    # Where the server's own clock jumped (a missed audio cycle on a loaded machine), the tags follow it.
    assert len(off) <= jumps, f"frame tags 1/rate apart, within 2 ms: {[round(s * 1000, 3) for s in off]}"
    # The time field is the tag less the latency, on the events' clock (float32: to about 10 µs here).
    offsets = [tag(f) - f.params[1] for f in frames]
    assert max(offsets) - min(offsets) < 1e-3, "time is the tag less a constant"


def test_the_first_frame_of_each_state_carries_its_events_tag(mirrored):
    found, missed = transitions(mirrored.of("breather"))
    assert not missed, f"state events with no change in the frames: {missed}"
    assert len(found) >= 8
    offsets = [t.offset for t in found]
    print(f"first frame of a state less its event, tags: {min(offsets) * 1000:+.2f} .. {max(offsets) * 1000:+.2f} ms "
          f"over {len(found)} changes")
    assert all(abs(t.offset) < PERIOD for t in found), "within one frame period of the event's tag"
    # The event falls between the last frame of the old state and the first of the new, to a
    # block (where the server ran it in its block) and a millisecond (how well the marks time frames).
    assert all(t.last_tag - BLOCK - 1e-3 <= t.event_tag <= t.first_tag + BLOCK + 1e-3 for t in found)
    assert all(abs(t.first_time - t.event_time) < PERIOD for t in found), "and so do the time fields"


def test_frames_and_events_do_not_drift_apart(mirrored):
    found, _ = transitions(mirrored.of("breather"))
    slope, error = drift(found)
    span = found[-1].event_tag - found[0].event_tag
    print(f"drift of frames against events: {slope * 1e6:+.1f} ± {error * 1e6:.1f} µs/s over {span:.0f} s")
    # A drift of 0.1% would be 40 ms over this run: far outside the frame period of every offset.
    assert abs(slope) < 1e-4 + 3 * error, "no drift between frame tags and event tags"


def test_lung_rises_while_breathing_in_and_falls_while_speaking(mirrored):
    """Each frame carries the state the server was in, so values and states share one clock."""
    received = mirrored.of("breather")
    frames = [f.params for f in frames_of(received)]  # counter, time, lung, ..., state
    states = [r.params for r in received if r.address == "/breather/e2e/state"]
    groups = [r.params for r in received if r.address == "/breather/e2e/group"]
    names = [s[0] for s in states]
    assert names[:2] == ["inspiration", "expiration"] and names[-1] == "idle", names
    assert len(groups) >= 2
    spoken = "".join(g[3] + " " for g in groups).split()
    assert spoken == MIRROR_TEXT.replace("_", " ").split(), "subtitles carry every word once"
    # Runs of frames in one state: lung rises through each inspiration, falls through each expiration.
    runs, start = [], 0
    for i in range(1, len(frames) + 1):
        if i == len(frames) or frames[i][8] != frames[start][8]:
            runs.append((int(frames[start][8]), [f[2] for f in frames[start:i]]))
            start = i
    inspirations = [lung for state, lung in runs if state == State.INSPIRATION]
    expirations = [lung for state, lung in runs if state == State.EXPIRATION]
    assert len(inspirations) == len(groups) and len(expirations) == len(groups), [s for s, _ in runs]
    for lung in inspirations:
        assert lung[-1] > lung[0] and all(b >= a - 1e-6 for a, b in pairwise(lung)), "lung rises breathing in"
    for lung in expirations:
        assert lung[-1] < lung[0] and all(b <= a + 1e-6 for a, b in pairwise(lung)), "lung falls speaking"


def test_events_arrive_ahead_of_their_tags_and_frames_about_at_theirs(mirrored):
    """What a client must buffer (MIRROR.md): measured here, printed, bounded loosely."""
    received = mirrored.of("breather")
    events = [tag(r) - r.arrived for r in received if r.address.endswith(("/state", "/group"))]
    frames = [tag(f) - f.arrived for f in frames_of(received)]
    print(f"events arrive {min(events) * 1000:.0f} .. {max(events) * 1000:.0f} ms ahead of their tags; "
          f"frames {min(frames) * 1000:+.0f} .. {max(frames) * 1000:+.0f} ms (+: ahead)")
    assert min(events) > 0.05, "events come ahead of their time, by about the latency"
    assert max(frames) < 0.2 and min(frames) > -0.1, "frames come about when they are due"
