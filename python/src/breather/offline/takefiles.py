"""A take's files: what SuperCollider writes of a take read, and the take's files written.

A take is what a real-time run (``make demo``) or an offline render (``breather render``)
leaves behind: ``NAME.wav`` (speech and breath sounds), ``NAME-frames.csv`` (every frame:
``time,state,lung,thorax,abdomen,neck,nostril,mouth,frame``), ``NAME-breaths.json`` (each
breath group with its text, character offsets, inspiration and speech times in seconds from
the start of the recording, and the lung volume it was breathed in to) and
``NAME-stats.json``, the figures of ``breather.offline.stats`` (at punctuation, breath cycle, time
breathing in, inspiration against speech, breath level against speech). Its plot, NAME.png,
is ``plot``'s; ``report`` makes all of them.

SuperCollider writes numbers only, in full precision, and this module does the rest:
``timeline.tsv`` (byte offsets and times of the breath groups), the sound, and the frames.
In real time (``demo.scd``) the frames are ``frames.tsv``, one row per mirrored frame with
the header ``frame time lung thorax abdomen neck nostril mouth state`` (tab-separated; the
state is its numeric code). Offline (``BreatherRender``) they are the folder ``frames``, WAVs
of the seven control values of each frame, at the frame rate that ``info.tsv`` gives (lines of
``key<TAB>value``: ``frameRate``, ``sampleRate``). Both become NAME-frames.csv through one
function, ``write_frames_csv``, with fixed precision, so the same take gives the same files,
byte for byte, and a live take's frames look like an offline one's.

Memory stays bounded whatever the length of the take: an offline take's sound and frames
stay in their files (``Sound``, ``FramesFile``) and are read ``BLOCK_FRAMES`` at a time; the
WAV and the frames CSV are written as streams, and the statistics read only each group's
windows.
"""

from __future__ import annotations

import csv
import io
import itertools
import json
import math
from collections.abc import Iterable, Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple, overload

import numpy as np
import soundfile

from breather.offline import stats
from breather.protocol import MIRROR_VALUES, spoken_by, state_label

# The take files SuperCollider writes, as BreatherRender says (its framesTsvColumns, timelineHeader
# and infoText; tests/python/test_protocol_sc.py holds the two sides together): the columns of
# demo.scd's frames.tsv and of timeline.tsv, and the keys of info.tsv.
FRAMES_TSV_COLUMNS = ["frame", "time", *MIRROR_VALUES]
TIMELINE_COLUMNS = ["index", "start", "end", "inspiration_start", "inspiration_end", "speech_start", "speech_end",
                    "volume", "status"]
INFO_FRAME_RATE, INFO_SAMPLE_RATE = "frameRate", "sampleRate"


class Frame(NamedTuple):
    """One mirrored frame, in the column order of NAME-frames.csv."""

    time: float  # seconds from the start of the recording
    state: str  # idle, inspiration, expiration or hold
    lung: float
    thorax: float
    abdomen: float
    neck: float
    nostril: float
    mouth: float
    frame: int  # the frame counter
    jaw: float = 0.0
    viseme: int = 0  # protocol.VISEMES' index: 0 is sil
    visemeNext: int = 0  # noqa: N815 - the column's name (protocol.FRAME_COLUMNS)
    visemeBlend: float = 0.0  # noqa: N815


FRAME_COLUMNS = list(Frame._fields)  # protocol.FRAME_COLUMNS: test_report holds the two together
# A row of NAME-frames.csv, a Frame's fields in their order: times and values with six decimals,
# the visemes as their codes.
FRAME_ROW = "%.6f,%s," + ",".join(["%.6f"] * 6) + ",%d,%.6f,%d,%d,%.6f\n"


# A 16-bit sample n is n / PCM16_SCALE as a float (libsndfile's reading, and soundfile's).
PCM16_SCALE = 32768
# Sample frames read from a file at a time: about 2 MB of stereo float32.
BLOCK_FRAMES = 1 << 18
# Control frames made into Frames (as Python objects, about 4 MB), or rows of NAME-frames.csv, at a time.
FRAME_BLOCK = 1 << 14
FRAME_VALUES = len(MIRROR_VALUES)  # lung, thorax, abdomen, neck, nostril, mouth, state, jaw, visemes


