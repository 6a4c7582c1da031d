"""Rhubarb Lip Sync's mouth shapes from a take's visemes: ``breather keys TAKE --mouth rhubarb``.

Rhubarb Lip Sync (github.com/DanielSWolf/rhubarb-lip-sync) is the de-facto mouth of 2D animation:
nine drawn shapes, A closed (P B M), B slightly open, teeth together (most consonants, EE), C open
(EH, AE), D wide open (AA), E slightly rounded (AO, ER), F puckered (UW, OW, W), G upper teeth on
the lower lip (F V), H tongue up (long L) and X at rest. Moho, OpenToonz, Spine and After Effects
scripts import its files; this module writes Breather's mouth in the same files, so they import it.

A take's frames carry the Oculus viseme (``protocol.VISEMES``), the one it blends into and the
weight of that one, the jaw's opening, and the breath's own ``mouth`` opening. On Rhubarb's own
timeline, centiseconds from the take's first frame (key 0 of ``breather keys``), each centisecond
gets a shape:

1. The dominant viseme: ``visemeNext`` where ``visemeBlend`` is over DOMINANT_BLEND, else ``viseme``.
2. Each run of one dominant viseme is one shape, from the table (VISEME_SHAPES, or the user's);
   a C whose jaw opens at least WIDE_JAW in the run is D (Rhubarb's AH: C when quick, D when full).
3. A pause (``sil``) is the breath's mouth: C where ``mouth`` is at least BREATH_WIDE, B where it is
   at least BREATH_OPEN, else the table's shape of ``sil`` (X). A pause shorter than SHORT_PAUSE
   between two shapes holds the one before (Rhubarb's pause rule: the mouth does not snap shut
   between words).
4. No flicker: a shape shorter than one frame at ``fps`` gives its time to the one before it (the
   first to the one after), as Rhubarb's ``.dat`` export drops a cue that starts in the frame of
   the one before. Rhubarb's own cues are never shorter than its 4 cs in-betweens (about a frame
   at 24 fps).

The files, exactly as Rhubarb 1.14 writes them (its TsvExporter, JsonExporter and DatExporter):
TSV ``start<TAB>shape`` a line, a change each, then the end of the take and X; JSON
``{"metadata": {"soundFile", "duration"}, "mouthCues": [{"start", "end", "value"}]}`` in its own
layout, seconds with two decimals; ``.dat`` Moho switch data, ``MohoSwitch1`` then ``frame shape``
a line, frames from 1 at ``fps`` (24..100, Rhubarb's range for it), then the end frame and X.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from breather.clients.keys import KeysError, Track, resample
from breather.protocol import VISEMES

SHAPES: tuple[str, ...] = ("A", "B", "C", "D", "E", "F", "G", "H", "X")
REST = "X"  # the idle mouth: before a character's first frame, and the last line of TSV and .dat
# Oculus viseme -> Rhubarb shape. RR is E: Rhubarb draws ER as E and R among B, E, F, and Oculus's RR is
# the rounded r. nn (n and l, which a viseme cannot tell apart) is B: Rhubarb draws N and a short L with
# B among others and H only for a long L, and H is an extended shape that many rigs lack; a rig with H
# maps nn to H in its table. Every other consonant (TH DD kk CH SS) is B, Rhubarb's teeth-together shape.
VISEME_SHAPES: dict[str, str] = {
    "sil": "X", "PP": "A", "FF": "G", "TH": "B", "DD": "B", "kk": "B", "CH": "B", "SS": "B", "nn": "B",
    "RR": "E", "aa": "D", "E": "C", "ih": "B", "oh": "E", "ou": "F",
}
# The weight of visemeNext over which it, not viseme, is the shape: the middle of the blend.
DOMINANT_BLEND = 0.5
# A C (the "eh" of E) on a jaw opened this far (0..1) is drawn wide open, D: Rhubarb draws AH C when quick
# and D when full; the jaw says which.
WIDE_JAW = 0.7
WIDENED = {"C": "D"}
# The breath's mouth (the `mouth` value, 0..1; an in-breath through the mouth peaks at about 0.3 by default,
# mouthOpen 0.42 of the opening) from which a pause shows B, and C.
BREATH_OPEN = 0.1
BREATH_WIDE = 0.3
# A pause shorter than this (seconds) holds the shape before it: Rhubarb's pauseAnimation (12 cs).
SHORT_PAUSE = 0.12
# Rhubarb's timeline is centiseconds; its times are written with two decimals.
TICKS_PER_SECOND = 100
# The frame rates Rhubarb's .dat export takes (DatExporter): below, frames would drop shapes; its
# animation is at 100 a second, so more adds nothing.
MIN_FPS, MAX_FPS = 24.0, 100.0
DAT_HEADER = "MohoSwitch1"
SUFFIXES = (".tsv", ".json", ".dat")


@dataclass(frozen=True)
class Cue:
    """A shape from `start` to `end`, in ticks (centiseconds) from the take's first frame."""

    start: int
    end: int
    value: str

    @property
    def ticks(self) -> int:
        return self.end - self.start


