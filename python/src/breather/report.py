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
state is its numeric code). Offline (``BreatherRender``) they are ``frames.wav``, one sample
of seven control values per frame, at the frame rate that ``info.tsv`` gives (lines of
``key<TAB>value``: ``frameRate``, ``sampleRate``). Both become NAME-frames.csv through one
function, ``frames_csv``, with fixed precision, so the same take gives the same files, byte
for byte, and a live take's frames look like an offline one's.

The plot needs matplotlib (the ``plot`` extra); it is imported only when a plot is drawn.
"""

from __future__ import annotations

import csv
import importlib.util
import io
import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import soundfile

from breather import stats
from breather.protocol import state_label

# The columns of demo.scd's frames.tsv, as it writes them.
FRAMES_TSV_COLUMNS = ["frame", "time", "lung", "thorax", "abdomen", "neck", "nostril", "mouth", "state"]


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


class ReportError(ValueError):
    """What SuperCollider wrote is missing or malformed; the message names the file."""


@dataclass(frozen=True)
class Take:
    name: str
    audio: np.ndarray  # frames x 2, float
    sample_rate: int
    frames: list[Frame]
    breaths: list[dict[str, Any]]


def read_timeline(path: Path) -> list[dict[str, Any]]:
    rows = list(csv.DictReader(path.read_text().splitlines(), delimiter="\t"))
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
    value = read_info(info_path).get("frameRate")
    if value is None:
        raise ReportError(f"{info_path} gives no frameRate")
    try:
        rate = float(value)
    except ValueError:
        rate = math.nan
    if not 0 < rate < math.inf:
        raise ReportError(f"{info_path}: frameRate {value!r} is not a positive number")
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
    frames = []
    for k, v in enumerate(values[:count].tolist()):
        lung, thorax, abdomen, neck, nostril, mouth, state = v[:7]
        frames.append(Frame(k / rate, state_label(state), lung, thorax, abdomen, neck, nostril, mouth, k + 1))
    return frames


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


def frames_csv(frames: list[Frame]) -> str:
    """NAME-frames.csv: FRAME_COLUMNS, times and values with six decimals."""
    buf = io.StringIO()
    buf.write(",".join(FRAME_COLUMNS) + "\n")
    for f in frames:
        values = (f.lung, f.thorax, f.abdomen, f.neck, f.nostril, f.mouth)
        buf.write(f"{f.time:.6f},{f.state}," + ",".join(f"{v:.6f}" for v in values) + f",{f.frame}\n")
    return buf.getvalue()


PLOT_MISSING = "the take's plot needs matplotlib: install the plot extra (pip install 'breather[plot]')"


def can_plot() -> bool:
    """Whether matplotlib is installed, without importing it (that takes a while)."""
    return importlib.util.find_spec("matplotlib") is not None


def load_plotting() -> Any:
    """matplotlib's pyplot on the Agg backend (no display needed)."""
    try:
        import matplotlib
    except ImportError:
        raise ReportError(PLOT_MISSING) from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot(path: Path, take: Take, title: str = "") -> None:
    plt = load_plotting()

    # About 40 s of take to 14 inches, so that the groups' texts stay readable; at most 60.
    seconds = len(take.audio) / take.sample_rate
    width = min(60.0, max(14.0, seconds / 40 * 14))
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(width, 6.5), sharex=True, gridspec_kw={"height_ratios": [3, 2]})
    if take.frames:
        t = np.array([f.time for f in take.frames])
        column = {name: np.array([getattr(f, name) for f in take.frames])
                  for name in ("lung", "thorax", "abdomen", "neck")}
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
    audio = take.audio.mean(axis=1) if take.audio.ndim == 2 else take.audio
    # The waveform as its envelope, 4000 columns of min and max: as a plot of every sample looks.
    columns = max(1, len(audio) // 4000)
    usable = len(audio) // columns * columns
    if usable:
        shaped = audio[:usable].reshape(-1, columns)
        x = (np.arange(shaped.shape[0]) * columns + columns / 2) / take.sample_rate
        bottom.fill_between(x, shaped.min(axis=1), shaped.max(axis=1), color="0.3", linewidth=0)
    inspirations = [(b["inspiration_start"], b["inspiration_end"] - b["inspiration_start"]) for b in take.breaths]
    speech = [(b["speech_start"], b["speech_end"] - b["speech_start"]) for b in take.breaths]
    for ax in (top, bottom):  # one collection each: spans across the whole height
        across = ax.get_xaxis_transform()
        ax.broken_barh(inspirations, (0, 1), transform=across, color="tab:orange", alpha=0.3, linewidth=0)
        ax.broken_barh(speech, (0, 1), transform=across, color="tab:blue", alpha=0.07, linewidth=0)
    for i, b in enumerate(take.breaths):
        label = " ".join(b["text"].split())
        label = label if len(label) <= 28 else label[:26] + "..."
        bottom.text(b["speech_start"], -1.05 - 0.17 * (i % 3), label, fontsize=7, va="top", ha="left", clip_on=False)
    top.set_ylabel("lung, thorax, abdomen")
    top.set_ylim(bottom=0)
    top.set_title(title or f"{take.name}: inspirations (orange) and speech (blue) of {len(take.breaths)} breath groups")
    bottom.set_ylim(-1.55, 1.0)
    bottom.set_ylabel("audio")
    bottom.set_xlabel("seconds")
    fig.tight_layout()
    fig.savefig(str(path), dpi=100)
    plt.close(fig)


def write_take(out: Path, take: Take, sound: Path | None = None) -> list[Path]:
    """Write the files of a take (the four, and its statistics) into `out`; returns their paths. `sound`, if given,
    is a finished 16-bit WAV of the take to use as it is."""
    paths = [out / f"{take.name}.wav", out / f"{take.name}-frames.csv", out / f"{take.name}-breaths.json",
             out / f"{take.name}-stats.json", out / f"{take.name}.png"]
    if sound is not None:
        os.replace(sound, paths[0])
    else:
        soundfile.write(str(paths[0]), np.clip(take.audio, -1, 1), take.sample_rate, subtype="PCM_16", format="WAV")
    paths[1].write_text(frames_csv(take.frames))
    paths[2].write_text(json.dumps(take.breaths, ensure_ascii=False, indent=1) + "\n")
    paths[3].write_text(stats.stats_json(stats.take_stats(take.breaths, take.audio, take.sample_rate)))
    plot(paths[4], take)
    return paths


def _read_sound(path: Path) -> tuple[np.ndarray, int]:
    try:
        audio, rate = soundfile.read(str(path), dtype="float32", always_2d=True)
    except (OSError, RuntimeError) as error:  # soundfile raises LibsndfileError, a RuntimeError
        raise ReportError(f"cannot read {path}: {error}") from None
    return audio, int(rate)


def take_from_render(name: str, text: str, work: Path, stems: bool) -> Take:
    """A take from what BreatherRender wrote into `work`: the sound, frames.wav at the frame
    rate of info.tsv, timeline.tsv."""
    audio, rate = _read_sound(work / ("stems.wav" if stems else "take.wav"))
    values, _ = _read_sound(work / "frames.wav")
    frames = frames_from_buffer(values, audio.shape[0] / rate, frame_rate(work / "info.tsv"))
    return Take(name, audio[:, :2], rate, frames, breaths(text, read_timeline(work / "timeline.tsv")))


def take_from_demo(name: str, text: str, work: Path) -> Take:
    """A take from what demo.scd wrote into `work`: demo.wav, frames.tsv, timeline.tsv."""
    audio, rate = _read_sound(work / "demo.wav")
    frames = read_frames_tsv(work / "frames.tsv")
    return Take(name, audio, rate, frames, breaths(text, read_timeline(work / "timeline.tsv")))
