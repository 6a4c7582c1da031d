"""Dialogue scripts, rendered offline as one take with a stem per character (``breather render --dialogue``).

A script is UTF-8 text, one item a line::

    # a comment
    @ada preset=calm seed=3
    @bob preset=elderly voice=en-gb style=reading capacityLung=80
    ada: Are you coming?
    bob: In a minute. Where to: the station?

- Blank lines and lines whose first non-blank character is ``#`` are ignored.
- ``NAME: text`` is a turn. NAME is a character's name: a letter, then letters, digits or
  ``_``, at most 40 (it names files). The first colon ends the name, so the text may hold
  colons. A turn is one line: a line that is neither a turn nor a cast line is an error, with
  its number (a long speech is several turns of the same character, which go on one after
  another as one character's groups do).
- ``@NAME key=value ...`` casts a character: ``preset``, ``style``, ``seed``, ``voice`` (an
  engine voice, as ``breather voices`` lists them) and any BreathParams parameter by name,
  as ``breather batch`` takes them. A character without a cast line gets the command line's
  ``--preset``, ``--style``, ``--seed`` and ``--set``; a cast line's keys override those.
  Casting a character that never speaks is an error (most often a misspelt name).
- Names are case-sensitive, but two names that differ only in case are an error (their
  files would clash on a case-insensitive disk).
- An error about a line begins ``FILE, line N:``; one in a cast line's settings says so too,
  those that only sclang can find (an unknown preset or parameter) included: the cast file
  dialogue.scd reads gives each character's file and line.

The turns are timed as ``Breather.converse`` times them live (BreatherConversation's rule,
in sclang): each answer's speech begins ``answerGap`` after the end of the turn before, its
in-breath in the gap. BreatherDialogue renders every character on its own pair of channels;
this module then writes, for a script ``NAME.txt``: ``NAME.wav`` (the mix, 16-bit, the stems'
sum), and for each character C ``NAME-C.wav`` (its stem: its speech and breaths
alone, 24-bit), ``NAME-C-frames.csv``, ``NAME-C-breaths.json`` (each group with its ``turn``),
``NAME-C-stats.json`` and ``NAME-C.png``, as a take of one text has them; and
``NAME-dialogue.json``, the report: the cast, and each turn's character, text, line of the
script, groups and times.
"""

from __future__ import annotations

import json
import re
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import soundfile

from breather.offline import batch, report, takefiles, takes
from breather.offline.plotting import PLOT_MISSING, can_plot
from breather.offline.progress import Progress
from breather.protocol import DEFAULT_SEED, DEFAULT_STYLE, spoken_by
from breather.sidecar import tts

# A character's name: it names the character's files, so it is kept to safe characters.
NAME_PATTERN = re.compile(r"[A-Za-z][A-Za-z0-9_]{0,39}")
# The keys of a cast line that are not BreathParams parameters.
CAST_KEYS = ("preset", "style", "seed", "voice")
REPORT_SUFFIX = "-dialogue.json"
# The stems' samples: 24-bit, as film and game pipelines take stems, and not float, whose WAV
# files carry a time stamp (libsndfile's PEAK chunk): the same script, the same bytes.
STEM_SUBTYPE = "PCM_24"


class ScriptError(ValueError):
    """A dialogue script that cannot be rendered; the message names the file and line."""


@dataclass(frozen=True)
class Character:
    name: str
    preset: str = "neutral"
    style: str = DEFAULT_STYLE
    seed: int = DEFAULT_SEED
    voice: str = ""
    settings: list[tuple[str, float]] = field(default_factory=list)

    def cast_row(self, where: str) -> str:
        """The character's line of dialogue.scd's $BREATHER_CAST; `where` (Script.where) starts
        the message of an error in its settings that only sclang can find."""
        return "\t".join([self.name, self.preset, self.style, str(self.seed), self.voice,
                          takes.settings_text(self.settings), re.sub(r"[\t\r\n]", " ", where)]) + "\n"


@dataclass(frozen=True)
class Turn:
    line: int  # its line in the script
    name: str
    text: str


@dataclass(frozen=True)
class Script:
    turns: list[Turn]
    cast: dict[str, Character]  # every character who speaks, in the order they first do
    source: str = ""  # the script's file
    cast_at: dict[str, int] = field(default_factory=dict)  # the line of each cast line, by name

    def where(self, name: str) -> str:
        """Where a character's settings come from, to begin an error about them."""
        return where_cast(self.source, name, self.cast_at.get(name, 0))

    def lines_of(self, name: str) -> list[Turn]:
        return [turn for turn in self.turns if turn.name == name]

    def text_of(self, name: str) -> str:
        """A character's turns joined by line breaks: the text its timeline's offsets point into."""
        return "\n".join(turn.text for turn in self.lines_of(name))


