"""Voices: a bare id or a language resolves to the engine's id; `breather voices` lists them."""

import json
import os
import subprocess
from pathlib import Path

import pytest
from commands import BREATHER

from breather.sidecar.tts import TTSRequestError, Voice, resolve_voice

HERE = Path(__file__).parent
VOICES = [Voice("gmw/en", "English (Great Britain)", ("en-gb", "en")),
          Voice("gmw/en-us", "English (America)", ("en-us", "en")),
          Voice("sit/cmn", "Chinese (Mandarin, latin as English)", ("cmn", "zh-cmn", "zh")),
          Voice("roa/pt-br", "Portuguese (Brazil)", ("pt-br", "pt")),
          Voice("roa/pt", "Portuguese (Portugal)", ("pt", "pt-pt"))]


def breather(*args: str, fakes: bool = False) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(HERE)} if fakes else None
    return subprocess.run([BREATHER, *args], capture_output=True, text=True, timeout=60, env=env)


@pytest.mark.parametrize("asked, expected", [
    ("", ""), ("sit/cmn", "sit/cmn"), ("SIT/CMN", "sit/cmn"),  # the id itself
    ("cmn", "sit/cmn"), ("en-us", "gmw/en-us"),  # the id's last part
    ("zh", "sit/cmn"), ("en-gb", "gmw/en"),  # a language
    ("pt", "roa/pt"),  # a voice whose first language it is, before one that also speaks it
    ("en", "gmw/en"),  # the last part comes before the language
])
def test_a_voice_resolves_by_id_last_part_then_language(asked, expected):
    assert resolve_voice(asked, VOICES) == expected


def test_an_unknown_voice_names_close_matches():
    with pytest.raises(TTSRequestError, match=r"unknown voice 'cmm'; close: cmn"):
        resolve_voice("cmm", VOICES)
    with pytest.raises(TTSRequestError, match=r"unknown voice 'klingon' \("):
        resolve_voice("klingon", VOICES)


def test_voices_prints_id_name_languages_engine_a_line():
    """The exact format sclang's Breather.voices parses (the fake engine names no engine)."""
    result = breather("voices", "--tts-engine", "fake_engines:ScriptedEngine", fakes=True)
    assert result.returncode == 0, result.stderr
    assert result.stdout == "fake/one\tFake One\txx,xx-yy\t\nfake/two\tFake Two\tzz\t\n"


@pytest.mark.tts
def test_voices_of_the_real_espeak_ng():
    plain = breather("voices")
    assert plain.returncode == 0, plain.stderr
    rows = [line.split("\t") for line in plain.stdout.splitlines()]
    assert len(rows) > 50 and all(len(row) == 4 and row[0] and row[2] for row in rows)
    engines = {row[3] for row in rows}
    assert engines == {"espeak-ng", "piper"}, "both engines' voices, each with its engine named"
    assert by_id_of(rows)["piper:en_US-joe-medium"][2].split(",")[0] == "en-us", "the shipped neural voice"
    by_id = {row[0]: row for row in rows}
    assert len(by_id) == len(rows), "ids are unique"
    assert by_id["sit/cmn"][1].startswith("Chinese") and by_id["sit/cmn"][2].split(",")[:1] == ["cmn"]
    assert "zh" in by_id["sit/cmn"][2].split(",") and "en" in by_id["gmw/en"][2].split(",")
    listed = json.loads(breather("voices", "--json").stdout)
    assert [[v["id"], v["name"], ",".join(v["languages"]), v["engine"]] for v in listed] == rows


@pytest.mark.tts
def test_a_bare_espeak_id_is_accepted(tmp_path):
    result = breather("measure", "--cache", str(tmp_path), "--voice", "cmn", "你好")
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)["status"] == "ok"


@pytest.mark.tts
def test_an_unknown_voice_is_one_line_and_status_2(tmp_path):
    result = breather("measure", "--cache", str(tmp_path), "--voice", "cmm", "hello")
    assert result.returncode == 2 and result.stdout == ""
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and "unknown voice 'cmm'" in lines[0] and "cmn" in lines[0], lines


def by_id_of(rows: list[list[str]]) -> dict[str, list[str]]:
    return {row[0]: row for row in rows}


def test_voices_when_the_engine_cannot_start():
    result = breather("voices", "--tts-engine", "fake_engines:BrokenEngine", fakes=True)
    assert result.returncode == 1 and result.stdout == ""
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and "did not start" in lines[0] and "libespeak-ng" in lines[0], lines
