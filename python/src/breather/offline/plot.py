"""A take's plot, NAME.png, in the manner of Figure 4 of the paper: lung, thorax, abdomen
and neck as a saw-tooth above the waveform, with the inspirations, the speech and each
group's text marked.

It needs matplotlib (the ``plot`` extra), imported only when a plot is drawn, and not at all
with ``plot=False`` (``breather render --no-plot``). It is drawn from a decimated envelope
(``PLOT_COLUMNS`` columns of minimum and maximum), so that its cost is bounded whatever the
length of the take. A take up to ``PAGE_SECONDS`` long gets one plot, NAME.png; a longer one
gets NAME.png as an overview of the whole take (the envelope, without the groups' texts) and
pages NAME-plot-001.png, NAME-plot-002.png... of ``PAGE_SECONDS`` each, drawn as the single
plot is, with every group's text.

The overview and pages of a long take are drawn in two processes at once: a helper process
(``PLOT_HELPERS``) takes them from the first, while this one first does what it is given to do
meanwhile (writing the take's other files) and then takes them from the last, each drawing the
ones the other has not begun. One helper, not one per core: each drawing process holds about
125 MB at its peak, and two of them keep the render's processes within their memory goal.
"""

from __future__ import annotations

import gc
import math
import multiprocessing
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from breather.offline.plotting import PLOT_MISSING
from breather.offline.takefiles import BLOCK_FRAMES, Frame, FramesFile, ReportError, Sound, Take

# The columns of minimum and maximum a plot's waveform (and, past twice as many frames, its
# control signals) is drawn from: as a plot of every sample looks, at a bounded cost.
PLOT_COLUMNS = 4000
# A take longer than this gets an overview and pages of this length (see the module's words).
PAGE_SECONDS = 180.0
# The processes that draw a long take's plots beside this one (the module's words).
PLOT_HELPERS = 1
# The shades of the inspirations and the speech; BreatherScope's are the same colours (held
# together by test_protocol_sc).
INSPIRATION_COLOR = "tab:orange"
SPEECH_COLOR = "tab:blue"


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


class Span(NamedTuple):
    """One plot to draw: the take's time from `t0` to `t1` seconds into `path`."""

    path: Path
    t0: float
    t1: float
    title: str
    labels: bool
    width: float | None = None


def plot_spans(path: Path, take: Take, title: str = "") -> list[Span]:
    """The plots of a take: NAME.png at `path`, and for a long take the pages beside it."""
    pages = plot_pages(take)
    seconds = take.audio.seconds
    if not pages:
        return [Span(path, 0.0, seconds, title, labels=True)]
    paths = plot_paths(path.parent, take) if path.name == f"{take.name}.png" else [path]
    spans = [Span(path, 0.0, seconds, title or f"{take.name}: overview of {len(take.breaths)} breath groups "
                  f"({len(pages)} pages of {PAGE_SECONDS:g} s beside it)", labels=False, width=20.0)]
    for k, (t0, t1) in enumerate(pages):
        target = paths[k + 1] if len(paths) > k + 1 else path.with_name(f"{path.stem}-plot-{k + 1:03d}.png")
        spans.append(Span(target, t0, t1, f"{take.name}, page {k + 1} of {len(pages)}: {t0:g}-{t1:g} s", labels=True))
    return spans


def plot(path: Path, take: Take, title: str = "", meanwhile: Callable[[], object] | None = None) -> list[Path]:
    """NAME.png at `path` and, for a long take, the pages beside it; returns their paths.
    `meanwhile` is called first, while a helper process begins on a long take's plots."""
    spans = plot_spans(path, take, title)
    if len(spans) == 1 or PLOT_HELPERS < 1:
        if meanwhile is not None:
            meanwhile()
        for span in spans:
            _plot_span(take, span)
    else:
        _plot_beside(take, spans, meanwhile)
    return [span.path for span in spans]


def _plot_beside(take: Take, spans: list[Span], meanwhile: Callable[[], object] | None) -> None:
    # Spawned, not forked: this process may have threads (a fork copies their locks as they are).
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(PLOT_HELPERS, mp_context=context, initializer=load_plotting) as helpers:
        futures = [helpers.submit(_plot_span, take, span) for span in spans]
        if meanwhile is not None:
            meanwhile()
        for span, future in reversed(list(zip(spans, futures, strict=True))):
            if future.cancel():  # not begun by a helper: drawn here
                _plot_span(take, span)
        for span, future in zip(spans, futures, strict=True):
            _result_or_draw(take, span, future)


def _result_or_draw(take: Take, span: Span, future: Future[None]) -> None:
    if future.cancelled():
        return
    try:
        future.result()
    except BrokenProcessPool:  # a helper that died (out of memory, a signal): drawn here instead
        _plot_span(take, span)


def _plot_span(take: Take, span: Span) -> None:
    plt = load_plotting()
    path, t0, t1, title, labels, width = span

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
        ax.broken_barh(inspirations, (0, 1), transform=across, color=INSPIRATION_COLOR, alpha=0.3, linewidth=0)
        ax.broken_barh(speech, (0, 1), transform=across, color=SPEECH_COLOR, alpha=0.07, linewidth=0)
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
