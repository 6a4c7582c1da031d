"""``breather keys``: keyframes for animation tools, resampled onto a frame grid.

The input is a take recorded by ``breather record`` (JSON lines, ``breather.clients.record``) or
the frames of a render or demo, ``NAME-frames.csv`` (``time,state,lung,...,frame,jaw,viseme,visemeNext,
visemeBlend``, ``breather.offline.takefiles``; the character is NAME), whose breath groups come from
``NAME-breaths.json`` beside it when it is there (none when it is not). Each character's frames become samples
of its six values on a timeline, and each value is interpolated linearly onto the grid of `fps`
frames a second; the state is held (the state of the last frame at or before the key).

The mouth of the phonemes (MOUTH_VALUES, the mirror's values after the state): ``jaw`` (0..1) and
``visemeBlend`` (0..1, the weight of ``visemeNext``) are interpolated like the six; ``viseme`` and
``visemeNext`` are indices into ``protocol.VISEMES`` (``sil PP FF TH DD kk CH SS nn RR aa E ih oh ou``),
held like the state, never interpolated. A take from before the mouth (a frames CSV of the nine
BREATH_FRAME_COLUMNS, a recording whose frames carry none of the four) gives the same keys without them;
a take whose frames carry them in part is refused. ``--mouth rhubarb`` makes Rhubarb Lip Sync's files of
the mouth instead (``breather.clients.rhubarb``).

The timeline of a recording is the time tags (``--clock tag``, the default): a frame with
no tag counts at its arrival. ``--clock mirror`` takes the ``time`` each frame and event
carries instead (seconds since the character started, on the server's clock), which is
regular even where the frames came untagged. Key 0 is the first frame of the take (of any
character); each character's first key is the grid point at or before its first frame, with
that frame's values (so characters that start within a key of each other start on one key,
and a later one a key before its first frame), and it has none past its last frame. The
breath groups (``group`` events, or the groups of NAME-breaths.json) come along as markers,
at the frame nearest their speech start.

Output, ``--format json``::

    {"format": "breather-keys", "version": 1, "fps": 24.0, "clock": "tag", "source": "take.jsonl",
     "values": ["lung", "thorax", "abdomen", "neck", "nostril", "mouth", "jaw", "viseme", "visemeNext",
                "visemeBlend"],
     "visemes": ["sil", "PP", ..., "ou"],
     "characters": {"ada": {"keys": [{"frame": 0, "time": 0.0, "lung": 0.01, ..., "state": "idle",
                                      "jaw": 0.2, "viseme": 10, "visemeNext": 11, "visemeBlend": 0.35}, ...],
                            "groups": [{"frame": 58, "time": 2.41, "spoken": "Hello there.", "duration": 1.2}]}}}

(without the mouth: ``values`` the six, no ``visemes``, no mouth in the keys.)
``--format csv``: ``character,frame,time,lung,thorax,abdomen,neck,nostril,mouth,state`` and, with the
mouth, ``jaw,viseme,visemeNext,visemeBlend`` (the visemes as indices), one row per key, characters in
order of name. Times are seconds from key 0, values with six decimals. A file that is neither gets a
KeysError naming it (and the line, where there is one).
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from breather.protocol import FRAME_COLUMNS, MAX_FRAME_RATE, MOUTH_VALUES, VISEMES, State

FORMAT = "breather-keys"
VERSION = 1
VALUES: tuple[str, ...] = ("lung", "thorax", "abdomen", "neck", "nostril", "mouth")
# The mouth of the phonemes (protocol.MOUTH_VALUES): the jaw and the blend are interpolated; the
# visemes are indices into VISEMES, held.
MOUTH_INTERPOLATED: tuple[str, ...] = ("jaw", "visemeBlend")
MOUTH_HELD: tuple[str, ...] = ("viseme", "visemeNext")
# The columns of a frames CSV written before frames carried the mouth: still read, without mouth keys.
BREATH_FRAME_COLUMNS: tuple[str, ...] = tuple(c for c in FRAME_COLUMNS if c not in MOUTH_VALUES)
# A viseme index that arrives as a float (OSC, a CSV cell) may be this far from its integer.
INDEX_TOLERANCE = 1e-3
CLOCKS = ("tag", "mirror")
FORMATS = ("json", "csv")
CSV_COLUMNS = ["character", "frame", "time", *VALUES, "state"]
STATES = {state.label for state in State}


class KeysError(ValueError):
    """A take that cannot be read; the message names the file."""


@dataclass(frozen=True)
class Mouth:
    """A frame's mouth: the jaw's opening (0..1), its viseme and the one it blends into (indices into
    VISEMES), and the weight of that next one (0..1)."""

    jaw: float
    viseme: int
    viseme_next: int
    blend: float


@dataclass
class Track:
    """One character's frames: times (seconds, on the take's clock), values, states, groups."""

    times: list[float] = field(default_factory=list)
    values: list[list[float]] = field(default_factory=list)  # one row of VALUES per frame
    states: list[str] = field(default_factory=list)
    groups: list[dict[str, Any]] = field(default_factory=list)  # time, spoken, duration
    # One Mouth per frame when the take carries the mouth (every frame or none), else empty.
    mouths: list[Mouth] = field(default_factory=list)

    @property
    def has_mouth(self) -> bool:
        return bool(self.mouths)

    def add(self, when: float, values: list[float], state: str, mouth: Mouth | None) -> None:
        """One frame; ValueError when it carries the mouth and the frames before it did not, or the other way."""
        if self.times and (mouth is not None) != self.has_mouth:
            raise ValueError("a frame " + ("without" if mouth is None else "with") + " the mouth values "
                             f"({', '.join(MOUTH_VALUES)}) among frames " + ("with" if mouth is None else "without"))
        self.times.append(when)
        self.values.append(values)
        self.states.append(state)
        if mouth is not None:
            self.mouths.append(mouth)


def _number(value: Any, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{what} is not a finite number: {str(value)[:40]!r}")
    return float(value)


def _viseme(value: Any, what: str) -> int:
    number = _number(value, what)
    index = round(number)
    if abs(number - index) > INDEX_TOLERANCE or not 0 <= index < len(VISEMES):
        raise ValueError(f"{what} {str(value)[:40]} is not a viseme index 0..{len(VISEMES) - 1}")
    return index


def _mouth(cells: dict[str, Any], number: Callable[[Any, str], float] = _number) -> Mouth | None:
    """The mouth of a frame (a record, or a CSV row's cells with `number` parsing them), or None when
    it carries none of MOUTH_VALUES; ValueError when it carries some only, or a bad one."""
    present = [name for name in MOUTH_VALUES if name in cells]
    if not present:
        return None
    if len(present) < len(MOUTH_VALUES):
        missing = ", ".join(name for name in MOUTH_VALUES if name not in cells)
        raise ValueError(f"a frame with {', '.join(present)} but without {missing}")
    values = {name: number(cells[name], name) for name in MOUTH_VALUES}
    return Mouth(values["jaw"], _viseme(values["viseme"], "viseme"), _viseme(values["visemeNext"], "visemeNext"),
                 values["visemeBlend"])


def _cell(text: str, what: str) -> float:
    return _number(float(text), what)


def _when(record: dict[str, Any], clock: str) -> float:
    if clock == "mirror":
        return _number(record.get("time"), "time")
    tag = record.get("tag")
    return _number(record.get("arrived") if tag is None else tag, "tag (or arrived)")


def read_recording(lines: Iterable[str], clock: str, path: str) -> dict[str, Track]:
    """The tracks of a ``breather record`` take, by character."""
    tracks: dict[str, Track] = {}
    for number, line in enumerate(lines, 1):
        if not line.strip():
            continue
        where = f"{path}, line {number}"
        try:
            record = json.loads(line)
        except json.JSONDecodeError as error:
            raise KeysError(f"{where}: not JSON ({error.msg})") from None
        if not isinstance(record, dict) or not isinstance(record.get("kind"), str):
            raise KeysError(f"{where}: not a record of breather record (an object with a kind)")
        kind = record["kind"]
        if kind == "header":
            if record.get("format") != "breather-take":
                raise KeysError(f"{where}: not a breather take (format {str(record.get('format'))[:40]!r})")
            continue
        if kind not in ("frame", "group"):
            continue  # states, statuses, handshakes: the frames carry the state
        name = record.get("name")
        if not isinstance(name, str) or not name:
            raise KeysError(f"{where}: a {kind} without a character's name")
        track = tracks.setdefault(name, Track())
        try:
            when = _when(record, clock)
            if kind == "frame":
                values = [_number(record.get(v), v) for v in VALUES]
                state = record.get("state")
                if state not in STATES:
                    raise ValueError(f"state {str(state)[:40]!r} is not one of {', '.join(sorted(STATES))}")
                track.add(when, values, str(state), _mouth(record))
            else:
                spoken = record.get("spoken")
                if not isinstance(spoken, str):
                    raise ValueError("a group without its spoken text")
                duration = _number(record.get("duration"), "duration")
                track.groups.append({"time": when, "spoken": spoken, "duration": duration})
        except ValueError as error:
            raise KeysError(f"{where}: {error}") from None
    return tracks


def read_frames_csv(lines: list[str], name: str, path: str) -> dict[str, Track]:
    """The track of a take's ``NAME-frames.csv`` (FRAME_COLUMNS, or BREATH_FRAME_COLUMNS: no mouth)."""
    rows = csv.reader(lines)
    head = next(rows, None)
    if head not in (list(FRAME_COLUMNS), list(BREATH_FRAME_COLUMNS)):
        raise KeysError(f"{path} does not start with the header {','.join(FRAME_COLUMNS)!r} of NAME-frames.csv "
                        f"(or {','.join(BREATH_FRAME_COLUMNS)!r}, without the mouth)")
    columns = tuple(head)
    track = Track()
    for number, row in enumerate(rows, 2):
        if not row:
            continue
        try:
            if len(row) != len(columns):
                raise ValueError(f"{len(row)} columns, not {len(columns)}")
            cells = dict(zip(columns, row, strict=True))
            if cells["state"] not in STATES:
                raise ValueError(f"state {cells['state'][:40]!r} is not one of {', '.join(sorted(STATES))}")
            track.add(_cell(cells["time"], "time"), [_cell(cells[v], v) for v in VALUES], cells["state"],
                      _mouth(cells, _cell))
        except ValueError as error:
            raise KeysError(f"{path}, line {number}: {error}") from None
    return {name: track}


def read_breaths(path: Path) -> list[dict[str, Any]]:
    """The groups (time, spoken, duration) of a take's ``NAME-breaths.json``; none when there is no
    such file, KeysError when it is not one."""
    from breather.sidecar.groups import spoken_text

    try:
        data = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        return []
    except OSError as error:
        raise KeysError(f"cannot read {path}: {error.strerror or error}") from None
    except UnicodeDecodeError as error:
        raise KeysError(f"{path} is not UTF-8 (byte {error.start})") from None
    try:
        breaths = json.loads(data)
        if not isinstance(breaths, list):
            raise ValueError("not a list of breath groups")
        groups = []
        for k, group in enumerate(breaths):
            if not isinstance(group, dict) or not isinstance(group.get("text"), str):
                raise ValueError(f"group {k} is not an object with a text")
            start = _number(group.get("speech_start"), f"group {k}: speech_start")
            end = _number(group.get("speech_end"), f"group {k}: speech_end")
            groups.append({"time": start, "spoken": spoken_text(group["text"]), "duration": end - start})
    except ValueError as error:  # json.JSONDecodeError is one
        raise KeysError(f"{path} is not a take's NAME-breaths.json: {error}") from None
    return groups


def read_take(path: Path, clock: str = "tag") -> dict[str, Track]:
    """The tracks of a recording (``.jsonl``, or any file whose first line is a JSON object)
    or of a frames CSV; KeysError when it is neither or holds no frames."""
    if clock not in CLOCKS:
        raise KeysError(f"unknown clock {clock[:20]!r}; use one of {', '.join(CLOCKS)}")
    try:
        data = path.read_bytes()
    except OSError as error:
        raise KeysError(f"cannot read {path}: {error.strerror or error}") from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as error:
        raise KeysError(f"{path} is not UTF-8 (byte {error.start})") from None
    lines = text.splitlines()
    first = next((line for line in lines if line.strip()), None)
    if first is None:
        raise KeysError(f"{path} is empty")
    if path.suffix in (".jsonl", ".json") or first.lstrip().startswith("{"):
        tracks = read_recording(lines, clock, str(path))
    else:
        stem = path.name.removesuffix(".csv")
        name = stem.removesuffix("-frames") if stem.endswith("-frames") and stem != "-frames" else stem
        tracks = read_frames_csv(lines, name, str(path))
        if name != stem:
            tracks[name].groups = read_breaths(path.with_name(f"{name}-breaths.json"))
    tracks = {name: track for name, track in tracks.items() if track.times}
    if not tracks:
        raise KeysError(f"{path} holds no frames")
    return tracks


def resample(track: Track, origin: float, fps: float) -> list[dict[str, Any]]:
    """The keys of one track on the grid ``origin + k / fps``, within its frames."""
    import numpy as np  # here, not at the top: cli imports this module for every command

    order = np.argsort(np.asarray(track.times), kind="stable")
    times = np.asarray(track.times)[order]
    values = np.asarray(track.values, dtype=float)[order]
    states = [track.states[i] for i in order]
    # A tiny tolerance, so that a frame exactly on a grid point is not lost to rounding.
    first = math.floor((times[0] - origin) * fps + 1e-6)
    last = math.floor((times[-1] - origin) * fps + 1e-6)
    frames = np.arange(first, last + 1)
    grid = np.clip(origin + frames / fps, times[0], times[-1])
    columns = [np.interp(grid, times, values[:, i]) for i in range(len(VALUES))]
    at = np.clip(np.searchsorted(times, grid, side="right") - 1, 0, len(times) - 1)
    mouths = _mouth_keys(track, order, times, grid, at)
    keys = []
    for k, frame in enumerate(frames.tolist()):
        key: dict[str, Any] = {"frame": frame, "time": round(frame / fps, 6)}
        key.update({name: round(float(column[k]), 6) for name, column in zip(VALUES, columns, strict=True)})
        key["state"] = states[at[k]]
        if mouths:
            key.update(mouths[k])
        keys.append(key)
    return keys


def _mouth_keys(track: Track, order: Any, times: Any, grid: Any, at: Any) -> list[dict[str, Any]]:
    """The mouth of each key (MOUTH_VALUES; none when the track has no mouth): the jaw and the blend
    interpolated like the values, the two visemes held like the state (the frame at or before the key)."""
    import numpy as np

    if not track.has_mouth:
        return []
    mouths = [track.mouths[i] for i in order]
    jaw = np.interp(grid, times, [m.jaw for m in mouths])
    blend = np.interp(grid, times, [m.blend for m in mouths])
    return [{"jaw": round(float(jaw[k]), 6), "viseme": mouths[i].viseme, "visemeNext": mouths[i].viseme_next,
             "visemeBlend": round(float(blend[k]), 6)} for k, i in enumerate(at.tolist())]


def keyframes(tracks: dict[str, Track], fps: float, clock: str = "tag", source: str = "") -> dict[str, Any]:
    """The keys document (the module's JSON) of a take's tracks."""
    if not (0 < fps <= MAX_FRAME_RATE and math.isfinite(fps)):
        raise KeysError(f"fps {fps} is not a positive number up to {MAX_FRAME_RATE}")
    tracks = {name: track for name, track in tracks.items() if track.times}
    if not tracks:
        raise KeysError("there are no frames to key")
    origin = min(min(track.times) for track in tracks.values())
    characters = {}
    for name in sorted(tracks):
        track = tracks[name]
        groups = [{"frame": round((g["time"] - origin) * fps), "time": round(g["time"] - origin, 6),
                   "spoken": g["spoken"], "duration": round(g["duration"], 6)} for g in track.groups]
        characters[name] = {"keys": resample(track, origin, fps), "groups": groups}
    document: dict[str, Any] = {"format": FORMAT, "version": VERSION, "fps": float(fps), "clock": clock,
                                "source": source, "values": list(VALUES), "characters": characters}
    if any(track.has_mouth for track in tracks.values()):
        document["values"] += MOUTH_VALUES
        document["visemes"] = list(VISEMES)
    return document


def has_mouth(document: dict[str, Any]) -> bool:
    """Whether a keys document carries the mouth (a take of frames with MOUTH_VALUES)."""
    return "visemes" in document


def to_json(document: dict[str, Any]) -> str:
    """The keys document as JSON, one key or group a line (a diff of two takes reads well)."""
    def dump(value: Any) -> str:
        return json.dumps(value, ensure_ascii=False, allow_nan=False)

    def listed(items: list[Any], indent: str) -> list[str]:
        return [f"{indent}{dump(item)}{',' if i < len(items) - 1 else ''}" for i, item in enumerate(items)]

    lines = ["{"] + [f" {dump(key)}: {dump(value)}," for key, value in document.items() if key != "characters"]
    lines.append(' "characters": {')
    names = list(document["characters"])
    for i, name in enumerate(names):
        character = document["characters"][name]
        lines.append(f'  {dump(name)}: {{"keys": [')
        lines += listed(character["keys"], "   ")
        lines.append('  ], "groups": [')
        lines += listed(character["groups"], "   ")
        lines.append("  ]}" + ("," if i < len(names) - 1 else ""))
    lines += [" }", "}"]
    return "\n".join(lines) + "\n"


def csv_columns(document: dict[str, Any]) -> list[str]:
    """CSV_COLUMNS, and MOUTH_VALUES after them when the document carries the mouth."""
    return CSV_COLUMNS + list(MOUTH_VALUES) if has_mouth(document) else list(CSV_COLUMNS)


def _mouth_cells(key: dict[str, Any]) -> list[str]:
    """A key's MOUTH_VALUES as CSV cells: values with six decimals, indices as integers; empty cells for a
    character without the mouth in a take where another has it."""
    if "viseme" not in key:
        return [""] * len(MOUTH_VALUES)
    return [f"{key[v]:.6f}" if v in MOUTH_INTERPOLATED else str(key[v]) for v in MOUTH_VALUES]


def to_csv(document: dict[str, Any]) -> str:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(csv_columns(document))
    mouth = has_mouth(document)
    for name, character in document["characters"].items():
        for key in character["keys"]:
            values = (f"{key[v]:.6f}" for v in VALUES)
            row = [name, key["frame"], f"{key['time']:.6f}", *values, key["state"]]
            writer.writerow(row + _mouth_cells(key) if mouth else row)
    return buf.getvalue()
