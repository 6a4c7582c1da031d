"""The breather command line: output and bad input, run in this process (conftest's `cli`);
the console script and ``python -m breather`` as real processes, where the process is the point."""

import json
import subprocess
import sys
from pathlib import Path

import pytest
from commands import BREATHER

from breather.offline import batch
from breather.protocol import DEFAULT_LENGTH_UTTERANCE, URGENCY_FACTOR
from breather.sidecar.groups import breath_groups

PASSAGE = Path(__file__).parents[2] / "examples" / "passage.txt"


def run(*args, stdin=b""):
    return subprocess.run([BREATHER, *args], input=stdin, capture_output=True, timeout=60)


def test_the_console_script_reads_stdin_and_exits_with_the_status():
    result = run("parse", "--syllables", "3", "-", stdin=b"One, two; three. Four five six.")
    assert result.returncode == 0 and result.stderr == b""
    assert len(result.stdout.decode().splitlines()) >= 2
    result = run("parse", "-", stdin=b"caf\xe9")
    assert (result.returncode, result.stdout) == (2, b"")
    assert result.stderr.decode().splitlines() == ["breather: standard input is not valid UTF-8 (byte 3)"]


def test_syllables_prints_one_line_per_word(cli):
    result = cli("syllables", "every", "idea", "rhythm", "1999")
    assert result.returncode == 0
    assert result.stdout.splitlines() == ["every\t3", "idea\t3", "rhythm\t2", "1999\t5"]


def test_parse_json_tiles_the_file(cli):
    result = cli("parse", "--json", str(PASSAGE))
    assert result.returncode == 0, result.stderr
    groups = json.loads(result.stdout)
    text = PASSAGE.read_text()
    assert "".join(g["text"] for g in groups) == text
    for g in groups:
        assert set(g) >= {"text", "start", "end", "spoken", "syllables", "break"}
        assert text[g["start"]:g["end"]] == g["text"]
    assert groups[-1]["break"] == "end"


def test_parse_reads_stdin_and_takes_options(cli):
    text = b"One, two; three. Four_ five six seven eight nine ten."
    result = cli("parse", "--json", "--syllables", "3", "--urgency-limit", "10", "--markers", ",;._",
                 "--style", "paper", "-", stdin=text)
    assert result.returncode == 0, result.stderr
    groups = json.loads(result.stdout)
    # The budget is reached at "three."; "," is 12 characters back, past the limit, and
    # ";" is 7 back: ";" outranks ".", which lies right there.
    assert (groups[0]["text"], groups[0]["break"]) == ("One, two; ", ";")
    plain = cli("parse", "--syllables", "3", stdin=text)
    assert len(plain.stdout.splitlines()) >= 2


def test_python_dash_m_is_the_same_command():
    result = subprocess.run([sys.executable, "-m", "breather", "syllables", "hello"], capture_output=True, timeout=60)
    assert result.stdout == b"hello\t2\n"


@pytest.mark.parametrize(
    "args, stdin, message",
    [
        (["parse", "/no/such/file"], b"", "cannot read"),
        (["parse", "-"], b"caf\xe9", "not valid UTF-8"),
        (["parse", "--syllables", "0"], b"x", "positive"),
        (["parse", "--syllables", "-3"], b"x", "positive"),
        (["parse", "--syllables", "many"], b"x", "not a number"),
        (["parse", "--syllables", "nan"], b"x", "positive"),
        (["parse", "--urgency-limit", "-1"], b"x", "zero or a positive"),
        (["parse", "--markers", "x"], b"x", "unknown pause marker"),
        (["parse", "--lang", "xx_YY"], b"x", "no hyphenation dictionary"),
        (["syllables"], b"", "required"),
        (["dance"], b"", "invalid choice"),
        ([], b"", "required"),
    ],
)
def test_bad_input_gets_one_line_and_status_2(cli, args, stdin, message):
    result = cli(*args, stdin=stdin)
    assert result.returncode == 2
    assert result.stdout == ""
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and message in lines[0], lines


def test_a_directory_is_unreadable(cli, tmp_path):
    result = cli("parse", str(tmp_path))
    assert result.returncode == 2 and result.stdout == "" and "cannot read" in result.stderr


