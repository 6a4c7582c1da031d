"""The four files of a take: the sound, the frames, the breath groups, and a plot.

A take is what a real-time run (``make demo``) or an offline render (``breather render``)
leaves behind: ``NAME.wav`` (speech and breath sounds), ``NAME-frames.csv`` (every frame:
``time,state,lung,thorax,abdomen,neck,nostril,mouth,frame``), ``NAME-breaths.json`` (each
breath group with its text, character offsets, inspiration and speech times in seconds from
the start of the recording, and the lung volume it was breathed in to) and ``NAME.png``, a
plot in the manner of Figure 4 of the paper: lung, thorax, abdomen and neck as a saw-tooth
above the waveform, with the inspirations, the speech and each group's text marked.

SuperCollider writes a ``timeline.tsv`` (byte offsets and times, numbers only), the sound,
and the frames (real time: a CSV; offline: ``frames.wav``, one sample of seven control
values a frame); this module does the rest. Numbers are written with fixed precision,
so the same take gives the same files, byte for byte.
"""

from __future__ import annotations

import csv
import io
import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import soundfile

from breather.protocol import state_label

FRAME_COLUMNS = ["time", "state", "lung", "thorax", "abdomen", "neck", "nostril", "mouth", "frame"]


@dataclass(frozen=True)
class Take:
    name: str
    audio: np.ndarray  # frames x 2, float
    sample_rate: int
    frames: list[list]  # rows of FRAME_COLUMNS
    breaths: list[dict]


def read_timeline(path: Path) -> list[dict]:
    rows = list(csv.DictReader(path.read_text().splitlines(), delimiter="\t"))
    return [{k: (v if k == "status" else float(v)) for k, v in row.items()} for row in rows]


def breaths(text: str, timeline: list[dict], shift: float = 0.0) -> list[dict]:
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


def frames_from_buffer(values: np.ndarray, duration: float, rate: int = 60) -> list[list]:
    """Frames from the render's frame buffer: one row of seven control values per frame."""
    count = min(values.shape[0], int(duration * rate))
    rows = []
    for k in range(count):
        v = values[k]
        rows.append([k / rate, state_label(float(v[6])), *map(float, v[:6]), k + 1])
    return rows


def frames_csv(rows: list[list]) -> str:
    buf = io.StringIO()
    buf.write(",".join(FRAME_COLUMNS) + "\n")
    for row in rows:
        time, state, *values, frame = row
        buf.write(f"{time:.6f},{state}," + ",".join(f"{v:.6f}" for v in values) + f",{int(frame)}\n")
    return buf.getvalue()


def read_frames_csv(path: Path) -> list[list]:
    rows = []
    for row in csv.DictReader(path.read_text().splitlines()):
        rows.append([float(row["time"]), row["state"], *(float(row[c]) for c in FRAME_COLUMNS[2:8]), int(row["frame"])])
    return rows


def load_plotting():
    """matplotlib's pyplot on the Agg backend (no display needed)."""
    import matplotlib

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
        t = np.array([r[0] for r in take.frames])
        column = {name: np.array([r[i] for r in take.frames]) for i, name in enumerate(FRAME_COLUMNS) if 2 <= i <= 5}
        top.plot(t, column["lung"], label="lung (share of vital capacity)", color="black", linewidth=1.6)
        top.plot(t, column["thorax"], label="thorax (shape weight)", color="tab:blue", linewidth=1)
        top.plot(t, column["abdomen"], label="abdomen (shape weight)", color="tab:green", linewidth=1, linestyle="--")
        neck = top.twinx()
        neck.plot(t, column["neck"], label="neck pitch (degrees, right)", color="tab:purple", linewidth=1, linestyle=":")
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
        ax.broken_barh(inspirations, (0, 1), transform=ax.get_xaxis_transform(), color="tab:orange", alpha=0.3, linewidth=0)
        ax.broken_barh(speech, (0, 1), transform=ax.get_xaxis_transform(), color="tab:blue", alpha=0.07, linewidth=0)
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


def write_take(out: Path, take: Take, frames_text: str | None = None, sound: Path | None = None) -> list[Path]:
    """Write the four files of a take into `out`; returns their paths. `sound`, if given,
    is a finished 16-bit WAV of the take to use as it is."""
    paths = [out / f"{take.name}.wav", out / f"{take.name}-frames.csv", out / f"{take.name}-breaths.json",
             out / f"{take.name}.png"]
    if sound is not None:
        os.replace(sound, paths[0])
    else:
        soundfile.write(str(paths[0]), np.clip(take.audio, -1, 1), take.sample_rate, subtype="PCM_16", format="WAV")
    paths[1].write_text(frames_text if frames_text is not None else frames_csv(take.frames))
    paths[2].write_text(json.dumps(take.breaths, ensure_ascii=False, indent=1) + "\n")
    plot(paths[3], take)
    return paths


def take_from_render(name: str, text: str, work: Path, stems: bool) -> Take:
    """A take from what BreatherRender wrote into `work`."""
    sound = work / ("stems.wav" if stems else "take.wav")
    audio, rate = soundfile.read(str(sound), dtype="float32", always_2d=True)
    values, _ = soundfile.read(str(work / "frames.wav"), dtype="float32", always_2d=True)
    frames = frames_from_buffer(values, audio.shape[0] / rate)
    return Take(name, audio[:, :2], rate, frames, breaths(text, read_timeline(work / "timeline.tsv")))
