"""Keyframes (breather.clients.keys, `breather keys`, run in-process): the resampler's arithmetic, both inputs,
bad files."""

from __future__ import annotations

import csv
import io
import json
import math

import pytest

from breather.clients import keys
from breather.offline.takefiles import Frame, breaths, frames_csv


def frame_line(name, counter, tag, lung, state="idle", time_=None, arrived=None, **values):
    record = {"kind": "frame", "name": name, "tag": tag, "arrived": tag if arrived is None else arrived,
              "counter": counter, "time": (counter - 1) / 60 if time_ is None else time_, "lung": lung,
              "thorax": values.get("thorax", 2 * lung), "abdomen": values.get("abdomen", 3 * lung),
              "neck": values.get("neck", 10 * lung), "nostril": values.get("nostril", 0.0),
              "mouth": values.get("mouth", 0.0), "state": state}
    return json.dumps(record)


HEADER = json.dumps({"kind": "header", "format": "breather-take", "version": 1, "started": 0.0, "listen": "x"})


def write(path, lines):
    path.write_text("\n".join(lines) + "\n")
    return path


def test_a_ramp_is_resampled_exactly(tmp_path):
    """Frames at 60 Hz on a linear ramp of lung: every key at 24 fps lies on the ramp."""
    t0 = 1_800_000_000.0
    lines = [HEADER] + [frame_line("ada", n, t0 + (n - 1) / 60, 0.001 * (n - 1)) for n in range(1, 122)]
    doc = keys.keyframes(keys.read_take(write(tmp_path / "take.jsonl", lines)), fps=24)
    ada = doc["characters"]["ada"]["keys"]
    assert [k["frame"] for k in ada] == list(range(49))  # 2 s at 24 fps: frames 0..48
    for k in ada:
        assert k["time"] == pytest.approx(k["frame"] / 24, abs=1e-6)
        assert k["lung"] == pytest.approx(0.06 * k["time"], abs=2e-6)  # 0.001 per 1/60 s
        assert k["thorax"] == pytest.approx(2 * k["lung"], abs=2e-6) and k["neck"] == pytest.approx(10 * k["lung"])


def test_between_two_frames_the_key_is_interpolated_linearly(tmp_path):
    lines = [frame_line("ada", 1, 10.0, 0.0, neck=0.0), frame_line("ada", 2, 10.1, 1.0, neck=5.0),
             frame_line("ada", 3, 10.2, 0.0, neck=0.0)]
    doc = keys.keyframes(keys.read_take(write(tmp_path / "t.jsonl", lines)), fps=30)
    values = [(k["frame"], k["lung"], k["neck"]) for k in doc["characters"]["ada"]["keys"]]
    assert values == [(0, 0.0, 0.0), (1, pytest.approx(1 / 3), pytest.approx(5 / 3)),
                      (2, pytest.approx(2 / 3), pytest.approx(10 / 3)), (3, pytest.approx(1.0), pytest.approx(5.0)),
                      (4, pytest.approx(2 / 3), pytest.approx(10 / 3)), (5, pytest.approx(1 / 3), pytest.approx(5 / 3)),
                      (6, pytest.approx(0.0, abs=1e-6), pytest.approx(0.0, abs=1e-6))]


def test_the_state_is_held_not_interpolated(tmp_path):
    lines = [frame_line("ada", 1, 0.0, 0.0, "idle"), frame_line("ada", 2, 0.5, 0.1, "inspiration"),
             frame_line("ada", 3, 1.0, 0.2, "expiration")]
    doc = keys.keyframes(keys.read_take(write(tmp_path / "t.jsonl", lines)), fps=4)
    assert [k["state"] for k in doc["characters"]["ada"]["keys"]] == [
        "idle", "idle", "inspiration", "inspiration", "expiration"]


def test_characters_share_one_timeline(tmp_path):
    """Key 0 is the first frame of the take; a later character starts at the grid point at or
    before its first frame, with that frame's values."""
    lines = [frame_line("ada", n, 100 + n / 10, 0.1) for n in range(0, 11)]
    lines += [frame_line("bob", n, 100.33 + n / 10, 0.2 + n / 100) for n in range(0, 11)]
    doc = keys.keyframes(keys.read_take(write(tmp_path / "t.jsonl", lines)), fps=10)
    ada, bob = (doc["characters"][n]["keys"] for n in ("ada", "bob"))
    assert (ada[0]["frame"], ada[-1]["frame"]) == (0, 10)
    assert (bob[0]["frame"], bob[-1]["frame"]) == (3, 13)  # 0.33 s in: key 3 (0.3 s) up to 1.33 s
    assert bob[0]["lung"] == pytest.approx(0.2) and bob[1]["lung"] == pytest.approx(0.207)


def test_characters_that_start_together_start_on_one_frame(tmp_path):
    """Two characters' frames arrive a few milliseconds apart (each its own frame clock): both
    start at frame 0, whatever the frame rate."""
    lines = [frame_line("ada", n, 50 + n / 60, 0.1) for n in range(0, 120)]
    lines += [frame_line("bob", n, 50.012 + n / 60, 0.2) for n in range(0, 120)]
    for fps in (24, 30, 60):
        doc = keys.keyframes(keys.read_take(write(tmp_path / "t.jsonl", lines)), fps=fps)
        assert [c["keys"][0]["frame"] for c in doc["characters"].values()] == [0, 0], fps


