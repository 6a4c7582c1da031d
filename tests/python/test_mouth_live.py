"""The mouth live: the visemes a real-time character mirrors, against each group's mouth track.

The shared live take (conftest's ``mirrored``: sclang, scsynth on JACK, the sidecar with the
default voice) speaks MIRROR_TEXT; for each group, sclang prints when its speech starts (on
the clock of the frames' own ``time``), where in its files the speech starts, and its mouth
track (the character's history has them: ``E2E MOUTH`` lines). Each frame must show a shape
the track holds within one frame period of the frame's time: live, the mouth is within the
frame period of the audio.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
import soundfile
from mirror_sync import frames_of

from breather.protocol import DEFAULT_FRAME_RATE, MIRROR_FRAME, MOUTH_RATE, VISEMES

pytestmark = [pytest.mark.realtime, pytest.mark.sclang, pytest.mark.tts]

FIELDS = [name for name, _ in MIRROR_FRAME]
PERIOD = 1 / DEFAULT_FRAME_RATE


def test_live_frames_show_their_groups_mouth_within_a_frame(mirrored):
    received = mirrored.of("breather")
    frames = frames_of(received)
    groups = {r.params[4]: r.params[5] for r in received if r.address.endswith("/group")}  # time -> duration
    mouths = [(float(t), float(at), path) for t, at, path in re.findall(r"^E2E MOUTH (\S+) (\S+) (.*)$",
                                                                        mirrored.output, flags=re.MULTILINE)]
    assert groups and len(mouths) == len(groups), "a mouth track a group"
    time_at, viseme_at = FIELDS.index("time"), FIELDS.index("viseme")
    compared = within = 0
    shapes: set[int] = set()
    for start, speech_start, path in mouths:
        duration = min(groups.items(), key=lambda item: abs(item[0] - start))[1]
        track, rate = soundfile.read(path, dtype="float32", always_2d=True)
        assert rate == MOUTH_RATE
        for f in frames:
            t = f.params[time_at] - start  # seconds into the group's speech
            if not 0 <= t < duration:
                continue
            k = (t + speech_start) * MOUTH_RATE
            near = track[max(0, int(k - PERIOD * MOUTH_RATE)):int(k + PERIOD * MOUTH_RATE) + 1, 0]
            shown = round(f.params[viseme_at])
            compared += 1
            within += int(shown in np.rint(near).astype(int))
            shapes.add(shown)
    assert compared > 200, "the frames cover the speech"
    assert within / compared >= 0.98, f"{compared - within} of {compared} frames off their track by over a frame"
    assert {VISEMES.index("PP"), VISEMES.index("aa")} <= shapes, "the mouth closes and opens"
