"""Keys of the mouth (breather.clients.keys with a take's jaw, viseme, visemeNext and visemeBlend): the jaw and
the blend interpolated, the visemes held; takes from before the mouth keyed as before; bad mouths refused."""

from __future__ import annotations

import csv
import io
import json

import pytest
from test_keys import HEADER, frame_line, write

from breather import protocol
from breather.clients import keys

BREATH_HEADER = ",".join(keys.BREATH_FRAME_COLUMNS)
MOUTH_HEADER = ",".join(protocol.FRAME_COLUMNS)


def csv_row(time, jaw=0.0, viseme=0, next_=None, blend=0.0, mouth=0.0, state="expiration", frame=1):
    next_ = viseme if next_ is None else next_
    return f"{time:.6f},{state},0.1,0.2,0.3,1.0,0.0,{mouth:.6f},{frame},{jaw:.6f},{viseme},{next_},{blend:.6f}"


def frames_csv(path, rows, header=MOUTH_HEADER):
    path.write_text("\n".join([header, *rows]) + "\n")
    return path


def mouth_line(name, counter, tag, jaw, viseme, next_, blend, **values):
    record = json.loads(frame_line(name, counter, tag, 0.1, **values))
    record.update(jaw=jaw, viseme=float(viseme), visemeNext=float(next_), visemeBlend=blend)
    return json.dumps(record)


def test_the_mouth_values_are_the_protocols():
    assert protocol.MIRROR_VALUES[protocol.MIRROR_VALUES.index("state") + 1:] == keys.MOUTH_VALUES
    assert protocol.FRAME_COLUMNS == keys.BREATH_FRAME_COLUMNS + keys.MOUTH_VALUES
    assert len(protocol.VISEMES) == 15 and protocol.VISEMES[0] == "sil" and protocol.VISEMES[10] == "aa"
    assert set(keys.MOUTH_VALUES) == set(keys.MOUTH_INTERPOLATED) | set(keys.MOUTH_HELD)


def test_jaw_and_blend_are_interpolated_and_the_visemes_held(tmp_path):
    path = frames_csv(tmp_path / "ada-frames.csv", [
        csv_row(0.0, jaw=0.0, viseme=10, next_=12, blend=0.0, frame=1),
        csv_row(0.1, jaw=1.0, viseme=12, next_=14, blend=1.0, frame=2)])
    doc = keys.keyframes(keys.read_take(path), fps=40)
    ada = doc["characters"]["ada"]["keys"]
    assert [k["jaw"] for k in ada] == pytest.approx([0.0, 0.25, 0.5, 0.75, 1.0])
    assert [k["visemeBlend"] for k in ada] == pytest.approx([0.0, 0.25, 0.5, 0.75, 1.0])
    assert [(k["viseme"], k["visemeNext"]) for k in ada] == [(10, 12)] * 4 + [(12, 14)]
    assert doc["values"] == [*keys.VALUES, *keys.MOUTH_VALUES] and doc["visemes"] == list(protocol.VISEMES)
    assert list(ada[0])[-4:] == list(keys.MOUTH_VALUES)


def test_a_recording_carries_the_mouth_too(tmp_path):
    lines = [HEADER, mouth_line("ada", 1, 5.0, 0.2, 1, 10, 0.0), mouth_line("ada", 2, 5.5, 0.6, 10, 11, 0.5),
             mouth_line("ada", 3, 6.0, 0.4, 11, 11, 0.0)]
    ada = keys.keyframes(keys.read_take(write(tmp_path / "t.jsonl", lines)), fps=4)["characters"]["ada"]["keys"]
    assert [(k["viseme"], k["visemeNext"]) for k in ada] == [(1, 10), (1, 10), (10, 11), (10, 11), (11, 11)]
    assert [k["jaw"] for k in ada] == pytest.approx([0.2, 0.4, 0.6, 0.5, 0.4])


def test_a_take_from_before_the_mouth_gives_the_keys_it_gave(tmp_path):
    path = frames_csv(tmp_path / "ada-frames.csv", ["0.0,idle,0.1,0.2,0.3,1,0,0,1", "1.0,idle,0.2,0.2,0.3,1,0,0,2"],
                      header=BREATH_HEADER)
    doc = keys.keyframes(keys.read_take(path), fps=2)
    assert doc["values"] == list(keys.VALUES) and "visemes" not in doc and not keys.has_mouth(doc)
    assert all("jaw" not in k and "viseme" not in k for k in doc["characters"]["ada"]["keys"])
    assert keys.to_csv(doc).splitlines()[0] == ",".join(keys.CSV_COLUMNS)