def test_a_frame_without_a_tag_counts_at_its_arrival_and_the_mirror_clock_at_its_time(tmp_path):
    lines = [frame_line("ada", 1, None, 0.0, arrived=50.0, time_=0.0),
             frame_line("ada", 2, None, 1.0, arrived=50.5, time_=0.25)]  # came late: arrival says 0.5 s
    path = write(tmp_path / "t.jsonl", lines)
    by_tag = keys.keyframes(keys.read_take(path), fps=4)["characters"]["ada"]["keys"]
    by_mirror = keys.keyframes(keys.read_take(path, "mirror"), fps=4, clock="mirror")["characters"]["ada"]["keys"]
    assert [k["lung"] for k in by_tag] == [0.0, 0.5, 1.0]
    assert [k["lung"] for k in by_mirror] == [0.0, 1.0]


def test_groups_become_markers_at_their_frame(tmp_path):
    lines = [HEADER, frame_line("ada", 1, 10.0, 0.0), frame_line("ada", 2, 12.0, 0.1),
             json.dumps({"kind": "group", "name": "ada", "tag": 11.0, "arrived": 10.8, "textId": "t", "start": 0,
                         "end": 5, "spoken": "Hello.", "time": 1.0, "duration": 0.6, "syllables": 2}),
             json.dumps({"kind": "state", "name": "ada", "tag": 11.0, "arrived": 10.8, "state": "expiration",
                         "time": 1.0})]
    doc = keys.keyframes(keys.read_take(write(tmp_path / "t.jsonl", lines)), fps=24)
    assert doc["characters"]["ada"]["groups"] == [{"frame": 24, "time": 1.0, "spoken": "Hello.", "duration": 0.6}]


def test_a_frames_csv_of_a_render_is_keyed_under_its_name(tmp_path):
    frames = [Frame(k / 60, "inspiration" if k < 30 else "expiration", k / 600, 0.1, 0.2, 1.5, 0.3, 0.0, k + 1)
              for k in range(61)]
    path = tmp_path / "ada-frames.csv"
    path.write_text(frames_csv(frames))
    doc = keys.keyframes(keys.read_take(path), fps=30)
    ada = doc["characters"]["ada"]["keys"]
    assert len(ada) == 31 and ada[-1]["time"] == pytest.approx(1.0)
    assert all(k["lung"] == pytest.approx(k["time"] / 10, abs=2e-6) for k in ada)
    assert ada[14]["state"] == "inspiration" and ada[15]["state"] == "expiration"


def test_a_frames_csv_gets_the_groups_of_the_breaths_file_beside_it(tmp_path):
    """A render's NAME-breaths.json, as takefiles writes it, gives the markers a recording's
    group events give; a frames CSV alone gives none."""
    frames = [Frame(k / 60, "expiration", 0.5, 0.1, 0.2, 1.5, 0.3, 0.0, k + 1) for k in range(241)]
    (tmp_path / "ada-frames.csv").write_text(frames_csv(frames))
    assert keys.keyframes(keys.read_take(tmp_path / "ada-frames.csv"), fps=24)["characters"]["ada"]["groups"] == []
    text = "Hello there.  How_are you?"
    timeline = [{"start": 0, "end": 12, "inspiration_start": 0.1, "inspiration_end": 0.5, "speech_start": 0.5,
                 "speech_end": 1.7, "volume": 0.3, "status": "spoken"},
                {"start": 12, "end": 26, "inspiration_start": 1.8, "inspiration_end": 2.1, "speech_start": 2.125,
                 "speech_end": 3.5, "volume": 0.2, "status": "spoken"}]
    (tmp_path / "ada-breaths.json").write_text(json.dumps(breaths(text, timeline)))
    doc = keys.keyframes(keys.read_take(tmp_path / "ada-frames.csv"), fps=24)
    assert doc["characters"]["ada"]["groups"] == [
        {"frame": 12, "time": 0.5, "spoken": "Hello there.", "duration": 1.2},
        {"frame": 51, "time": 2.125, "spoken": "How are you?", "duration": 1.375}]


@pytest.mark.parametrize("data, message", [
    (b"{}", "not a list of breath groups"), (b"[1]", "group 0 is not an object"),
    (b'[{"text": "Hi.", "speech_start": "x", "speech_end": 1}]', "group 0: speech_start is not a finite number"),
    (b"[{", "ada-breaths.json is not a take's NAME-breaths.json"), (b"\xff", "is not UTF-8"),
])
def test_a_bad_breaths_file_beside_the_frames_is_named(tmp_path, cli, data, message):
    (tmp_path / "ada-frames.csv").write_text(frames_csv([Frame(0.0, "idle", 0.5, 0.1, 0.2, 1.5, 0.3, 0.0, 1)]))
    (tmp_path / "ada-breaths.json").write_bytes(data)
    result = cli("keys", str(tmp_path / "ada-frames.csv"))
    assert (result.returncode, result.stdout) == (2, ""), result.stderr
    assert result.stderr.startswith(f"breather: {tmp_path / 'ada-breaths.json'}") and message in result.stderr


