"""The four files of a take: the sound, the frames, the breath groups, and a plot.

A take is what a real-time run (``make demo``) or an offline render (``breather render``)
leaves behind: ``NAME.wav`` (speech and breath sounds), ``NAME-frames.csv`` (every frame:
``time,state,lung,thorax,abdomen,neck,nostril,mouth,frame``), ``NAME-breaths.json`` (each
breath group with its text, character offsets, inspiration and speech times in seconds from
the start of the recording, and the lung volume it was breathed in to) and ``NAME.png``, a
plot in the manner of Figure 4 of the paper: lung, thorax, abdomen and neck as a saw-tooth
above the waveform, with the inspirations, the speech and each group's text marked. Beside
them goes ``NAME-stats.json``, the figures of ``breather.stats`` (at punctuation, breath
cycle, time breathing in, inspiration against speech, breath level against speech).

SuperCollider writes numbers only, in full precision, and this module does the rest:
``timeline.tsv`` (byte offsets and times of the breath groups), the sound, and the frames.
In real time (``demo.scd``) the frames are ``frames.tsv``, one row per mirrored frame with
the header ``frame time lung thorax abdomen neck nostril mouth state`` (tab-separated; the
state is its numeric code). Offline (``BreatherRender``) they are the folder ``frames``, WAVs
of the seven control values of each frame, at the frame rate that ``info.tsv`` gives (lines of
``key<TAB>value``: ``frameRate``, ``sampleRate``). Both become NAME-frames.csv through one
function, ``frames_csv``, with fixed precision, so the same take gives the same files, byte
for byte, and a live take's frames look like an offline one's.

The plot needs matplotlib (the ``plot`` extra); it is imported only when a plot is drawn,
and not at all with ``plot=False`` (``breather render --no-plot``).

Memory stays bounded whatever the length of the take: an offline take's sound and frames
stay in their files (``Sound``, ``FramesFile``) and are read ``BLOCK_FRAMES`` at a time; the
WAV and the frames CSV are written as streams, the statistics read only each group's
windows, and the plot is drawn from a decimated envelope (``PLOT_COLUMNS`` columns of
minimum and maximum). A take up to ``PAGE_SECONDS`` long gets one plot, NAME.png; a longer
one gets NAME.png as an overview of the whole take (the envelope, without the groups'
texts) and pages NAME-plot-001.png, NAME-plot-002.png... of ``PAGE_SECONDS`` each, drawn
as the single plot is, with every group's text.
"""

from __future__ import annotations

import csv
import gc
import io
import itertools
import json
import math
import os
from collections.abc import Iterable, Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple, overload

import numpy as np
import soundfile

from breather import stats
from breather.plotting import PLOT_MISSING
from breather.protocol import MIRROR_VALUES, state_label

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


FRAME_COLUMNS = list(Frame._fields)
# A row of NAME-frames.csv, a Frame's fields in their order: times and values with six decimals.
FRAME_ROW = "%.6f,%s," + ",".join(["%.6f"] * 6) + ",%d\n"


# A 16-bit sample n is n / PCM16_SCALE as a float (libsndfile's reading, and soundfile's).
PCM16_SCALE = 32768
# Sample frames read from a file at a time: about 2 MB of stereo float32.
BLOCK_FRAMES = 1 << 18
# Control frames made into Frames (as Python objects, about 4 MB), or rows of NAME-frames.csv, at a time.
FRAME_BLOCK = 1 << 14
FRAME_VALUES = len(MIRROR_VALUES)  # lung, thorax, abdomen, neck, nostril, mouth, state
# The columns of minimum and maximum a plot's waveform (and, past twice as many frames, its
# control signals) is drawn from: as a plot of every sample looks, at a bounded cost.
PLOT_COLUMNS = 4000
# A take longer than this gets an overview and pages of this length (see the module's words).
PAGE_SECONDS = 180.0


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
        lung, thorax, abdomen, neck, nostril, mouth, state = v[:FRAME_VALUES]
        label = labels.get(state)
        if label is None:
            label = labels[state] = state_label(state)
        yield Frame(k / rate, label, lung, thorax, abdomen, neck, nostril, mouth, k + 1)


@dataclass(frozen=True)
class Take:
    name: str
    audio: Sound
    frames: Sequence[Frame]
    breaths: list[dict[str, Any]]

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