def test_csv_and_json_say_the_same_with_the_mouth(tmp_path):
    rows = [csv_row(n / 60, jaw=(n % 7) / 7, viseme=n % 15, next_=(n + 1) % 15, blend=(n % 5) / 5, frame=n)
            for n in range(60)]
    doc = keys.keyframes(keys.read_take(frames_csv(tmp_path / "ada-frames.csv", rows)), fps=24)
    assert json.loads(keys.to_json(doc)) == doc
    table = list(csv.DictReader(io.StringIO(keys.to_csv(doc))))
    assert list(table[0]) == keys.CSV_COLUMNS + list(keys.MOUTH_VALUES)
    for row, key in zip(table, doc["characters"]["ada"]["keys"], strict=True):
        assert (int(row["viseme"]), int(row["visemeNext"])) == (key["viseme"], key["visemeNext"])
        assert float(row["jaw"]) == pytest.approx(key["jaw"], abs=1e-6)
        assert float(row["visemeBlend"]) == pytest.approx(key["visemeBlend"], abs=1e-6)


def test_a_character_without_the_mouth_has_empty_mouth_cells(tmp_path):
    lines = [mouth_line("ada", 1, 1.0, 0.5, 10, 10, 0.0), mouth_line("ada", 2, 2.0, 0.5, 10, 10, 0.0),
             frame_line("bob", 1, 1.0, 0.1), frame_line("bob", 2, 2.0, 0.1)]
    doc = keys.keyframes(keys.read_take(write(tmp_path / "t.jsonl", lines)), fps=1)
    rows = list(csv.DictReader(io.StringIO(keys.to_csv(doc))))
    assert [(r["character"], r["viseme"]) for r in rows] == [("ada", "10"), ("ada", "10"), ("bob", ""), ("bob", "")]


BAD_MOUTHS = [
    ("mixed.jsonl", [mouth_line("ada", 1, 1.0, 0.5, 10, 10, 0.0), frame_line("ada", 2, 2.0, 0.1)],
     "line 2: a frame without the mouth values"),
    ("mixed2.jsonl", [frame_line("ada", 1, 1.0, 0.1), mouth_line("ada", 2, 2.0, 0.5, 10, 10, 0.0)],
     "line 2: a frame with the mouth values"),
    ("part.jsonl", [json.dumps({**json.loads(frame_line("ada", 1, 1.0, 0.1)), "jaw": 0.3})],
     "with jaw but without viseme, visemeNext, visemeBlend"),
    ("range.jsonl", [mouth_line("ada", 1, 1.0, 0.5, 15, 10, 0.0)], "viseme 15.0 is not a viseme index 0..14"),
    ("half.jsonl", [mouth_line("ada", 1, 1.0, 0.5, 2.5, 10, 0.0)], "viseme 2.5 is not a viseme index"),
    ("nan.jsonl", [mouth_line("ada", 1, 1.0, 0.5, 1, 1, 0.0).replace('"jaw": 0.5', '"jaw": NaN')],
     "jaw is not a finite number"),
]


@pytest.mark.parametrize("name, lines, message", BAD_MOUTHS, ids=[b[0] for b in BAD_MOUTHS])
def test_a_bad_mouth_gets_status_2_and_one_line(tmp_path, cli, name, lines, message):
    path = write(tmp_path / name, lines)
    result = cli("keys", str(path))
    assert (result.returncode, result.stdout) == (2, ""), result.stderr
    assert message in result.stderr and len(result.stderr.splitlines()) == 1, result.stderr


def test_a_bad_viseme_cell_of_a_csv_names_its_line(tmp_path, cli):
    path = frames_csv(tmp_path / "ada-frames.csv", [csv_row(0.0, viseme=3), csv_row(0.1).replace(",0,0,", ",x,0,")])
    result = cli("keys", str(path))
    assert result.returncode == 2 and "line 3" in result.stderr, result.stderr