def test_json_and_csv_say_the_same(tmp_path):
    lines = [frame_line("ada", n, n / 60, math.sin(n / 9) ** 2) for n in range(1, 200)]
    lines += [frame_line("bob", n, n / 60, 0.3) for n in range(1, 100)]
    doc = keys.keyframes(keys.read_take(write(tmp_path / "t.jsonl", lines)), fps=60)
    assert json.loads(keys.to_json(doc)) == doc
    rows = list(csv.DictReader(io.StringIO(keys.to_csv(doc))))
    assert list(rows[0]) == keys.CSV_COLUMNS
    flat = [(name, k) for name, c in doc["characters"].items() for k in c["keys"]]
    assert len(rows) == len(flat)
    for row, (name, k) in zip(rows, flat, strict=True):
        assert row["character"] == name and int(row["frame"]) == k["frame"] and row["state"] == k["state"]
        assert float(row["lung"]) == pytest.approx(k["lung"], abs=1e-6)


def test_the_command_writes_csv_or_json(tmp_path, cli):
    path = write(tmp_path / "take.jsonl", [HEADER] + [frame_line("ada", n, n / 60, n / 600) for n in range(1, 61)])
    result = cli("keys", str(path), "--fps", "30", "--format", "csv")
    assert result.returncode == 0, result.stderr
    assert result.stdout.splitlines()[0] == ",".join(keys.CSV_COLUMNS) and len(result.stdout.splitlines()) == 31
    out = tmp_path / "keys.json"
    result = cli("keys", str(path), "--fps", "24", "--out", str(out))
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith(f"{out}: keys at 24 fps: ada ")
    assert json.loads(out.read_text())["fps"] == 24.0


BAD_TAKES = [
    ("missing.jsonl", None, "cannot read"),
    ("latin1.jsonl", b"\xff\xfe{", "is not UTF-8"),
    ("empty.jsonl", b"", "is empty"),
    ("garbage.jsonl", b"time,lung\n", "line 1: not JSON"),
    ("broken.jsonl", b'{"kind": "frame", "name": "ada", ', "line 1: not JSON"),
    ("list.jsonl", b"{}\n[1, 2]\n", "line 1: not a record"),
    ("other.jsonl", b'{"kind": "header", "format": "something else"}\n', "not a breather take"),
    ("noname.jsonl", b'{"kind": "frame", "tag": 1}\n', "without a character's name"),
    ("nan.jsonl", frame_line("ada", 1, 1.0, 0.1).replace("\"lung\": 0.1", "\"lung\": NaN").encode(),
     "lung is not a finite"),
    ("state.jsonl", frame_line("ada", 1, 1.0, 0.1, state="asleep").encode(), "state 'asleep'"),
    ("notag.jsonl", frame_line("ada", 1, None, 0.1).encode(), "tag (or arrived) is not a finite number"),
    ("only-events.jsonl", (HEADER + "\n" + json.dumps({"kind": "status", "name": "a"})).encode(), "holds no frames"),
    ("ada-frames.csv", b"time,lung\n0,0.1\n", "does not start with the header"),
    ("bob-frames.csv", b"time,state,lung,thorax,abdomen,neck,nostril,mouth,frame\n0,idle,x,0,0,0,0,0,1\n", "line 2"),
    ("eve-frames.csv", b"time,state,lung,thorax,abdomen,neck,nostril,mouth,frame\n0,idle,0.1\n", "3 columns"),
]


@pytest.mark.parametrize("name, data, message", BAD_TAKES, ids=[b[0] for b in BAD_TAKES])
def test_a_bad_take_gets_status_2_and_a_message(tmp_path, cli, name, data, message):
    path = tmp_path / name
    if data is not None:
        path.write_bytes(data)
    result = cli("keys", str(path), "--fps", "24")
    assert (result.returncode, result.stdout) == (2, ""), result.stderr
    assert result.stderr.startswith("breather: ") and message in result.stderr, result.stderr
    assert len(result.stderr.splitlines()) == 1


@pytest.mark.parametrize("args, message", [
    (["--fps", "0"], "fps"), (["--fps", "abc"], "fps"), (["--fps", "5000"], "fps"),
    (["--format", "xml"], "format"), (["--clock", "wall"], "clock"),
])
def test_bad_options_get_status_2(tmp_path, cli, args, message):
    path = write(tmp_path / "t.jsonl", [frame_line("ada", 1, 1.0, 0.1)])
    result = cli("keys", str(path), *args)
    assert result.returncode == 2 and message in result.stderr, result.stderr


def test_an_unwritable_out_gets_status_2(tmp_path, cli):
    path = write(tmp_path / "t.jsonl", [frame_line("ada", 1, 1.0, 0.1)])
    result = cli("keys", str(path), "--out", str(tmp_path / "no" / "such" / "dir" / "k.json"))
    assert result.returncode == 2 and "cannot write" in result.stderr
