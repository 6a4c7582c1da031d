"""``breather keys``: keyframes for animation tools, resampled onto a frame grid.

The input is a take recorded by ``breather record`` (JSON lines, ``breather.clients.record``) or
the frames of a render or demo, ``NAME-frames.csv`` (``time,state,lung,...,frame``,
``breather.offline.takefiles``; the character is NAME). Each character's frames become samples of its
six values on a timeline, and each value is interpolated linearly onto the grid of `fps`
frames a second; the state is held (the state of the last frame at or before the key).

The timeline of a recording is the time tags (``--clock tag``, the default): a frame with
no tag counts at its arrival. ``--clock mirror`` takes the ``time`` each frame and event
carries instead (seconds since the character started, on the server's clock), which is
regular even where the frames came untagged. Key 0 is the first frame of the take (of any
character); a character whose frames start later gets its first key at the first grid
point inside its frames, and none past its last frame. The breath groups (``group``
events) come along as markers, at the frame nearest their speech start.

Output, ``--format json``::

    {"format": "breather-keys", "version": 1, "fps": 24.0, "clock": "tag", "source": "take.jsonl",
     "values": ["lung", "thorax", "abdomen", "neck", "nostril", "mouth"],
     "characters": {"ada": {"keys": [{"frame": 0, "time": 0.0, "lung": 0.01, ..., "state": "idle"}, ...],
                            "groups": [{"frame": 58, "time": 2.41, "spoken": "Hello there.", "duration": 1.2}]}}}

``--format csv``: ``character,frame,time,lung,thorax,abdomen,neck,nostril,mouth,state``, one
row per key, characters in order of name. Times are seconds from key 0, values with six
decimals. A file that is neither gets a KeysError naming it (and the line, where there is one).
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from breather.protocol import FRAME_COLUMNS, MAX_FRAME_RATE, State

FORMAT = "breather-keys"
VERSION = 1
VALUES: tuple[str, ...] = ("lung", "thorax", "abdomen", "neck", "nostril", "mouth")
CLOCKS = ("tag", "mirror")
FORMATS = ("json", "csv")
CSV_COLUMNS = ["character", "frame", "time", *VALUES, "state"]
STATES = {state.label for state in State}


class KeysError(ValueError):
    """A take that cannot be read; the message names the file."""


@dataclass
class Track:
    """One character's frames: times (seconds, on the take's clock), values, states, groups."""

    times: list[float] = field(default_factory=list)
    values: list[list[float]] = field(default_factory=list)  # one row of VALUES per frame
    states: list[str] = field(default_factory=list)
    groups: list[dict[str, Any]] = field(default_factory=list)  # time, spoken, duration


def _number(value: Any, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{what} is not a finite number: {str(value)[:40]!r}")
    return float(value)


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
                track.times.append(when)
                track.values.append(values)
                track.states.append(str(state))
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
    """The track of a take's ``NAME-frames.csv`` (FRAME_COLUMNS)."""
    rows = csv.reader(lines)
    head = next(rows, None)
    if head != list(FRAME_COLUMNS):
        raise KeysError(f"{path} does not start with the header {','.join(FRAME_COLUMNS)!r} of NAME-frames.csv")
    track = Track()
    for number, row in enumerate(rows, 2):
        if not row:
            continue
        try:
            if len(row) != len(FRAME_COLUMNS):
                raise ValueError(f"{len(row)} columns, not {len(FRAME_COLUMNS)}")
            cells = dict(zip(FRAME_COLUMNS, row, strict=True))
            if cells["state"] not in STATES:
                raise ValueError(f"state {cells['state'][:40]!r} is not one of {', '.join(sorted(STATES))}")
            track.times.append(_number(float(cells["time"]), "time"))
            track.values.append([_number(float(cells[v]), v) for v in VALUES])
            track.states.append(cells["state"])
        except ValueError as error:
            raise KeysError(f"{path}, line {number}: {error}") from None
    return {name: track}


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
    first = math.ceil((times[0] - origin) * fps - 1e-6)
    last = math.floor((times[-1] - origin) * fps + 1e-6)
    frames = np.arange(first, last + 1)
    grid = np.clip(origin + frames / fps, times[0], times[-1])
    columns = [np.interp(grid, times, values[:, i]) for i in range(len(VALUES))]
    at = np.clip(np.searchsorted(times, grid, side="right") - 1, 0, len(times) - 1)
    keys = []
    for k, frame in enumerate(frames.tolist()):
        key: dict[str, Any] = {"frame": frame, "time": round(frame / fps, 6)}
        key.update({name: round(float(column[k]), 6) for name, column in zip(VALUES, columns, strict=True)})
        key["state"] = states[at[k]]
        keys.append(key)
    return keys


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
    return {"format": FORMAT, "version": VERSION, "fps": float(fps), "clock": clock, "source": source,
            "values": list(VALUES), "characters": characters}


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


def to_csv(document: dict[str, Any]) -> str:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(CSV_COLUMNS)
    for name, character in document["characters"].items():
        for key in character["keys"]:
            values = (f"{key[v]:.6f}" for v in VALUES)
            writer.writerow([name, key["frame"], f"{key['time']:.6f}", *values, key["state"]])
    return buf.getvalue()