class ReportError(ValueError):
    """What SuperCollider wrote is missing or malformed; the message names the file."""


class Sound:
    """A take's sound, channels ``0..channels-1``: an array in memory or a WAV file read a
    window at a time. ``sound[a:b]`` is float32, frames x channels, as ``soundfile.read`` gives it."""

    def __init__(self, array: np.ndarray | None = None, sample_rate: int = 48000, path: Path | None = None,
                 channels: int = 2):
        self.path = path
        self.channels = channels
        if path is not None:
            try:
                info = soundfile.info(str(path))
            except (OSError, RuntimeError) as error:  # soundfile raises LibsndfileError, a RuntimeError
                raise ReportError(f"cannot read {path}: {error}") from None
            self.sample_rate, self._length = int(info.samplerate), int(info.frames)
            self.channels = min(channels, int(info.channels))
            self._array = None
            self._pcm16 = info.subtype == "PCM_16"
        else:
            shaped = np.zeros((0, channels), np.float32) if array is None else array
            self._array = shaped if shaped.ndim == 2 else shaped[:, None]
            self._pcm16 = False
            self.sample_rate, self._length = sample_rate, len(self._array)

    def __len__(self) -> int:
        return self._length

    def __getitem__(self, window: slice) -> np.ndarray:
        start, stop, _ = window.indices(self._length)
        if self._array is not None:
            return np.asarray(self._array[start:stop, :self.channels])
        if stop <= start:
            return np.zeros((0, self.channels), np.float32)
        return self._read(start, stop, "float32")

    def _read(self, start: int, stop: int, dtype: str) -> np.ndarray:
        with soundfile.SoundFile(str(self.path)) as f:
            f.seek(start)
            data: np.ndarray = f.read(stop - start, dtype=dtype, always_2d=True)
        return data[:, :self.channels]

    def mean_square(self, start: int, stop: int) -> float:
        """The mean of the squares of the samples of frames `start` to `stop` (all channels),
        as of ``self[start:stop]`` in float64. A 16-bit file's window is read as its integers
        and squared and summed in int64: exact, so the same figure, in a quarter of the time."""
        if self._array is not None or not self._pcm16:
            return stats.mean_square(self[start:stop])
        values = self._read(start, stop, "int16").astype(np.int64).ravel()
        return float(np.dot(values, values)) / PCM16_SCALE ** 2 / values.size

    def blocks(self, start: int = 0, stop: int | None = None, size: int = BLOCK_FRAMES) -> Iterator[np.ndarray]:
        """The frames from `start` to `stop`, `size` at a time."""
        stop = self._length if stop is None else min(stop, self._length)
        if self._array is not None:
            for first in range(start, stop, size):
                yield np.asarray(self._array[first:min(stop, first + size), :self.channels])
            return
        with soundfile.SoundFile(str(self.path)) as f:
            f.seek(start)
            for first in range(start, stop, size):
                block: np.ndarray = f.read(min(size, stop - first), dtype="float32", always_2d=True)
                yield block[:, :self.channels]

    @property
    def seconds(self) -> float:
        return self._length / self.sample_rate


