"""Rhubarb Lip Sync's files of a take's mouth (breather.clients.rhubarb, `breather keys --mouth rhubarb`): the
table, the rules, Rhubarb's exact layouts, the three files agreeing, and bad input refused with nothing written."""

from __future__ import annotations

import json
import random

import pytest
from test_keys import frame_line, write
from test_keys_mouth import BREATH_HEADER, csv_row, frames_csv, mouth_line

from breather.clients import keys, rhubarb
from breather.clients.rhubarb import Cue
from breather.protocol import VISEMES

V = {name: index for index, name in enumerate(VISEMES)}


def take(tmp_path, spans, fps=100, name="ada"):
    """A frames CSV at `fps` of (seconds, viseme name, jaw, mouth) spans, back to back from 0."""
    rows, time, frame = [], 0.0, 1
    for seconds, viseme, jaw, mouth in spans:
        for _ in range(round(seconds * fps)):
            rows.append(csv_row(time, jaw=jaw, viseme=V[viseme], mouth=mouth, frame=frame))
            time, frame = time + 1 / fps, frame + 1
    rows.append(csv_row(time, frame=frame))  # the end
    return frames_csv(tmp_path / f"{name}-frames.csv", rows)


def cues_of(path, fps=24.0, table=None):
    tracks = keys.read_take(path)
    return [(c.start, c.end, c.value) for c in rhubarb.mouth_cues(tracks["ada"], 0.0, fps, table)]


def test_the_table_maps_every_viseme_to_a_shape():
    assert set(rhubarb.VISEME_SHAPES) == set(VISEMES)
    assert set(rhubarb.VISEME_SHAPES.values()) <= set(rhubarb.SHAPES)
    assert {v: rhubarb.VISEME_SHAPES[v] for v in ("sil", "PP", "FF", "aa", "E", "ih", "oh", "ou", "RR", "nn")} == {
        "sil": "X", "PP": "A", "FF": "G", "aa": "D", "E": "C", "ih": "B", "oh": "E", "ou": "F", "RR": "E", "nn": "B"}
    assert all(rhubarb.VISEME_SHAPES[v] == "B" for v in ("DD", "kk", "CH", "SS", "TH"))


def test_speech_and_a_breath_become_cues(tmp_path):
    path = take(tmp_path, [(0.3, "sil", 0, 0), (0.3, "aa", 0.9, 0), (0.2, "ih", 0.3, 0), (0.2, "PP", 0, 0),
                           (0.2, "sil", 0, 0), (0.2, "sil", 0, 0.35), (0.1, "sil", 0, 0.15), (0.1, "sil", 0, 0)])
    assert cues_of(path) == [(0, 30, "X"), (30, 60, "D"), (60, 80, "B"), (80, 100, "A"), (100, 120, "X"),
                             (120, 140, "C"), (140, 150, "B"), (150, 160, "X")]


def test_the_jaw_widens_an_eh_and_the_blend_picks_the_shape(tmp_path):
    wide = take(tmp_path, [(0.2, "E", 0.9, 0), (0.2, "E", 0.4, 0)])
    assert [c[2] for c in cues_of(wide)] == ["D"]  # one run of E: its widest jaw decides
    narrow = take(tmp_path, [(0.2, "E", 0.4, 0), (0.1, "sil", 0, 0)])
    assert [c[2] for c in cues_of(narrow)] == ["C", "X"]
    rows = [csv_row(k / 100, viseme=V["aa"], next_=V["ou"], blend=k / 20, jaw=0.5, frame=k + 1) for k in range(21)]
    blended = frames_csv(tmp_path / "ada-frames.csv", rows)
    assert cues_of(blended) == [(0, 11, "D"), (11, 20, "F")]  # ou from a blend over 0.5


def test_a_short_pause_holds_the_shape_before_it(tmp_path):
    path = take(tmp_path, [(0.2, "oh", 0.5, 0), (0.08, "sil", 0, 0), (0.2, "ou", 0.5, 0)])
    assert cues_of(path) == [(0, 28, "E"), (28, 48, "F")]


