"""The statistics of a real offline render: NAME-stats.json beside the take, printed, stable.

One text with a paragraph break is rendered (sclang, scsynth in NRT mode, the sidecar with
TTS) twice; the statistics file must agree with the take's own breaths and sound, come out
byte for byte the same, and the breath windows must not overlap the previous speech (so the
breath's level is the breath's alone).
"""

from __future__ import annotations

import json
from itertools import pairwise
from pathlib import Path

import pytest
import soundfile
from commands import breather

from breather.offline import stats
from breather.protocol import spoken_by

pytestmark = [pytest.mark.sclang, pytest.mark.tts]

TEXT = ("The rain had stopped by the time we reached the station, and the platform was empty. "
        "Nobody came.\n\nWe waited_ and waited, watching the signals change from red to green and back again, "
        "until the last train of the evening finally rolled in.")


@pytest.fixture(scope="module")
def text_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("text") / "station.txt"
    path.write_text(TEXT)
    return path


@pytest.fixture(scope="module")
def rendered(text_file: Path, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    out = tmp_path_factory.mktemp("render")
    result = breather("render", str(text_file), "--out", str(out))
    assert result.returncode == 0, result.stderr
    return out, result.stdout


def test_the_stats_agree_with_the_take(rendered):
    out, _ = rendered
    breaths = json.loads((out / "station-breaths.json").read_text())
    audio, rate = soundfile.read(str(out / "station.wav"), dtype="float32", always_2d=True)
    figures = json.loads((out / "station-stats.json").read_text())
    assert figures.pop("spoken_by") == spoken_by(""), "the default voice"
    assert figures == stats.take_stats(breaths, audio, rate)
    assert figures["groups"] == len(breaths) >= 3
    assert figures["cycles"] == len(breaths) - 1
    assert 0 < figures["at_punctuation"] <= 1
    assert 0 < figures["inspiration_share"] < 1
    assert figures["cycle_mean_s"] > 0 and figures["cycle_sd_s"] >= 0
    assert figures["breath_to_speech_db"] < 0, "breaths are quieter than speech"
    # Calibrated (BreathPlanner.breathLevel): 10-30 dB below the speech, as in read speech.
    assert -30 <= figures["breath_to_speech_db"] <= -10, figures["breath_to_speech_db"]


def test_breaths_do_not_overlap_the_previous_speech(rendered):
    out, _ = rendered
    breaths = json.loads((out / "station-breaths.json").read_text())
    assert all(b["inspiration_start"] >= a["speech_end"] for a, b in pairwise(breaths))
    assert json.loads((out / "station-stats.json").read_text())["overlaps"] == 0


def test_render_prints_the_files_then_the_stats(rendered):
    out, stdout = rendered
    lines = stdout.splitlines()
    figures = json.loads((out / "station-stats.json").read_text())
    assert lines[:5] == [str(out / f"station{s}") for s in (".wav", "-frames.csv", "-breaths.json", "-stats.json",
                                                               ".png")]
    assert lines[5:] == stats.summary_lines("station", figures)


def test_the_same_render_gives_the_same_stats(text_file, rendered, tmp_path):
    out, _ = rendered
    result = breather("render", str(text_file), "--out", str(tmp_path))
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "station-stats.json").read_bytes() == (out / "station-stats.json").read_bytes()
