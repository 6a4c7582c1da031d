"""Benchmark: a dialogue render against a render of the same words as one text.

Makes a dialogue of about MINUTES of speech (benchtext.long_text, default 2), one sentence
a turn, the turns shared out in order among CHARACTERS (default 3) characters of different
presets, and renders it with ``breather render --dialogue --no-plot``; then renders the
same sentences, one text, with ``breather render --no-plot``. Each gets a cold render cache
(every group spoken by espeak-ng anew). Printed: each render's wall time, its audio length
over it (times real time), the ratio of the two wall times (what the stems, the turns and a
rig per character cost; machine speed cancels out), and the peak memory of each process tree.
Run: .venv/bin/python tests/bench_dialogue.py [MINUTES [CHARACTERS]]
"""

from __future__ import annotations

import os
import re
import shutil
import sys
import tempfile
from pathlib import Path

import soundfile
from benchtext import long_text, run_measured

BREATHER = shutil.which("breather", path=str(Path(sys.executable).parent)) or "breather"
# Presets to tell the characters apart: some of BreathParams' (its help lists them all).
PRESETS = ("calm", "elderly", "anxious", "loud", "neutral", "asthmatic")


def sentences(text: str) -> list[str]:
    return [s.strip() for s in re.split(r"(?<=[.!?])\s+", " ".join(text.split())) if s.strip()]


def render(args: list[str], tmp: Path, label: str) -> tuple[float, int]:
    env = {**os.environ, "XDG_CACHE_HOME": str(tmp / f"cache-{label}")}
    run = run_measured([BREATHER, "render", *args, "--quiet", "--no-plot"], env)
    if run.result.returncode != 0:
        raise SystemExit(f"{label} render failed: {run.result.stderr}")
    return run.wall, run.rss_kb


def main() -> None:
    minutes = float(sys.argv[1]) if len(sys.argv) > 1 else 2.0
    count = int(sys.argv[2]) if len(sys.argv) > 2 else 3
    names = [f"c{k}" for k in range(count)]
    said = sentences(long_text(minutes))
    with tempfile.TemporaryDirectory() as folder:
        tmp = Path(folder)
        cast = [f"@{name} preset={PRESETS[k % len(PRESETS)]} seed={k + 1}\n" for k, name in enumerate(names)]
        turns = [f"{names[i % count]}: {s}\n" for i, s in enumerate(said)]
        (tmp / "scene.txt").write_text("".join(cast + turns))
        (tmp / "text.txt").write_text(" ".join(said) + "\n")
        d_wall, d_rss = render(["--dialogue", str(tmp / "scene.txt"), "--out", str(tmp / "dialogue")], tmp, "dialogue")
        t_wall, t_rss = render([str(tmp / "text.txt"), "--out", str(tmp / "text")], tmp, "text")
        d_audio = soundfile.info(str(tmp / "dialogue" / "scene.wav")).duration
        t_audio = soundfile.info(str(tmp / "text" / "text.wav")).duration
    print(f"dialogue: {len(said)} turns of {count} characters, {d_audio:.0f} s of audio: {d_wall:.2f} s wall -> "
          f"{d_audio / d_wall:.1f}x real time; peak RSS {d_rss / 1024:.0f} MiB")
    print(f"one text, the same words: {t_audio:.0f} s of audio: {t_wall:.2f} s wall -> {t_audio / t_wall:.1f}x real "
          f"time; peak RSS {t_rss / 1024:.0f} MiB")
    print(f"dialogue / one text: {d_wall / t_wall:.2f}x the wall time, {d_audio / t_audio:.2f}x the audio")


if __name__ == "__main__":
    main()