def test_no_cue_is_shorter_than_a_frame(tmp_path):
    chooser = random.Random(7)
    spans = [(chooser.choice([0.01, 0.02, 0.03, 0.05, 0.1]), chooser.choice(VISEMES), chooser.random(), 0.0)
             for _ in range(300)]
    path = take(tmp_path, spans)
    for fps in (24.0, 30.0, 60.0):
        cues = cues_of(path, fps)
        assert all((end - start) * fps >= 100 for start, end, _ in cues), fps
        assert all(a[2] != b[2] and a[1] == b[0] for a, b in zip(cues, cues[1:], strict=False))
        assert cues[0][0] == 0


def test_a_table_overrides_the_default(tmp_path):
    path = take(tmp_path, [(0.2, "nn", 0.3, 0), (0.2, "RR", 0.3, 0)])
    assert [c[2] for c in cues_of(path)] == ["B", "E"]
    assert [c[2] for c in cues_of(path, table=rhubarb.mouth_table({"nn": "H", "RR": "B"}))] == ["H", "B"]
    for bad in ({"nx": "B"}, {"nn": "Q"}):
        with pytest.raises(keys.KeysError, match="the mouth table"):
            rhubarb.mouth_table(bad)


README_CUES = [Cue(0, 5, "X"), Cue(5, 27, "D"), Cue(27, 31, "C"), Cue(31, 43, "B"), Cue(43, 47, "X")]


def test_the_files_are_laid_out_as_rhubarb_writes_them():
    """The example of Rhubarb's README ('Hi.'), byte for byte."""
    assert rhubarb.to_tsv(README_CUES) == "0.00\tX\n0.05\tD\n0.27\tC\n0.31\tB\n0.43\tX\n0.47\tX\n"
    assert rhubarb.to_json(README_CUES, "C:\\Users\\Daniel\\Desktop\\av\\hi\\hi.wav") == (
        '{\n  "metadata": {\n    "soundFile": "C:\\\\Users\\\\Daniel\\\\Desktop\\\\av\\\\hi\\\\hi.wav",\n'
        '    "duration": 0.47\n  },\n  "mouthCues": [\n'
        '    { "start": 0.00, "end": 0.05, "value": "X" },\n'
        '    { "start": 0.05, "end": 0.27, "value": "D" },\n'
        '    { "start": 0.27, "end": 0.31, "value": "C" },\n'
        '    { "start": 0.31, "end": 0.43, "value": "B" },\n'
        '    { "start": 0.43, "end": 0.47, "value": "X" }\n  ]\n}\n')
    # DatExporter: frame 1 + int(fps * start), a cue in the frame of the one before left out, and the end
    # one frame on when it falls in the last cue's frame.
    assert rhubarb.to_dat(README_CUES, 24) == "MohoSwitch1\n1 X\n2 D\n7 C\n8 B\n11 X\n12 X\n"
    assert rhubarb.to_dat(README_CUES, 12) == "MohoSwitch1\n1 X\n4 C\n6 X\n7 X\n"  # D in frame 1, B in 4
    assert rhubarb.to_json([], "é") == ('{\n  "metadata": {\n    "soundFile": "\\u00e9",\n    "duration": 0.00\n'
                                        '  },\n  "mouthCues": [\n    { "start": 0.00, "end": 0.00, "value": "X" }\n'
                                        '  ]\n}\n')


def test_the_command_writes_three_files_that_agree(tmp_path, cli):
    path = take(tmp_path, [(0.3, "sil", 0, 0), (0.25, "aa", 0.9, 0), (0.15, "SS", 0.2, 0), (0.2, "ou", 0.4, 0),
                           (0.3, "sil", 0, 0.2)])
    (tmp_path / "ada.wav").write_bytes(b"")
    result = cli("keys", str(path), "--mouth", "rhubarb", "--fps", "25", "--out", str(tmp_path / "hi.tsv"))
    assert result.returncode == 0, result.stderr
    files = [tmp_path / f"hi{suffix}" for suffix in rhubarb.SUFFIXES]
    assert result.stdout.splitlines()[:3] == [str(f) for f in files]
    tsv = rhubarb.parse_tsv(files[0].read_text())
    document = json.loads(files[1].read_text())
    assert [Cue(round(c["start"] * 100), round(c["end"] * 100), c["value"]) for c in document["mouthCues"]] == tsv
    assert document["metadata"] == {"soundFile": str((tmp_path / "ada.wav").absolute()), "duration": 1.2}
    assert [c.value for c in tsv] == ["X", "D", "B", "F", "B"]
    switches, end = rhubarb.parse_dat(files[2].read_text())
    assert switches == [(1 + int(25 * c.start / 100), c.value) for c in tsv] and end == 1 + int(25 * 1.2)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["ada-frames.csv", "ada.wav", *(f.name for f in files)])