@dataclass(frozen=True)
class Sample:
    """What decides the shape of one tick: the dominant viseme, the jaw and the breath's mouth."""

    viseme: str
    jaw: float
    mouth: float


def check_fps(fps: float) -> float:
    if not (math.isfinite(fps) and MIN_FPS <= fps <= MAX_FPS):
        raise KeysError(f"Rhubarb's files take a frame rate from {MIN_FPS:g} to {MAX_FPS:g}, not {fps:g}")
    return fps


def mouth_table(overrides: Mapping[str, Any] | None = None) -> dict[str, str]:
    """VISEME_SHAPES with `overrides` (viseme name -> shape) over it; KeysError naming a bad entry."""
    table = dict(VISEME_SHAPES)
    for viseme, shape in (overrides or {}).items():
        if viseme not in VISEMES:
            raise KeysError(f"the mouth table names {str(viseme)[:20]!r}, not a viseme ({' '.join(VISEMES)})")
        if shape not in SHAPES:
            raise KeysError(f"the mouth table gives {viseme} {str(shape)[:20]!r}, not a Rhubarb shape "
                            f"({' '.join(SHAPES)})")
        table[viseme] = shape
    return table


def read_mouth_table(path: Path) -> dict[str, str]:
    """A ``--mouth-table`` file: a JSON object of viseme names and shapes, over VISEME_SHAPES."""
    try:
        overrides = json.loads(path.read_text(encoding="utf-8"))
    except OSError as error:
        raise KeysError(f"cannot read the mouth table {path}: {error.strerror or error}") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as error:
        raise KeysError(f"the mouth table {path} is not JSON: {error}") from None
    if not isinstance(overrides, dict):
        raise KeysError(f"the mouth table {path} is not a JSON object of viseme names and shapes")
    return mouth_table(overrides)


def samples(track: Track, origin: float) -> tuple[int, list[Sample]]:
    """The first tick of a track's frames and a Sample per tick from there up to its last frame."""
    keys = resample(track, origin, TICKS_PER_SECOND)
    if not keys:
        return 0, []
    result = []
    for key in keys:
        dominant = key["visemeNext"] if key["visemeBlend"] > DOMINANT_BLEND else key["viseme"]
        result.append(Sample(VISEMES[dominant], key["jaw"], key["mouth"]))
    return keys[0]["frame"], result


def runs(values: list[Any]) -> list[tuple[int, int, Any]]:
    """(start, end, value) of each run of equal values, by index."""
    found: list[tuple[int, int, Any]] = []
    for index, value in enumerate(values):
        if found and found[-1][2] == value:
            found[-1] = (found[-1][0], index + 1, value)
        else:
            found.append((index, index + 1, value))
    return found


def breath_shape(mouth: float, table: Mapping[str, str]) -> str:
    """The shape of a pause: the breath's opening of the mouth."""
    if mouth >= BREATH_WIDE:
        return "C"
    if mouth >= BREATH_OPEN:
        return "B"
    return table["sil"]


