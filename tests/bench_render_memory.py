"""Benchmark: peak memory of `breather render` against the length of the take.

Renders texts of about 1, 10 and 60 minutes of speech (benchtext.long_text: the genre
texts repeated with words swapped, so that every group is new to a cold render cache) and
prints, for each, the length of the take, the wall time, and the peak memory of the whole
process tree (`breather render`, sclang, scsynth in NRT mode, the sidecar and its TTS
workers), as the sum of RSS and the sum of PSS (shared pages divided among the processes).
The goal: flat, whatever the length, and at most 300 MB.
Run: .venv/bin/python tests/bench_render_memory.py [MINUTES ...] [--no-plot]

Measured 2026-12-15 on 2 cores (Debian's Qt sclang 3.13), peak RSS (PSS) for 1, 10, 60 min:
before: 318 (279), 333 (294), 316 (278) MiB; after: 270 (251), 256 (238), 269 (251) MiB.
The peak, whatever the length, is sclang compiling its class library: 210-222 MiB for
about 0.1 s (its method table), then 120. Before, the sidecar started its TTS worker then
(48 MiB render process, 48 MiB sidecar, 12 MiB multiprocessing's resource tracker, the
worker); now the render's process and the sidecar hold no numpy then (29 MiB each) and the
worker starts on sclang's "compile done". After the compile: asking for the groups, 247-254
MiB for 1-60 min (sclang 120, sidecar 58-63, worker 25, tracker 12, render 29); the NRT
render, 210-243 MiB (sclang 122-137, scsynth 23-29, the render's process 62-74 with
matplotlib loading); writing the take, the render's process alone (at most 143 MiB).
Sampled every 20 ms (this benchmark samples every 50 ms and may miss part of the 0.1 s).
Since the NRT render streams (it runs while the groups are asked for, BreatherNRTStream),
scsynth's 23-29 MiB come on top of that phase: 271 (252), 281 (263), 284 (252) MiB for 1, 10
and 60 minutes (2026-12-15, with the plot), still flat and under 300 MB (284 MiB is 298 MB).
With num2words and pyphen imported at their first use, the render's process and the sidecar
hold 25 MiB each while sclang compiles: 263 (246), 267 (246), 274 (246) MiB (2026-12-15).
Loading the sidecar's pronouncing dictionary (11 MiB) then, instead of on "compile done",
raised the peak to 287 MiB on 60 minutes (301 MB): it waits for "compile done".
"""

from __future__ import annotations

import os
import shutil
import sys
import tempfile
from pathlib import Path

import soundfile
from benchtext import long_text, run_measured

BREATHER = shutil.which("breather", path=str(Path(sys.executable).parent)) or "breather"


def main() -> None:
    minutes = [float(a) for a in sys.argv[1:] if not a.startswith("--")] or [1.0, 10.0, 60.0]
    extra = ["--no-plot"] if "--no-plot" in sys.argv else []
    print(f"{'text':>8} {'audio':>9} {'words':>7} {'wall':>8} {'speed':>7} {'peak RSS':>9} {'peak PSS':>9}")
    for length in minutes:
        with tempfile.TemporaryDirectory() as tmp:
            source = Path(tmp) / "take.txt"
            text = long_text(length)
            source.write_text(text)
            env = {**os.environ, "XDG_CACHE_HOME": str(Path(tmp) / "cache")}
            wall, rss, pss, _, result = run_measured([BREATHER, "render", str(source), "--out",
                                                      str(Path(tmp) / "out"), "--quiet", *extra], env)
            if result.returncode != 0:
                raise SystemExit(f"render of {length:g} min failed: {result.stderr}")
            audio = soundfile.info(str(Path(tmp) / "out" / "take.wav")).duration
        print(f"{length:>6g} m {audio:>7.0f} s {len(text.split()):>7} {wall:>6.1f} s {audio / wall:>6.1f}x "
              f"{rss / 1024:>5.0f} MiB {pss / 1024:>5.0f} MiB", flush=True)


if __name__ == "__main__":
    main()
