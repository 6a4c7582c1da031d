"""Dialogue renders (``breather render --dialogue``): one take of three characters, a stem each.

The renders run the real sclang, scsynth in NRT mode and the real sidecar with TTS. The
timing is checked against BreatherConversation's answerGap, read from its class file (the
one place it lives), and against the take's own frames and stems, not against numbers
written down here.
"""

from __future__ import annotations

import csv
import itertools
import json
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import soundfile
from commands import breather

from breather.offline import dialogue
from breather.protocol import DEFAULT_FRAME_RATE

ROOT = Path(__file__).parents[2]
BLOCK = 64 / 48000  # BreatherRender's control block: every event is moved to one
FRAME = 1 / DEFAULT_FRAME_RATE  # BreatherDialogue's frameRate
SCRIPT = """\
# Three characters; the last speaks twice in a row.
@ada preset=calm seed=3
@bob preset=elderly seed=7 capacityLung=80
@cy voice=en-gb-x-rp
ada: Are you coming? The train leaves at nine: we cannot wait.
bob: In a minute. I cannot find my hat, and it is raining again.
ada: It is on your head.

cy: You two are hopeless; the café is shut.
cy: Come on, both of you.
"""
# A turn of the script, read here on its own terms: NAME: text.
TURN = re.compile(r"^([A-Za-z]\w*):\s*(.+)$")


def script_turns() -> list[tuple[str, str]]:
    return [(m.group(1), m.group(2).strip()) for line in SCRIPT.splitlines() if (m := TURN.match(line))]


@pytest.fixture(scope="module")
def script_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("script") / "scene.txt"
    path.write_text(SCRIPT)
    return path


