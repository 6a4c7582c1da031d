"""Benchmark: the speed of offline renders, TTS included, as multiples of real time.

Renders a text of about 1 minute and one of about 20 minutes of speech (benchtext.long_text),
each into a fresh render cache so that every group is spoken by espeak-ng anew, with the plot
and with --no-plot. Goals (issue 23): with the plot, at least 150x on the 20-minute text, and
within 1.3x of the --no-plot wall time on both. Beside each figure go the peak memory of the
render's process tree (sum of RSS) and three limits that this machine sets, each the audio's
length over a time: espeak-ng's (the sum of its synthesis time for the text's breath groups,
timed one after another in this process, divided by the cores), scsynth's (the CPU time of the
NRT render, which runs on one core whatever the cores) and that of all the render's work (the
CPU time of every process of the render, divided by the cores); the CPU times are sampled every
0.05 s (benchtext). Each figure is also given as its share of the limit of all the work, and the
plot's cost as the wall time with it over the wall time without it. Then the same text with the
shipped Piper voice (--no-plot), against Piper alone on the same groups in this process (the
limit a Piper render has), with its peak memory.
Run: .venv/bin/python tests/bench_render.py [MINUTES ...] [--espeak-only]

Measured 2026-12-18 on 2 cores, one run each, the code before issue 23's changes (0c9079f) and
after, in turn: 20 min with the plot 13.91 s (77x) -> 8.83 s (122x, 0.77 of the limit of all
the work), --no-plot 6.08 s (177x) -> 4.62 s (233x, 0.74), the plot's wall time over
--no-plot's 2.29 -> 1.91 (goal 1.3, not met: the plot is 6.9 s of CPU, half of all the work);
1 min, the ratio 1.94 -> 1.51. Peak RSS 276-282 MiB before and after. With the Piper voice
(3 min): 6.5x to 9.1x real time, 0.43 to 0.56 of Piper alone on the same groups (goal 0.8, not
met: 3 s from sclang's compile to the first group, and Piper's worker, niced, shares the cores),
peak RSS 561-576 MiB (goal 500, not met: the Piper worker holds 290-310 MB while it speaks, its
decoder's tensors for a group; the rest of the tree about 260 MB).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import soundfile
from benchtext import long_text, run_measured

from breather.protocol import DEFAULT_RATE

BREATHER = shutil.which("breather", path=str(Path(sys.executable).parent)) or "breather"
# Issue 23: with the plot, at least 150x on 20 minutes (the 60x goal on a cold minute is retired:
# its fixed costs are sclang's, Python's and the first group's), and on both lengths a wall time
# within PLOT_GOAL of --no-plot's.
GOALS = {20.0: 150.0}
PLOT_GOAL = 1.3
# Issue 21: with the shipped Piper voice, at least this share of Piper's own throughput on the
# same groups, in at most this much memory (the render's process tree).
PIPER_VOICE = "piper:en_US-joe-medium"
PIPER_GOAL = 0.8
PIPER_MEMORY_GOAL = 500


def cores() -> int:
    return len(os.sched_getaffinity(0))


def synthesis_seconds(source: Path, voice: str = "") -> float:
    """The synthesis time of every breath group of the text (as `breather parse` places them with
    the default budget), one after another in this process, through Breather's own engine for
    `voice`: espeak-ng's for "", Piper's (loaded first, untimed; its session on all of
    piper_engine.THREADS) for a piper: id."""
    groups = json.loads(subprocess.run([BREATHER, "parse", "--json", str(source)], capture_output=True, text=True,
                                       check=True).stdout)
    engine: Any
    if voice:
        from breather.sidecar.piper_engine import PiperEngine

        engine = PiperEngine()
        engine.load(voice)
    else:
        from breather.sidecar.tts import Pyttsx3Engine

        engine = Pyttsx3Engine()
    total = 0.0
    with tempfile.TemporaryDirectory() as tmp:
        for i, group in enumerate(groups):
            spoken = group.get("spoken") or group.get("text", "")
            if not spoken.strip():
                continue
            started = time.perf_counter()
            engine.render(spoken, str(Path(tmp) / f"{i}.wav"), DEFAULT_RATE, 1.0, voice)
            total += time.perf_counter() - started
    return total


def render_piper(source: Path, tmp: Path, length: float) -> None:
    """A render with the shipped Piper voice (--no-plot), against Piper alone on the same groups."""
    alone = synthesis_seconds(source, PIPER_VOICE)
    env = {**os.environ, "XDG_CACHE_HOME": str(tmp / "cache-piper")}
    # The voice's rewritten graph, made once on a machine (piper_engine.rewritten_path), made here
    # first: the render's cache is cold, not the voice.
    subprocess.run([sys.executable, "-c", "from breather.sidecar import piper_engine, piper_voices; "
                    f"piper_engine.load_voice(piper_voices.find_voice({PIPER_VOICE!r}))"], env=env, check=True)
    out = tmp / "out-piper"
    run = run_measured([BREATHER, "render", str(source), "--out", str(out), "--quiet", "--no-plot",
                        "--voice", PIPER_VOICE], env)
    if run.result.returncode != 0:
        raise SystemExit(f"render failed: {run.result.stderr}")
    audio = soundfile.info(str(out / "take.wav")).duration
    speed, limit = audio / run.wall, audio / alone
    print(f"{length:g} min text, {PIPER_VOICE}, cold cache --no-plot: {run.wall:.2f} s wall -> {speed:.1f}x real "
          f"time, {speed / limit:.2f} of Piper's own throughput (goal >= {PIPER_GOAL:g}; Piper alone on its groups: "
          f"{alone:.1f} s, {limit:.1f}x); peak RSS {run.rss_kb / 1024:.0f} MiB (goal <= {PIPER_MEMORY_GOAL} MiB)",
          flush=True)


def main() -> None:
    minutes = [float(a) for a in sys.argv[1:] if not a.startswith("--")] or [1.0, 20.0]
    print(f"cores: {cores()}")
    for length in minutes:
        with tempfile.TemporaryDirectory() as tmp:
            source = Path(tmp) / "take.txt"
            text = long_text(length)
            source.write_text(text)
            limit_cpu = synthesis_seconds(source)
            walls = []
            for extra in ([], ["--no-plot"]):
                cache = Path(tmp) / f"cache{len(extra)}"
                env = {**os.environ, "XDG_CACHE_HOME": str(cache)}
                out = Path(tmp) / f"out{len(extra)}"
                run = run_measured([BREATHER, "render", str(source), "--out", str(out), "--quiet", *extra], env)
                if run.result.returncode != 0:
                    raise SystemExit(f"render failed: {run.result.stderr}")
                audio = soundfile.info(str(out / "take.wav")).duration
                goal = GOALS.get(length) if not extra else None
                walls.append(run.wall)
                nrt, work = run.cpu.get("scsynth", 0.0), sum(run.cpu.values())
                speed, limit = audio / run.wall, audio / (work / cores())
                print(f"{length:g} min text ({len(text.split())} words, {audio:.0f} s of audio), cold cache"
                      f"{' ' + extra[0] if extra else ', with the plot'}: {run.wall:.2f} s wall -> "
                      f"{speed:.1f}x real time{f' (goal >= {goal:g}x)' if goal else ''}, "
                      f"{speed / limit:.2f} of the limit of all the work; limits: "
                      f"espeak-ng {audio / (limit_cpu / cores()):.0f}x ({limit_cpu:.1f} s of synthesis / {cores()} "
                      f"cores), NRT {audio / nrt:.0f}x ({nrt:.1f} s of scsynth, one core), all the work "
                      f"{limit:.0f}x ({work:.1f} s of CPU / {cores()} cores); "
                      f"peak RSS {run.rss_kb / 1024:.0f} MiB", flush=True)
            print(f"{length:g} min: the plot's wall time over --no-plot's {walls[0] / walls[1]:.2f} "
                  f"(goal <= {PLOT_GOAL:g})", flush=True)
            if "--espeak-only" not in sys.argv:
                render_piper(source, Path(tmp), length)


if __name__ == "__main__":
    main()
