"""Offline rendering (NRT) and the real-time demo: exact sync, determinism, agreement.

The renders run the real sclang, scsynth in NRT mode, and the real sidecar with TTS. The
real-time take needs JACK: ``make test`` runs pytest inside tests/harness/with-jack.sh.
"""

from __future__ import annotations

import json
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest
import soundfile
from commands import breather

from breather.protocol import DEFAULT_FRAME_RATE, FRAME_COLUMNS

ROOT = Path(__file__).parents[2]
TEXT = ("Hello there. I was wondering_ whether you could help me find the railway station, "
        "because I seem to have lost my way in the rain. Thank you, you are very kind.")
BLOCK = 64 / 48000
# A row of NAME-frames.csv, live or offline: time, state name, six values, frame counter, then
# the mouth: jaw, viseme, visemeNext (codes), visemeBlend.
FRAME_ROW = re.compile(r"\d+\.\d{6},(idle|inspiration|expiration|hold)(,-?\d+\.\d{6}){6},\d+"
                       r",\d+\.\d{6},\d+,\d+,\d+\.\d{6}")
FRAME_AT = FRAME_COLUMNS.index("frame")


@pytest.fixture(scope="module")
def text_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("text") / "line.txt"
    path.write_text(TEXT)
    return path


@pytest.fixture(scope="module")
def rendered(text_file: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("render")
    result = breather("render", str(text_file), "--out", str(out), "--stems")
    assert result.returncode == 0, result.stderr
    return out


@pytest.mark.sclang
@pytest.mark.tts
def test_a_render_writes_the_four_files(rendered):
    names = sorted(p.name for p in rendered.iterdir())
    assert names == ["line-breaths.json", "line-frames.csv", "line-stats.json", "line-stems.wav", "line.png",
                     "line.wav"]
    breaths = json.loads((rendered / "line-breaths.json").read_text())
    assert "".join(b["text"] for b in breaths) == TEXT, "the groups tile the text"
    for b in breaths:
        assert set(b) >= {"text", "start", "end", "inspiration_start", "inspiration_end", "speech_start",
                          "speech_end", "volume"}
        assert TEXT[b["start"]:b["end"]] == b["text"]
        assert b["inspiration_start"] < b["inspiration_end"] == b["speech_start"] < b["speech_end"]
        assert 0.05 <= b["volume"] <= 0.4
    header = (rendered / "line-frames.csv").read_text().splitlines()[0]
    assert header.startswith("time,state,lung,thorax,abdomen,neck,nostril,mouth")


@pytest.mark.sclang
@pytest.mark.tts
def test_speech_starts_exactly_on_its_expiration(rendered, facts):
    """0 samples off: the first voiced sample of each group is the first sample of its ramp, the last its end."""
    stems, rate = soundfile.read(str(rendered / "line-stems.wav"), dtype="float32", always_2d=True)
    lung, speech = stems[:, 2], stems[:, 3]
    threshold = 0.01 * 0.7 * 0.999  # -40 dBFS in the file, times the playback gain
    for b in json.loads((rendered / "line-breaths.json").read_text()):
        expected = round(b["speech_start"] * rate)
        window = slice(expected - 2400, expected + 2400)
        voiced = np.flatnonzero(np.abs(speech[window]) >= threshold)[0] + window.start
        # The ramp is a line from its first sample, at the level it starts from, so its first
        # step down is the sample after.
        ramp_start = np.flatnonzero(np.diff(lung[window]) < 0)[0] + window.start
        assert voiced == expected, (b["text"], voiced - expected)
        assert ramp_start == expected, (b["text"], ramp_start - expected)
        # The ramp counts its samples: it reaches its bottom (rest, less any air debt the group
        # leaves) when the speech ends, give or take the rounding of the two times to samples,
        # and goes lower nowhere in the next 0.1 s (the next breath rises from it).
        end = round(b["speech_end"] * rate)
        bottom = lung[end - 64:end + rate // 10].min()
        reached = np.flatnonzero(lung[end - 64:] <= bottom)[0] + end - 64
        assert abs(reached - end) <= 1, (b["text"], reached - end)
        assert bottom >= -facts["maxDebt"] - 1e-6, "never below 35 % VC (BreathPlanner.maxDebt)"


@pytest.mark.sclang
@pytest.mark.tts
def test_frames_fall_at_exact_frame_times(rendered):
    rows = (rendered / "line-frames.csv").read_text().splitlines()[1:]
    times = [float(r.split(",")[0]) for r in rows]
    frames = [int(r.split(",")[FRAME_AT]) for r in rows]
    assert frames == list(range(1, len(frames) + 1))
    assert all(abs(t - (f - 1) / DEFAULT_FRAME_RATE) < 1e-6 for t, f in zip(times, frames, strict=True))
    assert all(FRAME_ROW.fullmatch(r) for r in rows)


@pytest.mark.sclang
@pytest.mark.tts
def test_a_render_is_deterministic(text_file, rendered, tmp_path):
    again = tmp_path / "again"
    result = breather("render", str(text_file), "--out", str(again))
    assert result.returncode == 0, result.stderr
    for name in ("line.wav", "line-frames.csv", "line-breaths.json"):
        assert (again / name).read_bytes() == (rendered / name).read_bytes(), name


@pytest.mark.realtime
@pytest.mark.sclang
@pytest.mark.tts
def test_real_time_and_offline_timelines_agree(text_file, rendered, tmp_path):
    result = breather("demo", "--text-file", str(text_file), "--out", str(tmp_path), timeout=240)
    assert result.returncode == 0, result.stderr
    live_frames = (tmp_path / "demo-frames.csv").read_text().splitlines()
    assert live_frames[0] == (rendered / "line-frames.csv").read_text().splitlines()[0], "one CSV format"
    assert len(live_frames) > 100 and all(FRAME_ROW.fullmatch(r) for r in live_frames[1:])
    live = json.loads((tmp_path / "demo-breaths.json").read_text())
    offline = json.loads((rendered / "line-breaths.json").read_text())
    assert [(b["start"], b["end"]) for b in live] == [(b["start"], b["end"]) for b in offline], "the same groups"
    zero_live, zero_offline = live[0]["inspiration_start"], offline[0]["inspiration_start"]
    worst = 0.0
    for a, b in zip(live, offline, strict=True):
        for key in ("inspiration_start", "inspiration_end", "speech_start", "speech_end"):
            worst = max(worst, abs((a[key] - zero_live) - (b[key] - zero_offline)))
    print(f"real time against offline: at most {worst * 1000:.3f} ms apart ({worst / BLOCK:.2f} blocks)")
    assert worst <= BLOCK


# sclang checks the parameters (BreathParams); the command line checks the rest before it starts.
@pytest.mark.parametrize("case", ["missing file", *(pytest.param(case, marks=pytest.mark.sclang) for case in
                                                    ("unknown preset", "unknown parameter", "out of range")),
                                  "not a number", "bad setting", "unwritable folder", "empty text", "not utf-8"])
def test_bad_input_fails_cleanly(case, text_file, tmp_path):
    out = tmp_path / "out"
    args = {
        "missing file": ["render", str(tmp_path / "nope.txt"), "--out", str(out)],
        "unknown preset": ["render", str(text_file), "--out", str(out), "--preset", "grumpy"],
        "unknown parameter": ["render", str(text_file), "--out", str(out), "--set", "lungCapacity=80"],
        "out of range": ["render", str(text_file), "--out", str(out), "--set", "capacityLung=900"],
        "not a number": ["render", str(text_file), "--out", str(out), "--set", "capacityLung=lots"],
        "bad setting": ["render", str(text_file), "--out", str(out), "--set", "capacityLung"],
        "unwritable folder": ["render", str(text_file), "--out", str(text_file / "inside")],
        "empty text": ["render", str(tmp_path / "empty.txt"), "--out", str(out)],
        "not utf-8": ["render", str(tmp_path / "latin.txt"), "--out", str(out)],
    }[case]
    (tmp_path / "empty.txt").write_text("   \n")
    (tmp_path / "latin.txt").write_bytes(b"caf\xe9 au lait")
    result = breather(*args)
    assert result.returncode == 2, (result.returncode, result.stderr)
    assert result.stdout == ""
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("breather: "), lines
    assert not out.exists(), "no partial files, and no folder made for them"


@pytest.mark.sclang
@pytest.mark.tts
def test_several_texts_render_in_one_session(text_file, tmp_path):
    second = tmp_path / "second.txt"
    second.write_text("A second line, rendered in the same session. It breathes on its own.")
    out = tmp_path / "batch"
    result = breather("render", str(text_file), str(second), "--out", str(out), "--preset", "calm")
    assert result.returncode == 0, result.stderr
    assert sorted(p.name for p in out.iterdir()) == sorted(
        f"{n}{suffix}" for n in ("line", "second")
        for suffix in (".wav", "-frames.csv", "-breaths.json", "-stats.json", ".png"))
    second_breaths = json.loads((out / "second-breaths.json").read_text())
    assert "".join(b["text"] for b in second_breaths) == second.read_text()
    clash = breather("render", str(text_file), str(text_file), "--out", str(tmp_path / "clash"))
    assert clash.returncode == 2 and "one name" in clash.stderr


@pytest.mark.sclang
@pytest.mark.tts
def test_a_full_disk_fails_cleanly(text_file, tmp_path):
    """The take does not fit: one line, status 2, nothing left behind (it used to hang)."""
    out = tmp_path / "full"
    out.mkdir()
    # A filesystem that holds the text but not the take (about 2 MB of sound).
    subprocess.run(["mount", "-t", "tmpfs", "-o", "size=512k", "tmpfs", str(out)], check=True)
    try:
        result = breather("render", str(text_file), "--out", str(out), timeout=120)
        leftovers = list(out.iterdir())
    finally:
        subprocess.run(["umount", str(out)], check=True)
    assert result.returncode == 2, (result.returncode, result.stderr)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("breather: "), lines
    assert "disk" in lines[0] or "No space" in lines[0], lines
    assert leftovers == [], "no partial files"