def test_several_characters_get_a_file_set_each(tmp_path, cli):
    lines = [mouth_line(name, n, n / 10, 0.5, V["aa"], V["aa"], 0.0) for name in ("ada", "bob") for n in range(11)]
    lines += [frame_line("eve", n, n / 10, 0.1) for n in range(11)]  # from before the mouth: left out
    result = cli("keys", str(write(tmp_path / "t.jsonl", lines)), "--mouth", "rhubarb", "--out", str(tmp_path / "take"))
    assert result.returncode == 0, result.stderr
    wanted = {f"take-{name}{suffix}" for name in ("ada", "bob") for suffix in rhubarb.SUFFIXES}
    assert {p.name for p in tmp_path.glob("take-*")} == wanted
    assert "(eve: no visemes, left out)" in result.stdout


@pytest.mark.parametrize("args, message", [
    (["--fps", "12"], "from 24 to 100"),
    (["--format", "csv"], "leave out --format"),
    (["--mouth-table", "{missing}"], "cannot read the mouth table"),
    (["--mouth-table", "{bad-json}"], "is not JSON"),
    (["--mouth-table", "{bad-viseme}"], "not a viseme"),
    (["--mouth-table", "{bad-shape}"], "not a Rhubarb shape"),
    (["--out", "-"], "give --out PREFIX"),
    (["--out", "{nowhere}/hi"], "cannot write"),
])
def test_bad_input_gets_status_2_one_line_and_nothing_written(tmp_path, cli, args, message):
    path = take(tmp_path, [(0.2, "aa", 0.5, 0)])
    tables = {"missing": tmp_path / "none.json", "bad-json": tmp_path / "bad.json",
              "bad-viseme": tmp_path / "viseme.json", "bad-shape": tmp_path / "shape.json",
              "nowhere": tmp_path / "no" / "dir"}
    tables["bad-json"].write_text("{nn: H}")
    tables["bad-viseme"].write_text('{"zz": "B"}')
    tables["bad-shape"].write_text('{"nn": "Z"}')
    before = sorted(tmp_path.iterdir())
    args = [a.format(**tables) for a in args]
    out = [] if "--out" in args else ["--out", str(tmp_path / "hi")]
    result = cli("keys", str(path), "--mouth", "rhubarb", *out, *args)
    assert (result.returncode, result.stdout) == (2, ""), result.stderr
    assert message in result.stderr and len(result.stderr.splitlines()) == 1, result.stderr
    assert sorted(tmp_path.iterdir()) == before


def test_a_take_without_visemes_says_so(tmp_path, cli):
    path = frames_csv(tmp_path / "ada-frames.csv", ["0.0,idle,0.1,0.2,0.3,1,0,0,1"], header=BREATH_HEADER)
    result = cli("keys", str(path), "--mouth", "rhubarb", "--out", str(tmp_path / "hi"))
    assert (result.returncode, result.stdout) == (2, "")
    assert "has no visemes" in result.stderr and "ada-frames.csv" in result.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ada-frames.csv"]


@pytest.mark.parametrize("option", ["--mouth-table", "--sound"])
def test_the_rhubarb_options_need_the_mouth(tmp_path, cli, option):
    path = take(tmp_path, [(0.2, "aa", 0.5, 0)])
    result = cli("keys", str(path), option, "x")
    assert result.returncode == 2 and "goes with --mouth rhubarb" in result.stderr