def frames_from_buffer(values: np.ndarray, duration: float, rate: float) -> list[Frame]:
    """Frames from the render's frame buffer: seven control values per frame, ``rate`` a second."""
    count = min(values.shape[0], int(duration * rate))
    return list(_frames(values[:count], 0, rate))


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
            frame, time, lung, thorax, abdomen, neck, nostril, mouth, state = line.split("\t")
            frames.append(Frame(float(time), state_label(float(state)), float(lung), float(thorax), float(abdomen),
                                float(neck), float(nostril), float(mouth), int(frame)))
        except ValueError:
            raise ReportError(f"{path}, line {number}: not nine numbers: {line[:80]!r}") from None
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


def load_plotting() -> Any:
    """matplotlib's pyplot on the Agg backend (no display needed)."""
    try:
        import matplotlib
    except ImportError:
        raise ReportError(PLOT_MISSING) from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _channel_mean(block: np.ndarray) -> np.ndarray:
    """The mean of a block's channels (frames x channels), a column at a time: numpy's sum
    along the short axis of a frames x 2 block takes ten times as long."""
    if block.shape[1] == 1:
        return block[:, 0]
    mixed = block[:, 0].astype(np.float32)  # a copy, to add the other channels to
    for channel in range(1, block.shape[1]):
        mixed += block[:, channel]
    mixed /= block.shape[1]
    return mixed


