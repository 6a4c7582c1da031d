"""The mouth in a whole take: the visemes and the jaw in NAME-frames.csv, end to end.

A real render (sclang, the sidecar with its TTS, scsynth in NRT) of a text full of /p b m/,
spoken by espeak-ng (whose phoneme times are its own events); then each group's phones are
asked of the same sidecar code (`breather measure`, the same render) and placed in the take
by the group's speech start. The take's frames must show what the group's mouth track holds
at each frame's time (offline the track plays from the group's first speech sample, in the
same control block: exact to the track's millisecond), the lips closed at the middle of the
/p b m/ and each vowel's shape at its middle. With the neural voice, whose noise changes the
durations from seed to seed, the jaw must follow the take's speech.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
import soundfile
from commands import breather

from breather.protocol import DEFAULT_FRAME_RATE, MOUTH_RATE, NEURAL_VOICE, VISEMES
from breather.sidecar.visemes import VOWELS, visemes_of

pytestmark = [pytest.mark.sclang, pytest.mark.tts]

TEXT = ("Peter picked a bunch of maple buds, and my mother baked them in a pie. "
        "Bob made a map of the bay, and Pam put it up by the lamp.")
ESPEAK = "en-us"
CLOSED_JAW = 0.15  # the bar: PP, or a jaw under this, is a closed mouth
PP = VISEMES.index("PP")
# Frames whose time is this near a change of the track's shape are not compared: the frame's
# time and the track's step may fall on either side of it.
NEAR_CHANGE = 2.0 / MOUTH_RATE
PAUSE_SETTLES = 0.15  # s after the speech's state ends that its last shape may still show


def render(out: Path, voice: str) -> tuple[list[dict[str, str]], list[dict], Path]:
    (out / "line.txt").write_text(TEXT)
    result = breather("render", str(out / "line.txt"), "--out", str(out), "--voice", voice, "--no-plot", "--quiet")
    assert result.returncode == 0, result.stderr
    with open(out / "line-frames.csv", newline="") as f:
        frames = list(csv.DictReader(f))
    return frames, json.loads((out / "line-breaths.json").read_text()), out / "line.wav"


def measured(text: str, voice: str) -> dict:
    result = breather("measure", "--voice", voice, text)
    assert result.returncode == 0, result.stderr
    found: dict = json.loads(result.stdout)
    return found


def frame_at(frames: list[dict[str, str]], t: float, rate: float) -> dict[str, str]:
    return frames[min(len(frames) - 1, round(t * rate))]


@pytest.fixture(scope="module")
def espeak_take(tmp_path_factory: pytest.TempPathFactory) -> tuple[list[dict[str, str]], list[tuple[dict, dict]]]:
    frames, groups, _ = render(tmp_path_factory.mktemp("espeak"), ESPEAK)
    return frames, [(g, measured(g["text"], ESPEAK)) for g in groups if g["status"] == "ok"]


def test_the_frames_show_the_mouth_track_at_their_times(espeak_take):
    frames, groups = espeak_take
    compared = same = 0
    for group, m in groups:
        track, track_rate = soundfile.read(m["mouth"], dtype="float32", always_2d=True)
        assert track_rate == MOUTH_RATE and track.shape[1] == 4
        changes = np.flatnonzero(np.diff(track[:, 0])) + 1
        for row in frames:
            t = float(row["time"]) - group["speech_start"] + m["speech_start"]  # on the track's clock
            if not m["speech_start"] <= t < m["speech_end"]:
                continue
            if changes.size and np.min(np.abs(changes / MOUTH_RATE - t)) < NEAR_CHANGE:
                continue
            compared += 1
            same += int(row["viseme"]) == int(track[int(t * MOUTH_RATE), 0])
    assert compared > 100, "the frames cover the speech"
    assert same == compared, f"{compared - same} of {compared} frames show another shape than their track"


def test_the_lips_close_on_p_b_m_and_the_vowels_take_their_shapes(espeak_take):
    frames, groups = espeak_take
    closed, lips, right, vowels = 0, 0, 0, 0
    for group, m in groups:
        for start, end, ipa, viseme in m["phones"]:
            at = group["speech_start"] - m["speech_start"]  # the take's time of the file's start
            shapes = visemes_of(ipa)
            if viseme == "PP":
                lips += 1
                row = frame_at(frames, at + (start + end) / 2, DEFAULT_FRAME_RATE)
                closed += int(row["viseme"]) == PP or float(row["jaw"]) < CLOSED_JAW
            elif shapes and all(shape in VOWELS for shape in shapes):
                # Each part of a diphthong at its middle, as the track splits it; a part under two
                # frame periods long may fall between two frames.
                step = (end - start) / len(shapes)
                for k, expected in enumerate(shapes):
                    if step >= 2 / DEFAULT_FRAME_RATE:
                        vowels += 1
                        row = frame_at(frames, at + start + (k + 0.5) * step, DEFAULT_FRAME_RATE)
                        right += int(row["viseme"]) == expected
    assert lips >= 10 and vowels >= 20, (lips, vowels)
    assert closed / lips >= 0.9, f"closed at {closed} of {lips} /p b m/"
    assert right / vowels >= 0.8, f"{right} of {vowels} vowels in their shape"


def test_in_pauses_the_mouth_is_at_rest_or_breathing_in(espeak_take):
    frames, _ = espeak_take
    # A group's last shape may end some frames after its state does (its last phone ends after
    # its last loud sample): a pause is what comes later than that.
    settled, last_spoken, paused = round(PAUSE_SETTLES * DEFAULT_FRAME_RATE), -10**9, []
    for k, row in enumerate(frames):
        if row["state"] == "expiration":
            last_spoken = k
        elif k - last_spoken > settled:
            paused.append(row)
    assert paused and all(int(row["viseme"]) == 0 for row in paused), "sil in the pauses"
    breathing = [float(row["jaw"]) for row in frames if row["state"] == "inspiration"]
    assert max(breathing) > 0.1, "open for the in-breath"


def test_the_neural_voices_jaw_follows_its_speech(tmp_path):
    frames, _, sound = render(tmp_path, NEURAL_VOICE)
    audio, sample_rate = soundfile.read(str(sound), always_2d=True)
    window = round(sample_rate / DEFAULT_FRAME_RATE)
    speaking = [(k, row) for k, row in enumerate(frames) if row["state"] == "expiration"]
    envelope = [float(np.sqrt(np.mean(audio[k * window:(k + 1) * window].mean(axis=1) ** 2))) for k, _ in speaking]
    jaw = [float(row["jaw"]) for _, row in speaking]
    r = float(np.corrcoef(jaw, envelope)[0, 1])
    assert r > 0.3, f"r(jaw, envelope) = {r:.3f}"
    assert {int(row["viseme"]) for _, row in speaking} >= {PP, VISEMES.index("aa")}, "it shapes the words"