class FramesFile(Sequence[Frame]):
    """The frames of an offline render, ``rate`` a second, read from its folder ``frames``
    (BreatherFrameFiles: WAVs of one float channel, 0000.wav, 0001.wav..., each a chunk of
    frames, a frame's FRAME_VALUES control values one after another) a block at a time: a
    sequence that holds none of them."""

    def __init__(self, path: Path, duration: float, rate: float):
        self.path, self.rate = path, rate
        self._files = sorted(path.glob("*.wav"))
        if not self._files:
            raise ReportError(f"cannot read {path}: no frame files")
        try:
            sizes = [int(soundfile.info(str(f)).frames) // FRAME_VALUES for f in self._files]
        except (OSError, RuntimeError) as error:
            raise ReportError(f"cannot read {path}: {error}") from None
        self._starts = list(itertools.accumulate(sizes, initial=0))  # each file's first frame
        self._count = min(self._starts[-1], int(duration * rate))

    def __len__(self) -> int:
        return self._count

    @overload
    def __getitem__(self, index: int) -> Frame: ...

    @overload
    def __getitem__(self, index: slice) -> list[Frame]: ...

    def __getitem__(self, index: int | slice) -> Frame | list[Frame]:
        if isinstance(index, slice):
            start, stop, step = index.indices(self._count)
            return list(self._read(start, stop))[::step]
        k = index + self._count if index < 0 else index
        if not 0 <= k < self._count:
            raise IndexError(index)
        return next(self._read(k, k + 1))

    def __iter__(self) -> Iterator[Frame]:
        return self._read(0, self._count)

    def _read(self, start: int, stop: int) -> Iterator[Frame]:
        for k, block in self.blocks(start, stop, FRAME_BLOCK):
            yield from _frames(block, k, self.rate)

    def blocks(self, start: int, stop: int, size: int) -> Iterator[tuple[int, np.ndarray]]:
        """The values of frames `start` to `stop` (frames x FRAME_VALUES), at most `size` frames a
        block, each with the number of its first frame."""
        for path, first, end in zip(self._files, self._starts, self._starts[1:], strict=False):
            k, last = max(start, first), min(stop, end)
            if k >= last:
                continue
            with soundfile.SoundFile(str(path)) as f:
                f.seek((k - first) * FRAME_VALUES)
                while k < last:
                    count = min(size, last - k)
                    block = f.read(count * FRAME_VALUES, dtype="float32")
                    if len(block) < count * FRAME_VALUES:
                        raise ReportError(f"{path} holds fewer frames than its size says")
                    yield k, block.reshape(count, FRAME_VALUES)
                    k += count


def _frames(values: np.ndarray, first: int, rate: float) -> Iterator[Frame]:
    labels: dict[float, str] = {}  # state code -> label, each made once
    for k, v in enumerate(values.tolist(), first):
        lung, thorax, abdomen, neck, nostril, mouth, state, jaw, viseme, following, blend = v[:FRAME_VALUES]
        label = labels.get(state)
        if label is None:
            label = labels[state] = state_label(state)
        yield Frame(k / rate, label, lung, thorax, abdomen, neck, nostril, mouth, k + 1,
                    jaw, round(viseme), round(following), blend)


@dataclass(frozen=True)
class Take:
    name: str
    audio: Sound
    frames: Sequence[Frame]
    breaths: list[dict[str, Any]]
    # Which engine and voice spoke it (protocol.spoken_by), as NAME-stats.json records it.
    spoken_by: dict[str, str] = field(default_factory=lambda: spoken_by(""))

    @property
    def sample_rate(self) -> int:
        return self.audio.sample_rate


def read_timeline(path: Path) -> list[dict[str, Any]]:
    lines = path.read_text().splitlines()
    if not lines or lines[0].split("\t") != TIMELINE_COLUMNS:
        raise ReportError(f"{path} does not start with the header {chr(9).join(TIMELINE_COLUMNS)!r}")
    rows = list(csv.DictReader(lines, delimiter="\t"))
    return [{k: (v if k == "status" else float(v)) for k, v in row.items()} for row in rows]


def read_info(path: Path) -> dict[str, str]:
    """``info.tsv``: one ``key<TAB>value`` a line."""
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except OSError as error:
        raise ReportError(f"cannot read {path}: {error.strerror or error}") from None
    info = {}
    for number, line in enumerate(lines, 1):
        if not line.strip():
            continue
        key, tab, value = line.partition("\t")
        if not tab:
            raise ReportError(f"{path}, line {number}: not key<TAB>value: {line[:80]!r}")
        info[key.strip()] = value.strip()
    return info


def frame_rate(info_path: Path) -> float:
    """The frames per second of an offline render, from its ``info.tsv``."""
    value = read_info(info_path).get(INFO_FRAME_RATE)
    if value is None:
        raise ReportError(f"{info_path} gives no {INFO_FRAME_RATE}")
    try:
        rate = float(value)
    except ValueError:
        rate = math.nan
    if not 0 < rate < math.inf:
        raise ReportError(f"{info_path}: {INFO_FRAME_RATE} {value!r} is not a positive number")
    return rate


def breaths(text: str, timeline: list[dict[str, Any]], shift: float = 0.0) -> list[dict[str, Any]]:
    """Breath groups with character offsets and times from the start of the recording."""
    data = text.encode("utf-8")
    out = []
    for row in timeline:
        start_b, end_b = int(row["start"]), int(row["end"])
        start = len(data[:start_b].decode("utf-8"))
        piece = data[start_b:end_b].decode("utf-8")
        out.append({
            "text": piece, "start": start, "end": start + len(piece),
            "inspiration_start": round(row["inspiration_start"] - shift, 6),
            "inspiration_end": round(row["inspiration_end"] - shift, 6),
            "speech_start": round(row["speech_start"] - shift, 6),
            "speech_end": round(row["speech_end"] - shift, 6),
            "volume": round(row["volume"], 6), "status": row["status"],
        })
    return out


def read_frames_tsv(path: Path) -> list[Frame]:
    """The frames demo.scd mirrored, from its ``frames.tsv`` (header FRAMES_TSV_COLUMNS)."""
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except OSError as error:
        raise ReportError(f"cannot read {path}: {error.strerror or error}") from None
    if not lines or lines[0].split("\t") != FRAMES_TSV_COLUMNS:
        raise ReportError(f"{path} does not start with the header {chr(9).join(FRAMES_TSV_COLUMNS)!r}")
    frames = []
    for number, line in enumerate(lines[1:], 2):
        try:
            frame, time, lung, thorax, abdomen, neck, nostril, mouth, state, jaw, viseme, following, blend = (
                line.split("\t"))
            frames.append(Frame(float(time), state_label(float(state)), float(lung), float(thorax), float(abdomen),
                                float(neck), float(nostril), float(mouth), int(frame), float(jaw),
                                round(float(viseme)), round(float(following)), float(blend)))
        except ValueError:
            raise ReportError(f"{path}, line {number}: not {len(FRAMES_TSV_COLUMNS)} numbers: {line[:80]!r}") from None
    return frames


def write_frames_csv(out: io.TextIOBase | Any, frames: Iterable[Frame]) -> None:
    """NAME-frames.csv into `out`, FRAME_BLOCK rows at a time: FRAME_COLUMNS, times and values with six decimals."""
    out.write(",".join(FRAME_COLUMNS) + "\n")
    rows = iter(frames)
    while chunk := list(itertools.islice(rows, FRAME_BLOCK)):
        out.write("".join(map(FRAME_ROW.__mod__, chunk)))


def frames_csv(frames: Iterable[Frame]) -> str:
    """NAME-frames.csv as a string (write_frames_csv writes it as a stream)."""
    buf = io.StringIO()
    write_frames_csv(buf, frames)
    return buf.getvalue()


def write_sound(path: Path, sound: Sound) -> None:
    """A 16-bit WAV of `sound`, clipped to -1..1, written a block at a time."""
    with soundfile.SoundFile(str(path), "w", samplerate=sound.sample_rate, channels=sound.channels,
                             subtype="PCM_16", format="WAV") as f:
        for block in sound.blocks():
            f.write(np.clip(block, -1, 1))


def write_files(out: Path, take: Take, sound: bool = True) -> list[Path]:
    """NAME.wav (unless not `sound`), NAME-frames.csv, NAME-breaths.json and NAME-stats.json into
    `out`; returns the four paths."""
    paths = [out / f"{take.name}.wav", out / f"{take.name}-frames.csv", out / f"{take.name}-breaths.json",
             out / f"{take.name}-stats.json"]
    # The statistics read the sound (in libsndfile and numpy, which let go of the GIL) while the
    # frames are formatted: on two cores the two take about as long as the frames alone.
    with ThreadPoolExecutor(max_workers=1) as pool:
        figures = pool.submit(stats.take_stats, take.breaths, take.audio, take.sample_rate)
        if sound:
            write_sound(paths[0], take.audio)
        with open(paths[1], "w", encoding="utf-8", newline="") as f:
            write_frames_csv(f, take.frames)
        paths[2].write_text(json.dumps(take.breaths, ensure_ascii=False, indent=1) + "\n")
        paths[3].write_text(stats.stats_json({**figures.result(), "spoken_by": take.spoken_by}))
    return paths