def shapes(ticks: list[Sample], table: Mapping[str, str]) -> list[str]:
    """The shape of each tick (the module's steps 1 to 3)."""
    result: list[str] = []
    spans = runs([sample.viseme for sample in ticks])
    for number, (start, end, viseme) in enumerate(spans):
        if viseme != "sil":
            shape = table[viseme]
            if shape in WIDENED and max(sample.jaw for sample in ticks[start:end]) >= WIDE_JAW:
                shape = WIDENED[shape]
            result += [shape] * (end - start)
        elif 0 < number < len(spans) - 1 and end - start < SHORT_PAUSE * TICKS_PER_SECOND:
            result += [result[-1]] * (end - start)
        else:
            result += [breath_shape(sample.mouth, table) for sample in ticks[start:end]]
    return result


def without_flicker(cues: list[Cue], fps: float) -> list[Cue]:
    """The cues with each one shorter than a frame at `fps` merged into the one before (the first into
    the one after), and neighbours of one shape joined."""
    def short(cue: Cue) -> bool:
        return cue.ticks * fps < TICKS_PER_SECOND

    merged: list[Cue] = []
    for cue in cues:
        if merged and (short(cue) or merged[-1].value == cue.value):
            merged[-1] = Cue(merged[-1].start, cue.end, merged[-1].value)
        else:
            merged.append(cue)
    if len(merged) > 1 and short(merged[0]):
        merged[:2] = [Cue(merged[0].start, merged[1].end, merged[1].value)]
    return merged


def mouth_cues(track: Track, origin: float, fps: float, table: Mapping[str, str] | None = None) -> list[Cue]:
    """A track's Rhubarb cues from `origin` (X before its first frame) to its last frame."""
    if not track.has_mouth:
        raise KeysError("the take has no visemes")
    first, ticks = samples(track, origin)
    # The last sample is the end of the take: the ticks before it are the cues' time.
    per_tick = [REST] * first + shapes(ticks, table or VISEME_SHAPES)[:-1]
    cues = [Cue(start, end, value) for start, end, value in runs(per_tick)]
    return without_flicker(cues, fps)


def _seconds(ticks: int) -> str:
    """A time as Rhubarb writes it (formatDuration: seconds, two decimals)."""
    return f"{ticks / TICKS_PER_SECOND:.2f}"


def _end(cues: list[Cue]) -> int:
    return cues[-1].end if cues else 0


def to_tsv(cues: list[Cue]) -> str:
    """Rhubarb's TSV: each cue's start and shape, then the end and the closed mouth."""
    lines = [f"{_seconds(cue.start)}\t{cue.value}" for cue in cues]
    lines.append(f"{_seconds(_end(cues))}\t{REST}")
    return "\n".join(lines) + "\n"


def to_json(cues: list[Cue], sound_file: str = "") -> str:
    """Rhubarb's JSON, in its layout (JsonExporter writes it by hand, numbers with two decimals, which a
    JSON library would not keep): json.dumps escapes the sound file's path as Rhubarb does (ASCII, \\u)."""
    shown = cues or [Cue(0, 0, REST)]  # Rhubarb's dummyShapeIfEmpty: always one cue
    lines = ["{", '  "metadata": {', f'    "soundFile": {json.dumps(sound_file)},',
             f'    "duration": {_seconds(_end(cues))}', "  },", '  "mouthCues": [']
    lines.append(",\n".join(f'    {{ "start": {_seconds(cue.start)}, "end": {_seconds(cue.end)}, '
                            f'"value": {json.dumps(cue.value)} }}' for cue in shown))
    lines += ["  ]", "}"]
    return "\n".join(lines) + "\n"


def dat_frame(ticks: int, fps: float) -> int:
    """The Moho frame of a time, as DatExporter counts: from 1, the frame the time falls in."""
    return 1 + int(fps * (ticks / TICKS_PER_SECOND))