def parse_script(text: str, source: str, defaults: Character) -> Script:
    """The turns and cast of a script (the module's words), the cast's settings on top of
    `defaults`; ScriptError for anything that cannot be rendered."""
    turns: list[Turn] = []
    cast_lines: dict[str, tuple[int, dict[str, str]]] = {}
    for number, raw in enumerate(text.splitlines(), 1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        where = f"{source}, line {number}"
        if line.startswith("@"):
            name, *pairs = line[1:].split()
            _check_name(name or "", where)
            if name in cast_lines:
                raise ScriptError(f"{where}: {name} is cast twice (first on line {cast_lines[name][0]})")
            cast_lines[name] = (number, _pairs(pairs, where))
            continue
        name, colon, said = line.partition(":")
        if not colon:
            raise ScriptError(f"{where}: not NAME: text, @NAME key=value or a # comment: {line[:60]!r}")
        _check_name(name.strip(), where)
        if not said.strip():
            raise ScriptError(f"{where}: {name.strip()} says nothing")
        turns.append(Turn(number, name.strip(), said.strip()))
    if not turns:
        raise ScriptError(f"{source} holds no turns (lines of NAME: text)")
    names = list(dict.fromkeys(turn.name for turn in turns))
    for name, (number, _) in cast_lines.items():
        if name not in names:
            raise ScriptError(f"{source}, line {number}: {name} is cast but never speaks")
    folded: dict[str, str] = {}
    for name in names:
        other = folded.setdefault(name.lower(), name)
        if other != name:
            first = next(turn.line for turn in turns if turn.name == name)
            raise ScriptError(f"{source}, line {first}: {name} and {other} differ only in case")
    cast = {name: _character(name, defaults, source, *cast_lines.get(name, (0, {}))) for name in names}
    return Script(turns, cast, source, {name: number for name, (number, _) in cast_lines.items()})


def where_cast(source: str, name: str, number: int) -> str:
    """`source`, its line `number` and `name`, or for a character without a cast line (`number`
    0), the command line that gave its settings."""
    if number:
        return f"{source}, line {number}: {name}"
    return f"{source}: {name} (not cast: the command line's settings)"


def _check_name(name: str, where: str) -> None:
    if not NAME_PATTERN.fullmatch(name):
        raise ScriptError(f"{where}: {name[:40]!r} is not a character name (a letter, then letters, digits or _; "
                          "at most 40)")


def _pairs(pairs: Sequence[str], where: str) -> dict[str, str]:
    found: dict[str, str] = {}
    for pair in pairs:
        key, equals, value = pair.partition("=")
        if not equals or not key or not value:
            raise ScriptError(f"{where}: {pair[:40]!r} is not key=value")
        if key in found:
            raise ScriptError(f"{where}: {key} is given twice")
        found[key] = value
    return found


def _character(name: str, defaults: Character, source: str, number: int, pairs: dict[str, str]) -> Character:
    merged: dict[str, Any] = {"preset": defaults.preset, "style": defaults.style, "seed": str(defaults.seed),
                              **dict(defaults.settings), **pairs}
    try:
        preset, style, seed, settings = batch.check_settings(merged, CAST_KEYS)
        voice = merged.get("voice", defaults.voice)
        tts.VoiceSettings(voice=voice).check()
    except ValueError as error:
        raise ScriptError(f"{where_cast(source, name, number)}: {error}") from None
    return Character(name, preset, style, seed, voice, settings)


def check_voices(script: Script, engine: str = tts.LISTING_ENGINE) -> None:
    """ScriptError for a cast voice the TTS engine does not have (the sidecar would say the
    turn without it, with estimated times and no sound); TTSError when the engine fails."""
    cast = [c for c in script.cast.values() if c.voice]
    if not cast:
        return
    worker = tts.TTSWorker(engine)
    try:
        for character in cast:
            try:
                tts.resolve_voice(character.voice, worker.voices)
            except tts.TTSRequestError as error:
                raise ScriptError(f"{script.where(character.name)}: {error}") from None
    finally:
        worker.close()


def render(script: Script, name: str, out: Path, breath_sounds: Path | None = None, plot: bool = True,
           progress: Progress | None = None) -> list[Path]:
    """Render `script` as one take into `out` (the module's words); returns the files'
    paths. Nothing is moved into `out` unless everything worked; TakeError says what failed."""
    if plot and not can_plot():
        raise takes.TakeError(PLOT_MISSING)
    takes.find_sc_dir()
    with takes.work_folder(out, "dialogue") as work:
        turns = []
        for i, turn in enumerate(script.turns):
            path = work / f"turn-{i}.txt"
            path.write_bytes(turn.text.encode("utf-8"))
            turns.append(f"{turn.name}\t{path}\n")
        (work / "turns.tsv").write_text("".join(turns), encoding="utf-8")
        cast = "".join(c.cast_row(script.where(c.name)) for c in script.cast.values())
        (work / "cast.tsv").write_text(cast, encoding="utf-8")
        port = takes.free_port()
        env = {"BREATHER_TURNS": str(work / "turns.tsv"), "BREATHER_CAST": str(work / "cast.tsv"),
               "BREATHER_SIDECAR_PORT": str(port), "BREATHER_BREATH_SOUNDS": str(breath_sounds or "")}
        size = sum(len(turn.text.encode("utf-8")) for turn in script.turns)
        takes.run_with_sidecar("dialogue.scd", env, work, port, limit=600 + size / 20, sizes=[size], plot=plot,
                               progress=progress)
        if progress is not None:
            progress.phase(f"writing {name}")
        try:
            files = _finish(work, script, name, plot)
        except takefiles.ReportError as error:
            raise takes.TakeError(f"the render is incomplete: {error}") from None
        except OSError as error:  # a full disk, most likely
            raise takes.TakeError(f"cannot write the take into {out}: {error.strerror or error}", 2) from None
        placed = []
        for path in files:
            target = out / path.name
            path.replace(target)
            placed.append(target)
        return placed


def _finish(work: Path, script: Script, name: str, plot: bool) -> list[Path]:
    names = list(script.cast)
    stems = [work / f"{name}-{c}.stem.wav" for c in names]
    mix = work / f"{name}.wav"
    _split_stems(work / "stems.wav", mix, stems)
    files = [mix]
    report_turns: list[dict[str, Any]] = [
        {"turn": i, "line": turn.line, "character": turn.name, "text": turn.text, "groups": []}
        for i, turn in enumerate(script.turns)]
    for c, stem in zip(names, stems, strict=True):
        folder = work / c
        audio = takefiles.Sound(path=stem, channels=2)
        frames = takefiles.FramesFile(folder / "frames", audio.seconds, takefiles.frame_rate(folder / takes.INFO_FILE))
        groups = takefiles.breaths(script.text_of(c), takefiles.read_timeline(folder / "timeline.tsv"))
        own = [i for i, turn in enumerate(script.turns) if turn.name == c]
        starts = np.cumsum([0] + [len(script.turns[i].text) + 1 for i in own])  # where each turn begins in the text
        for k, group in enumerate(groups):
            turn = own[int(np.searchsorted(starts, group["start"], side="right")) - 1]
            group["turn"] = turn
            report_turns[turn]["groups"].append({"character_group": k, **{key: group[key] for key in (
                "text", "inspiration_start", "inspiration_end", "speech_start", "speech_end")}})
        take = takefiles.Take(f"{name}-{c}", audio, frames, groups, spoken_by(script.cast[c].voice))
        files += report.write_take(work, take, sound=stem, plot_it=plot)
    for entry in report_turns:
        spoken = entry["groups"]
        entry["speech_start"] = spoken[0]["speech_start"] if spoken else None
        entry["speech_end"] = spoken[-1]["speech_end"] if spoken else None
    document = {"take": name, "cast": {c: asdict(script.cast[c]) for c in names}, "turns": report_turns}
    path = work / f"{name}{REPORT_SUFFIX}"
    path.write_text(json.dumps(document, ensure_ascii=False, indent=1) + "\n", encoding="utf-8")
    return files + [path]


def _split_stems(source: Path, mix: Path, stems: list[Path]) -> None:
    """From BreatherDialogue's stems.wav (two float channels a character), each character's
    stem (24-bit stereo) and the mix (their sum, 16-bit and clipped), a block at a time."""
    with soundfile.SoundFile(str(source)) as sound:
        if sound.channels != 2 * len(stems):
            raise takefiles.ReportError(f"{source} has {sound.channels} channels, not {2 * len(stems)}")
        rate = sound.samplerate
        outs = [soundfile.SoundFile(str(p), "w", samplerate=rate, channels=2, subtype=STEM_SUBTYPE, format="WAV")
                for p in stems]
        try:
            with soundfile.SoundFile(str(mix), "w", samplerate=rate, channels=2, subtype="PCM_16",
                                     format="WAV") as mixed:
                for block in sound.blocks(takefiles.BLOCK_FRAMES, dtype="float32", always_2d=True):
                    pairs = block.reshape(len(block), len(stems), 2)
                    for k, f in enumerate(outs):
                        f.write(pairs[:, k, :])
                    mixed.write(np.clip(pairs.sum(axis=1, dtype=np.float32), -1, 1))
        finally:
            for f in outs:
                f.close()