@pytest.fixture(scope="module")
def take(script_file: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("dialogue")
    result = breather("render", "--dialogue", str(script_file), "--out", str(out))
    assert result.returncode == 0, result.stderr
    return out


def report(take: Path) -> dict[str, Any]:
    loaded: dict[str, Any] = json.loads((take / "scene-dialogue.json").read_text())
    return loaded


def frames(take: Path, name: str) -> list[dict[str, str]]:
    with open(take / f"scene-{name}-frames.csv", newline="") as f:
        return list(csv.DictReader(f))


@pytest.mark.sclang
@pytest.mark.tts
def test_the_take_has_a_stem_per_character(take):
    names = ["ada", "bob", "cy"]
    per = [f"scene-{n}{suffix}" for n in names for suffix in (".wav", "-frames.csv", "-breaths.json", "-stats.json",
                                                               ".png")]
    assert sorted(p.name for p in take.iterdir()) == sorted(["scene.wav", "scene-dialogue.json", *per])
    assert list(report(take)["cast"]) == names, "in the order they first speak"
    cast = report(take)["cast"]
    assert (cast["ada"]["preset"], cast["ada"]["seed"]) == ("calm", 3)
    assert cast["bob"]["settings"] == [["capacityLung", 80.0]] and cast["cy"]["voice"] == "en-gb-x-rp"


@pytest.mark.sclang
@pytest.mark.tts
def test_the_stems_sum_to_the_mix(take):
    mix, rate = soundfile.read(str(take / "scene.wav"), dtype="float64", always_2d=True)
    assert soundfile.info(str(take / "scene.wav")).subtype == "PCM_16"
    total = np.zeros_like(mix)
    for name in report(take)["cast"]:
        stem, stem_rate = soundfile.read(str(take / f"scene-{name}.wav"), dtype="float64", always_2d=True)
        assert stem_rate == rate and stem.shape == mix.shape
        assert np.abs(stem).max() > 0.05, f"{name}'s stem is not silent"
        total += stem
    worst = np.abs(np.clip(total, -1, 1) - mix).max()
    print(f"stems against the mix: at most {worst * 32768:.2f} of a 16-bit step apart")
    assert worst <= 1.5 / 32768, "the mix is the stems' sum, to its 16-bit rounding"


@pytest.mark.sclang
@pytest.mark.tts
def test_each_character_speaks_in_its_own_turns_in_order(take):
    turns = report(take)["turns"]
    assert [(t["character"], t["text"]) for t in turns] == script_turns()
    for before, turn in itertools.pairwise(turns):
        assert turn["speech_start"] >= before["speech_end"], "no turn talks over the one before"
    for name in report(take)["cast"]:
        stem, rate = soundfile.read(str(take / f"scene-{name}.wav"), dtype="float32", always_2d=True)
        breaths = json.loads((take / f"scene-{name}-breaths.json").read_text())
        assert [b["turn"] for b in breaths] == sorted(b["turn"] for b in breaths)
        assert {b["turn"] for b in breaths} == {t["turn"] for t in turns if t["character"] == name}
        # The stem sounds in its own breaths and speech only: silent everywhere else.
        heard = np.zeros(len(stem), bool)
        for b in breaths:
            heard[round(b["inspiration_start"] * rate):round((b["speech_end"] + 0.1) * rate)] = True
            speech = stem[round(b["speech_start"] * rate):round(b["speech_end"] * rate)]
            assert np.abs(speech).max() > 0.05, (name, b["text"])
        assert np.abs(stem[~heard]).max(initial=0) == 0, f"{name}'s stem holds nothing of the others"


@pytest.mark.sclang
@pytest.mark.tts
def test_the_answerer_breathes_in_in_the_gap(take, facts):
    gap = facts["answerGap"]  # BreatherConversation's
    turns = report(take)["turns"]
    for before, turn in itertools.pairwise(turns):
        first = turn["groups"][0]
        assert first["inspiration_start"] < first["inspiration_end"] == turn["speech_start"]
        if turn["character"] == before["character"]:
            # Going on from one's own turn: the next breath comes after one's own speech.
            assert first["inspiration_start"] >= before["speech_end"]
            continue
        waited = turn["speech_start"] - before["speech_end"]
        assert abs(waited - gap) <= BLOCK, (turn["text"], waited)
        # The in-breath fills the end of the gap, in the answerer's frames: inspiration, the lung rising.
        rows = [r for r in frames(take, turn["character"])
                if first["inspiration_start"] + FRAME < float(r["time"]) < first["inspiration_end"] - FRAME]
        assert rows and all(r["state"] == "inspiration" for r in rows), turn["text"]
        assert float(rows[-1]["lung"]) > float(rows[0]["lung"])
        quiet = [r for r in frames(take, turn["character"])
                 if before["speech_start"] + FRAME < float(r["time"]) < min(first["inspiration_start"],
                                                                             before["speech_end"]) - FRAME]
        assert all(r["state"] == "idle" for r in quiet), "the answerer listens while the other speaks"


@pytest.mark.sclang
@pytest.mark.tts
def test_no_word_is_lost_or_spoken_twice(take):
    turns = report(take)["turns"]
    for turn in turns:
        assert "".join(g["text"] for g in turn["groups"]).split() == turn["text"].split()
    spoken = [w for name in report(take)["cast"]
              for b in json.loads((take / f"scene-{name}-breaths.json").read_text()) for w in b["text"].split()]
    said = [w for _, text in script_turns() for w in text.split()]
    assert sorted(spoken) == sorted(said) and len(spoken) == len(said)


@pytest.mark.sclang
@pytest.mark.tts
def test_a_dialogue_renders_the_same_twice(script_file, take, tmp_path):
    again = tmp_path / "again"
    result = breather("render", "--dialogue", str(script_file), "--out", str(again), "--no-plot")
    assert result.returncode == 0, result.stderr
    for path in sorted(take.iterdir()):
        if path.suffix != ".png":
            assert (again / path.name).read_bytes() == path.read_bytes(), path.name


@pytest.mark.sclang
@pytest.mark.tts
def test_each_character_breathes_by_its_own_settings(take, tmp_path):
    """Another cast line for ada changes ada's breaths and leaves bob's and cy's as they were."""
    path = tmp_path / "scene.txt"
    path.write_text(SCRIPT.replace("@ada preset=calm seed=3", "@ada preset=anxious seed=11"))
    out = tmp_path / "recast"
    result = breather("render", "--dialogue", str(path), "--out", str(out), "--no-plot")
    assert result.returncode == 0, result.stderr

    def shapes(folder: Path, name: str) -> list[tuple[float, float]]:
        breaths = json.loads((folder / f"scene-{name}-breaths.json").read_text())
        return [(round(b["inspiration_end"] - b["inspiration_start"], 4), round(b["speech_end"] - b["speech_start"], 4))
                for b in breaths]

    assert shapes(out, "ada") != shapes(take, "ada"), "ada's cast line reaches her breaths"
    for name in ("bob", "cy"):
        assert shapes(out, name) == shapes(take, name), f"{name}'s breaths are his own"


# The parameters are BreathParams' to check (sclang's), the voices the engine's to list.
@pytest.mark.parametrize("case", ["no name", "empty", pytest.param("unknown preset", marks=pytest.mark.sclang),
                                  "bad name", "says nothing", "cast but silent",
                                  pytest.param("unknown parameter", marks=pytest.mark.sclang), "not a number",
                                  "bad voice",
                                  pytest.param("unknown voice", marks=pytest.mark.tts), "case", "with stems",
                                  pytest.param("uncast preset", marks=pytest.mark.sclang)])
def test_bad_scripts_fail_cleanly(case, tmp_path):
    script, message, extra = {
        "no name": ("ada: Hello.\nand then she left\n", "bad.txt, line 2: not NAME: text", []),
        "empty": ("# nothing here\n\n", "holds no turns", []),
        "unknown preset": ("@ada preset=grumpy\nada: Hello.\n", "bad.txt, line 1: ada: BreathParams: unknown preset",
                           []),
        "bad name": ("Dr. Who: Hello.\n", "bad.txt, line 1: 'Dr. Who' is not a character name", []),
        "says nothing": ("ada:   \n", "bad.txt, line 1: ada says nothing", []),
        "cast but silent": ("@bob preset=calm\nada: Hello.\n", "bad.txt, line 1: bob is cast but never speaks", []),
        "unknown parameter": ("\n@ada lungCapacity=80\nada: Hello.\n",
                              "bad.txt, line 2: ada: BreathParams: unknown parameter 'lungCapacity'", []),
        "not a number": ("@ada capacityLung=abc\nada: Hello.\n", "bad.txt, line 1: ada: capacityLung: 'abc' is not",
                         []),
        "bad voice": ("@ada voice=en;rm\nada: Hello.\n", "bad.txt, line 1: ada: voice 'en;rm' is not a voice id",
                      []),
        "unknown voice": ("@ada voice=xx-nope\nada: Hello.\n", "bad.txt, line 1: ada: unknown voice 'xx-nope'", []),
        "case": ("ada: Hello.\nAda: Hi.\n", "bad.txt, line 2: Ada and ada differ only in case", []),
        "with stems": ("ada: Hello.\n", "--stems is for takes of one text", ["--stems"]),
        "uncast preset": ("ada: Hello.\n", "bad.txt: ada (not cast: the command line's settings): BreathParams: "
                          "unknown preset", ["--preset", "grumpy"]),
    }[case]
    path = tmp_path / "bad.txt"
    path.write_text(script)
    out = tmp_path / "out"
    result = breather("render", "--dialogue", str(path), "--out", str(out), *extra)
    assert result.returncode == 2, (result.returncode, result.stderr)
    assert result.stdout == "" and "Traceback" not in result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("breather: ") and message in lines[0], lines
    assert not out.exists(), "no partial files, and no folder made for them"


def test_the_script_format():
    defaults = dialogue.Character("", preset="loud", seed=5, settings=[("capacityLung", 70.0)])
    script = dialogue.parse_script("  # a comment\n@bob seed=9 capacityLung=90\n\nada: Time: nine.\nbob: Yes.\n",
                                   "s.txt", defaults)
    assert [(t.line, t.name, t.text) for t in script.turns] == [(4, "ada", "Time: nine."), (5, "bob", "Yes.")]
    assert script.cast["ada"] == dialogue.Character("ada", "loud", "reading", 5, "", [("capacityLung", 70.0)])
    assert script.cast["bob"] == dialogue.Character("bob", "loud", "reading", 9, "", [("capacityLung", 90.0)])
    with pytest.raises(dialogue.ScriptError, match="s.txt, line 2: ada and Ada differ only in case"):
        dialogue.parse_script("Ada: One.\nada: Two.\n", "s.txt", defaults)
    with pytest.raises(dialogue.ScriptError, match="s.txt, line 2: ada is cast twice"):
        dialogue.parse_script("@ada seed=1\n@ada seed=2\nada: One.\n", "s.txt", defaults)
    with pytest.raises(dialogue.ScriptError, match=r"s.txt, line 1: ada: seed '-1'"):
        dialogue.parse_script("@ada seed=-1\nada: One.\n", "s.txt", defaults)
