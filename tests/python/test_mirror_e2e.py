"""End to end: a real character (sclang, scsynth on JACK, the sidecar) mirrors to this process.

Needs a JACK server: ``make test`` runs pytest inside tests/harness/with-jack.sh.
"""

from __future__ import annotations

from itertools import pairwise

import pytest
from sclang import run_mirrored

from breather.protocol import State

TEXT = ("The lighthouse keeper woke before dawn, as he always did. He climbed the narrow stairs_ "
        "and wiped the lenses. Then he made a pot of coffee and sat by the window.")


@pytest.fixture(scope="module")
def mirrored():
    """Run the character once; collect every message it mirrors, with arrival times."""
    received, handshake, output = run_mirrored(TEXT)
    assert "E2E DONE" in output, output[-3000:]
    return received, handshake, output


def frames_of(received):
    return [(arrived, p) for arrived, address, p in received if address.endswith("/frame")]


def test_the_handshake_gives_the_schema(mirrored):
    _, handshake, _ = mirrored
    assert handshake is not None
    name, rate, bus, count, *names = handshake
    assert name == "e2e" and rate == 60 and count == 7 and bus >= 0
    assert names == ["lung", "thorax", "abdomen", "neck", "nostril", "mouth", "state"]


def test_frames_come_at_the_frame_rate_with_no_gaps(mirrored):
    received, _, _ = mirrored
    frames = frames_of(received)
    assert len(frames) > 60 * 10
    counters = [p[0] for _, p in frames]
    assert counters == list(range(counters[0], counters[0] + len(counters))), "frame counters are contiguous"
    times = [p[1] for _, p in frames]
    # Times travel as float32 (sclang's OSC floats): exact to well under a sample here.
    assert all(abs((b - a) - 1 / 60) < 1e-4 for a, b in pairwise(times)), "frame times are 1/60 s apart"
    assert all(abs(t - (c - counters[0]) / 60 - times[0]) < 1e-3
               for c, t in zip(counters, times, strict=True)), "time = counter / rate"
    span = frames[-1][0] - frames[0][0]
    assert abs((len(frames) - 1) / span - 60) < 3, "frames arrive at 60 per second of wall time"


def test_lung_rises_while_breathing_in_and_falls_while_speaking(mirrored):
    """Each frame carries the state the server was in, so values and states share one clock."""
    received, _, _ = mirrored
    frames = [p for _, p in frames_of(received)]  # counter, time, lung, ..., state
    states = [p for _, address, p in received if address == "/breather/e2e/state"]
    groups = [p for _, address, p in received if address == "/breather/e2e/group"]
    names = [s[0] for s in states]
    assert names[:2] == ["inspiration", "expiration"] and names[-1] == "idle", names
    assert len(groups) >= 2
    spoken = "".join(g[3] + " " for g in groups).split()
    assert spoken == TEXT.replace("_", " ").split(), "subtitles carry every word once"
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
    # The group events' times and the frames' times: how far apart (on JACK's dummy driver,
    # the sample clock loses time when the machine is loaded).
    first_expiration = next(f[1] for f in frames if f[8] == State.EXPIRATION)
    print(f"event vs frame clock at the first expiration: {groups[0][4] - first_expiration:+.3f} s")