def to_dat(cues: list[Cue], fps: float) -> str:
    """Moho switch data: each cue at its frame (a cue in the frame of the one before is left out),
    then the closed mouth at the end's frame (one past the last cue's, if that is the same)."""
    lines = [DAT_HEADER]
    last = 0
    for cue in cues:
        frame = dat_frame(cue.start, fps)
        if frame == last:
            continue
        lines.append(f"{frame} {cue.value}")
        last = frame
    end = dat_frame(_end(cues), fps)
    lines.append(f"{end + 1 if end == last else end} {REST}")
    return "\n".join(lines) + "\n"


def files(cues: list[Cue], fps: float, sound_file: str = "") -> dict[str, str]:
    """The three files of one character's cues, by suffix (SUFFIXES)."""
    return {".tsv": to_tsv(cues), ".json": to_json(cues, sound_file), ".dat": to_dat(cues, fps)}


def sound_beside(take: Path) -> str:
    """The sound of a take's frames CSV, NAME.wav beside NAME-frames.csv, as an absolute path (as Rhubarb
    names its sound file), or "" when there is none (a recording has no sound)."""
    if not take.name.endswith("-frames.csv"):
        return ""
    sound = take.with_name(take.name.removesuffix("-frames.csv") + ".wav")
    return str(sound.absolute()) if sound.is_file() else ""


def prefix_of(out: str) -> str:
    """The prefix of the files from ``--out``: a name given with one of their suffixes loses it."""
    for suffix in SUFFIXES:
        if out.endswith(suffix):
            return out[: -len(suffix)]
    return out


def export(tracks: dict[str, Track], out: str, fps: float, table: Mapping[str, str] | None = None,
           sound_file: str | None = None) -> tuple[dict[Path, str], list[str]]:
    """The files to write for a take's tracks (PREFIX.tsv, .json, .dat; PREFIX-NAME.* for each of
    several characters) and the characters left out for having no visemes; KeysError when none has."""
    check_fps(fps)
    with_mouth = sorted(name for name, track in tracks.items() if track.has_mouth)
    if not with_mouth:
        raise KeysError("the take has no visemes (its frames carry no jaw, viseme, visemeNext and visemeBlend: "
                        "a take from before the mouth?), so --mouth rhubarb has nothing to write")
    origin = min(min(track.times) for track in tracks.values() if track.times)
    prefix = prefix_of(out)
    written: dict[Path, str] = {}
    for name in with_mouth:
        cues = mouth_cues(tracks[name], origin, fps, table)
        stem = prefix if len(with_mouth) == 1 else f"{prefix}-{name}"
        for suffix, text in files(cues, fps, sound_file or "").items():
            written[Path(stem + suffix)] = text
    return written, sorted(set(tracks) - set(with_mouth))


def write_all(texts: dict[Path, str]) -> None:
    """Write every file or none: each to a temporary name first, then all renamed into place."""
    temporary = {path: path.with_name(path.name + ".part") for path in texts}
    try:
        for path, text in texts.items():
            temporary[path].write_text(text, encoding="utf-8")
    except OSError:
        for part in temporary.values():
            part.unlink(missing_ok=True)
        raise
    for path, part in temporary.items():
        part.replace(path)


def parse_tsv(text: str) -> list[Cue]:
    """The cues of a Rhubarb TSV (its last line, the end, closes the last cue)."""
    rows = [line.split("\t") for line in text.splitlines() if line]
    times = [round(float(start) * TICKS_PER_SECOND) for start, _ in rows]
    return [Cue(times[i], times[i + 1], rows[i][1]) for i in range(len(rows) - 1)]


def parse_dat(text: str) -> tuple[list[tuple[int, str]], int]:
    """The (frame, shape) switches of Moho switch data and its end frame."""
    lines = text.splitlines()
    if not lines or lines[0] != DAT_HEADER:
        raise ValueError(f"not Moho switch data (no {DAT_HEADER} header)")
    switches = [(int(frame), shape) for frame, shape in (line.split(" ") for line in lines[1:] if line)]
    if not switches:
        raise ValueError("Moho switch data without its end")
    return switches[:-1], switches[-1][0]
