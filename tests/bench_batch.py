"""Benchmark: `breather batch` of many short dialogue lines, lines per second against workers.

Makes LINES short lines (default 1,000: the sentences of the genre texts, numbered so that
none repeats) and renders them with --no-plot into a fresh folder and a fresh render cache,
with 1, 2 and N (the cores) local workers, and, with --dask, on a Dask LocalCluster of N
worker processes. Prints lines per second and the scaling efficiency (the speed-up over
1 worker, divided by the workers).
Run: .venv/bin/python tests/bench_batch.py [LINES] [--dask]

Measured 2026-12-15, 1,000 lines, on a machine of 2 cores (so N is 2, and only 1 and 2
workers run), the sidecar's TTS worker starting after sclang's compile: 1 worker 330.6 s,
3.02 lines/s; 2 workers 279.0 s, 3.58 lines/s, efficiency 59%; a Dask LocalCluster of 2
worker processes 307.7 s, 3.25 lines/s, efficiency 54%. Two sessions at once share the 2
cores (each is sclang, scsynth in NRT, a sidecar and the report).

Measured 2026-12-18, 200 lines (1,915 s of audio): 1 worker 46.5-55.1 s, 34.8x; 2 workers
34.1-36.9 s, 5.4-5.9 lines/s, 56.2x real time (goal 120x), 0.34 s of a worker's time a line.
Where it goes (a session of 8 lines against one of 32, CPU time): each line 0.17 s, of which
scsynth 0.12 s (its start alone, plugins and tables, 0.075 s: one NRT scsynth a take); each
session 2.6 s (sclang's compile 0.8 s, the Python processes 1.8 s). 120x needs about 0.17 s of
a core a line in all: one NRT scsynth a session and sessions of 40 lines or more, and longer
sessions change espeak-ng's sound of their later lines (see the module's words of batch.py).
"""

from __future__ import annotations

import csv
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import soundfile

HERE = Path(__file__).parent
GOAL = 120.0  # issue 23: audio over wall time on 200 one-sentence lines, 2 workers, --no-plot
BREATHER = shutil.which("breather", path=str(Path(sys.executable).parent)) or "breather"


def short_lines(count: int) -> list[tuple[str, str]]:
    sentences: list[str] = []
    for name in ("news.txt", "classic.txt", "dialogue.txt"):
        text = (HERE / "python" / "data" / "genres" / name).read_text(encoding="utf-8")
        sentences += [s.strip() for s in re.split(r"(?<=[.!?])\s+", text) if len(s.split()) >= 3]
    return [(f"line-{i:05d}", f"{sentences[i % len(sentences)]} Line {i}.") for i in range(count)]


def run_batch(lines: list[tuple[str, str]], extra: list[str]) -> tuple[float, float]:
    """The wall time of a batch of the lines, and the seconds of audio it rendered."""
    with tempfile.TemporaryDirectory() as tmp:
        source = Path(tmp) / "lines.csv"
        with open(source, "w", newline="", encoding="utf-8") as f:
            writer = csv.writer(f)
            writer.writerow(["id", "text"])
            writer.writerows(lines)
        env = {**os.environ, "XDG_CACHE_HOME": str(Path(tmp) / "cache")}
        started = time.perf_counter()
        result = subprocess.run([BREATHER, "batch", str(source), "--out", str(Path(tmp) / "out"), "--no-plot",
                                 "--quiet", *extra], env=env, capture_output=True, text=True)
        wall = time.perf_counter() - started
        if result.returncode != 0:
            raise SystemExit(f"batch failed: {result.stderr}")
        audio = sum(soundfile.info(str(take)).duration for take in (Path(tmp) / "out").glob("*.wav"))
    return wall, audio


def main() -> None:
    count = next((int(a) for a in sys.argv[1:] if a.isdigit()), 1000)
    cores = len(os.sched_getaffinity(0))
    lines = short_lines(count)
    print(f"{count} lines, {cores} cores")
    base = None
    for workers in dict.fromkeys([1, 2, cores]):
        wall, audio = run_batch(lines, ["--workers", str(workers)])
        speed = count / wall
        base = base or speed
        print(f"{workers} worker(s): {wall:.1f} s, {speed:.2f} lines/s, efficiency {speed / base / workers:.0%}; "
              f"{audio:.0f} s of audio, {audio / wall:.1f}x real time (goal with 2 workers: >= {GOAL:g}x); "
              f"{workers * wall / count:.3f} s of a worker's time a line", flush=True)
    if "--dask" in sys.argv:
        from distributed import LocalCluster

        with LocalCluster(n_workers=cores, threads_per_worker=1, processes=True, host="127.0.0.1",
                          dashboard_address=None) as cluster:
            wall, _ = run_batch(lines, ["--scheduler", cluster.scheduler_address])
        speed = count / wall
        print(f"Dask LocalCluster, {cores} worker processes: {wall:.1f} s, {speed:.2f} lines/s, "
              f"efficiency {speed / (base or speed) / cores:.0%}", flush=True)


if __name__ == "__main__":
    main()