def envelope(sound: Sound, start: int, stop: int, columns: int = PLOT_COLUMNS
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The waveform (the channels' mean) from sample `start` to `stop` as at most `columns`
    columns of equal width: their centres in seconds, their minima and maxima."""
    width = max(1, (stop - start) // columns)
    usable = (stop - start) // width * width
    lows, highs = [], []
    # Blocks of whole columns, so that no column spans two blocks.
    for block in sound.blocks(start, start + usable, size=width * max(1, BLOCK_FRAMES // width)):
        mixed = _channel_mean(block)
        shaped = mixed.reshape(-1, width)
        lows.append(shaped.min(axis=1))
        highs.append(shaped.max(axis=1))
    low = np.concatenate(lows) if lows else np.zeros(0, np.float32)
    high = np.concatenate(highs) if highs else np.zeros(0, np.float32)
    x = (start + np.arange(len(low)) * width + width / 2) / sound.sample_rate
    return x, low, high


_SIGNALS = ("lung", "thorax", "abdomen", "neck")  # the first four control values of a frame, in this order


def _signal_blocks(frames: Sequence[Frame], t0: float, t1: float) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """The times and the four signals (frames x 4) of the frames from `t0` to `t1` seconds, a block at a time."""
    if isinstance(frames, FramesFile):
        first = max(0, math.ceil(t0 * frames.rate - 1e-9))
        last = len(frames) if t1 == math.inf else min(len(frames), math.ceil(t1 * frames.rate - 1e-9))
        if last <= first:
            return
        for k, block in frames.blocks(first, last, BLOCK_FRAMES):
            yield (np.arange(k, k + len(block)) / frames.rate, block[:, :4].astype(np.float64))
        return
    chosen = [f for f in frames if t0 <= f.time < t1]
    if chosen:
        yield (np.array([f.time for f in chosen]),
               np.array([[getattr(f, name) for name in _SIGNALS] for f in chosen], dtype=np.float64))


def signals(frames: Sequence[Frame], t0: float, t1: float, columns: int = PLOT_COLUMNS
            ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The control signals of the frames between `t0` and `t1` seconds: every frame when
    they are at most twice `columns`, else each column's minimum and maximum, in turn."""
    span = (len(frames) / frames.rate if isinstance(frames, FramesFile) else
            (frames[-1].time if len(frames) else 0.0)) if t1 == math.inf else t1
    count = sum(1 for f in frames if t0 <= f.time < t1) if not isinstance(frames, FramesFile) else \
        int((span - t0) * frames.rate) + 1
    if count <= 2 * columns:
        blocks = list(_signal_blocks(frames, t0, t1))
        if not blocks:
            return np.zeros(0), {name: np.zeros(0) for name in _SIGNALS}
        t = np.concatenate([b[0] for b in blocks])
        v = np.concatenate([b[1] for b in blocks])
        return t, {name: v[:, i] for i, name in enumerate(_SIGNALS)}
    low = np.full((columns, 4), np.inf)
    high = np.full((columns, 4), -np.inf)
    scale = columns / max(1e-9, span - t0)
    for t, v in _signal_blocks(frames, t0, t1):
        c = np.minimum(columns - 1, ((t - t0) * scale).astype(np.int64))
        np.minimum.at(low, c, v)
        np.maximum.at(high, c, v)
    seen = np.isfinite(low[:, 0])
    centres = t0 + (np.arange(columns) + 0.5) / scale
    x = np.repeat(centres[seen], 2)
    return x, {name: np.column_stack([low[seen, i], high[seen, i]]).ravel() for i, name in enumerate(_SIGNALS)}


def plot_pages(take: Take) -> list[tuple[float, float]]:
    """The time spans of a take's pages: [] for a take that one plot shows (see the module's words)."""
    seconds = take.audio.seconds
    if seconds <= PAGE_SECONDS:
        return []
    count = math.ceil(seconds / PAGE_SECONDS)
    return [(k * PAGE_SECONDS, min(seconds, (k + 1) * PAGE_SECONDS)) for k in range(count)]


def plot_paths(out: Path, take: Take) -> list[Path]:
    """NAME.png, then the pages' NAME-plot-NNN.png (if any)."""
    return [out / f"{take.name}.png"] + [out / f"{take.name}-plot-{k:03d}.png"
                                         for k in range(1, len(plot_pages(take)) + 1)]


def plot(path: Path, take: Take, title: str = "") -> list[Path]:
    """NAME.png at `path` and, for a long take, the pages beside it; returns their paths."""
    pages = plot_pages(take)
    paths = plot_paths(path.parent, take) if path.name == f"{take.name}.png" else [path]
    seconds = take.audio.seconds
    if not pages:
        _plot_span(path, take, 0.0, seconds, title, labels=True)
        return [path]
    _plot_span(path, take, 0.0, seconds, title or f"{take.name}: overview of {len(take.breaths)} breath groups "
               f"({len(pages)} pages of {PAGE_SECONDS:g} s beside it)", labels=False, width=20.0)
    for k, (t0, t1) in enumerate(pages):
        target = paths[k + 1] if len(paths) > k + 1 else path.with_name(f"{path.stem}-plot-{k + 1:03d}.png")
        _plot_span(target, take, t0, t1, f"{take.name}, page {k + 1} of {len(pages)}: {t0:g}-{t1:g} s", labels=True)
    return plot_paths(path.parent, take) if path.name == f"{take.name}.png" else paths


def _plot_span(path: Path, take: Take, t0: float, t1: float, title: str, labels: bool,
               width: float | None = None) -> None:
    plt = load_plotting()

    # About 40 s of take to 14 inches, so that the groups' texts stay readable; at most 60.
    seconds = t1 - t0
    width = width or min(60.0, max(14.0, seconds / 40 * 14))
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(width, 6.5), sharex=True, gridspec_kw={"height_ratios": [3, 2]})
    t, column = signals(take.frames, t0, t1 if t1 < take.audio.seconds else math.inf)
    if len(t):
        top.plot(t, column["lung"], label="lung (share of vital capacity)", color="black", linewidth=1.6)
        top.plot(t, column["thorax"], label="thorax (shape weight)", color="tab:blue", linewidth=1)
        top.plot(t, column["abdomen"], label="abdomen (shape weight)", color="tab:green", linewidth=1, linestyle="--")
        neck = top.twinx()
        neck.plot(t, column["neck"], label="neck pitch (degrees, right)", color="tab:purple", linewidth=1,
                  linestyle=":")
        neck.set_ylabel("neck pitch (degrees)")
        neck.set_ylim(bottom=0)
        lines = top.get_lines() + neck.get_lines()
        top.legend(lines, [line.get_label() for line in lines], loc="upper right", fontsize=8)
    rate = take.audio.sample_rate
    x, low, high = envelope(take.audio, round(t0 * rate), min(len(take.audio), round(t1 * rate)))
    if len(x):
        bottom.fill_between(x, low, high, color="0.3", linewidth=0)
    shown = [b for b in take.breaths if b["speech_end"] > t0 and b["inspiration_start"] < t1]
    inspirations = [(b["inspiration_start"], b["inspiration_end"] - b["inspiration_start"]) for b in shown]
    speech = [(b["speech_start"], b["speech_end"] - b["speech_start"]) for b in shown]
    for ax in (top, bottom):  # one collection each: spans across the whole height
        across = ax.get_xaxis_transform()
        ax.broken_barh(inspirations, (0, 1), transform=across, color="tab:orange", alpha=0.3, linewidth=0)
        ax.broken_barh(speech, (0, 1), transform=across, color="tab:blue", alpha=0.07, linewidth=0)
    if labels:
        for i, b in enumerate(shown):
            label = " ".join(b["text"].split())
            label = label if len(label) <= 28 else label[:26] + "..."
            bottom.text(b["speech_start"], -1.05 - 0.17 * (i % 3), label, fontsize=7, va="top", ha="left",
                        clip_on=False)
    top.set_ylabel("lung, thorax, abdomen")
    top.set_ylim(bottom=0)
    top.set_title(title or f"{take.name}: inspirations (orange) and speech (blue) of {len(take.breaths)} breath groups")
    bottom.set_xlim(t0, t1)
    bottom.set_ylim(-1.55, 1.0)
    bottom.set_ylabel("audio")
    bottom.set_xlabel("seconds")
    # Fixed margins (in inches), not tight_layout: that draws the figure once more, and a
    # take's plots are most of the time of writing its files.
    fig.subplots_adjust(left=0.8 / width, right=1 - 0.8 / width, top=0.92, bottom=0.09, hspace=0.06)
    # zlib's fastest level: a third less time per plot than the default, files a tenth larger.
    fig.savefig(str(path), dpi=100, pil_kwargs={"compress_level": 1})
    plt.close(fig)
    gc.collect()  # a figure is a web of cycles: without this, the pages of a long take pile up


def write_sound(path: Path, sound: Sound) -> None:
    """A 16-bit WAV of `sound`, clipped to -1..1, written a block at a time."""
    with soundfile.SoundFile(str(path), "w", samplerate=sound.sample_rate, channels=sound.channels,
                             subtype="PCM_16", format="WAV") as f:
        for block in sound.blocks():
            f.write(np.clip(block, -1, 1))


def write_take(out: Path, take: Take, sound: Path | None = None, plot_it: bool = True) -> list[Path]:
    """Write the files of a take (the four, its statistics, and the plot's pages) into `out`; returns their
    paths. `sound`, if given, is a finished 16-bit WAV of the take to use as it is (moved into place
    last: the take may be reading it). ``plot_it=False``: no plot."""
    paths = [out / f"{take.name}.wav", out / f"{take.name}-frames.csv", out / f"{take.name}-breaths.json",
             out / f"{take.name}-stats.json"]
    # The statistics read the sound (in libsndfile and numpy, which let go of the GIL) while the
    # frames are formatted: on two cores the two take about as long as the frames alone.
    with ThreadPoolExecutor(max_workers=1) as pool:
        figures = pool.submit(stats.take_stats, take.breaths, take.audio, take.sample_rate)
        if sound is None:
            write_sound(paths[0], take.audio)
        with open(paths[1], "w", encoding="utf-8", newline="") as f:
            write_frames_csv(f, take.frames)
        paths[2].write_text(json.dumps(take.breaths, ensure_ascii=False, indent=1) + "\n")
        paths[3].write_text(stats.stats_json(figures.result()))
    if plot_it:
        paths += plot(out / f"{take.name}.png", take)
    if sound is not None:
        os.replace(sound, paths[0])
    return paths


def take_from_render(name: str, text: str, work: Path, stems: bool) -> Take:
    """A take from what BreatherRender wrote into `work`: the sound, the frames at the frame
    rate of info.tsv, timeline.tsv. The sound and the frames stay in their files."""
    audio = Sound(path=work / ("stems.wav" if stems else "take.wav"), channels=2)
    frames = FramesFile(work / "frames", audio.seconds, frame_rate(work / "info.tsv"))
    return Take(name, audio, frames, breaths(text, read_timeline(work / "timeline.tsv")))


def take_from_demo(name: str, text: str, work: Path) -> Take:
    """A take from what demo.scd wrote into `work`: demo.wav, frames.tsv, timeline.tsv."""
    audio = Sound(path=work / "demo.wav", channels=2)
    frames = read_frames_tsv(work / "frames.tsv")
    return Take(name, audio, frames, breaths(text, read_timeline(work / "timeline.tsv")))