def test_parse_defaults_are_the_protocol_budget_and_urgency_rule(cli):
    """The default budget is BreathParams' lengthUtterance (13.94, not 14) and the urgency
    limit URGENCY_FACTOR times it: a "." 28 characters ahead is just out of reach."""
    text = "cat " * 20 + "at. more words here."
    default = json.loads(cli("parse", "--json", "--style", "paper", "-", stdin=text.encode()).stdout)
    expected = breath_groups(text, DEFAULT_LENGTH_UTTERANCE, URGENCY_FACTOR * DEFAULT_LENGTH_UTTERANCE, style="paper")
    assert [(g["start"], g["end"], g["break"]) for g in default] == [(g.start, g.end, g.brk) for g in expected]
    assert default[0]["break"] == "word"
    old = cli("parse", "--json", "--syllables", "14", "--urgency-limit", "28", "-", stdin=text.encode())
    old = json.loads(old.stdout)
    assert old[0]["break"] == "."
    assert f"default {DEFAULT_LENGTH_UTTERANCE:.2f}" in " ".join(cli("parse", "--help").stdout.split())


@pytest.mark.tts
def test_measure_at_the_default_rate_shares_the_render_with_an_explicit_one(cli, tmp_path):
    """The default rate is a float, as a rate from SuperCollider or --rate is: one cache entry."""
    default = cli("measure", "--cache", str(tmp_path), "Hello there.")
    explicit = cli("measure", "--cache", str(tmp_path), "--rate", "175", "Hello there.")
    assert default.returncode == 0 and explicit.returncode == 0, (default.stderr, explicit.stderr)
    assert json.loads(default.stdout)["path"] == json.loads(explicit.stdout)["path"]
    assert len([f for f in tmp_path.glob("**/*.wav") if not f.name.endswith(".mouth.wav")]) == 1


@pytest.mark.parametrize("command", [["render", "FILE", "--out", "OUT"], ["batch", "FILE", "--out", "OUT"],
                                     ["demo", "--text", "Hi.", "--out", "OUT"]])
def test_a_voice_that_is_no_voice_id_is_refused_before_anything_runs(cli, tmp_path, command):
    text = tmp_path / "a.txt"
    text.write_text("Hello.")
    if command[0] == "batch":
        text = tmp_path / "lines.csv"
        text.write_text('id,text\na,"Hello."\n')
    args = [str(text) if a == "FILE" else str(tmp_path / "out") if a == "OUT" else a for a in command]
    done = cli(*args, "--voice", "en; rm -rf /")
    assert done.returncode == 2
    assert "voice" in done.stderr and "not a voice id" in done.stderr + done.stdout
    assert not (tmp_path / "out").exists(), "nothing was made"


def test_batch_says_when_its_speakers_are_nobody(cli, tmp_path, monkeypatch):
    """A speaker column and no --speakers file: one warning line, and the lines get the defaults."""
    lines = tmp_path / "lines.csv"
    lines.write_text('id,text,speaker\na,"Hello.",maria\n')
    monkeypatch.setattr(batch, "run", lambda *args, **kwargs: batch.Summary(1, 1, 0, 0))
    done = cli("batch", str(lines), "--out", str(tmp_path / "out"), "--no-plot")
    assert done.returncode == 0, done.stderr
    assert "names speakers, and no --speakers file" in done.stderr


def readme_synopsis() -> dict[str, str]:
    """The README's command synopsis ("## The command line"): each command's lines, joined."""
    text = (Path(__file__).parents[2] / "README.md").read_text(encoding="utf-8")
    block = text.split("## The command line", 1)[1].split("\n- ", 1)[0]
    synopsis: dict[str, str] = {}
    command = None
    for line in block.splitlines():
        words = line.split()
        if words[:1] == [".venv/bin/breather"]:
            command = words[1]
            synopsis[command] = synopsis.get(command, "") + " " + line
        elif words and command and line.startswith("     "):
            synopsis[command] += " " + line
    return synopsis


def test_the_readme_synopsis_gives_every_command_and_option():
    """Every subcommand of the parser and each of its options appear in the README's synopsis, so
    that the two cannot drift apart."""
    import argparse
    import re

    from breather.cli import build_parser

    [commands] = [a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction)]
    synopsis = readme_synopsis()
    missing = []
    for name, parser in commands.choices.items():
        if name not in synopsis:
            missing.append(name)
            continue
        for action in parser._actions:
            for option in action.option_strings:
                if option.startswith("--") and option != "--help" and not re.search(
                        re.escape(option) + r"(?![\w-])", synopsis[name]):
                    missing.append(f"{name} {option}")
    assert not missing, f"not in the README's synopsis: {', '.join(missing)}"
