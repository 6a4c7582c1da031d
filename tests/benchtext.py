"""Long texts and process-tree measurements for the render benchmarks (bench_render*.py).

``long_text(minutes)`` repeats the genre texts of tests/python/data/genres until the text
would take about that long to say (about 150 words a minute at the default rate), with
every seventh word of each repetition after the first three swapped for another (seeded, the same text every
run), so that no breath group repeats an earlier one and a cold render cache is cold for
every group. ``run_measured`` runs a command and samples the resident memory of its whole
process tree (and of any sidecar it started, which is re-parented when its starter quits)
and the CPU time of each of its processes every 0.05 s, with psutil. (The sidecar stays in
the tree: ``breather render`` starts it.)
"""

from __future__ import annotations

import random
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import NamedTuple

import psutil

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE / "python"))  # processes, shared with the crowd test

from processes import process_stats  # noqa: E402

GENRES = HERE / "python" / "data" / "genres"
WORDS_PER_MINUTE = 150
# Plain words that fit anywhere well enough for TTS: the swap changes the sound of the group.
_SWAPS = ("river", "window", "morning", "quietly", "garden", "letter", "seven", "station", "bright", "slowly",
          "harbour", "yellow", "kitchen", "market", "twelve", "winter", "open", "silver", "paper", "later")


def long_text(minutes: float) -> str:
    sources = [(GENRES / name).read_text(encoding="utf-8") for name in ("news.txt", "classic.txt", "dialogue.txt")]
    wanted = int(minutes * WORDS_PER_MINUTE)
    parts: list[str] = []
    count, k = 0, 0
    while count < wanted:
        rng = random.Random(k)
        words = sources[k % len(sources)].split(" ")
        if k >= len(sources):
            for i in range(k % 7, len(words), 7):
                w = words[i]
                if w.isalpha() and w.islower():
                    words[i] = rng.choice(_SWAPS)
        piece = " ".join(words)
        take = piece.split()
        if count + len(take) > wanted:
            piece = " ".join(take[:wanted - count]) + "."
        parts.append(piece.strip())
        count += len(piece.split())
        k += 1
    return "\n\n".join(parts) + "\n"


def tree_pids(root: int, stats: dict[int, tuple[str, int, float]]) -> list[int]:
    """A process and all its descendants, among `stats` (process_stats)."""
    found = []
    for pid in stats:
        p = pid
        while p > 1 and p != root:
            p = stats[p][1] if p in stats else 1
        if p == root:
            found.append(pid)
    return found


def tree_memory_kb(pids: list[int]) -> tuple[int, int]:
    """Resident memory (RSS) and proportional set size (PSS: shared pages divided among the
    processes that share them) of these processes, in KiB."""
    rss = pss = 0
    for pid in pids:
        try:
            memory = psutil.Process(pid).memory_full_info()
        except psutil.Error:  # gone meanwhile, or not ours to read
            continue
        rss += memory.rss // 1024
        pss += memory.pss // 1024
    return rss, pss


class Measured(NamedTuple):
    wall: float  # seconds
    rss_kb: int  # the peak sum over the process tree
    pss_kb: int
    cpu: dict[str, float]  # CPU seconds by process name, as last sampled (up to 0.05 s short)
    result: subprocess.CompletedProcess[str]


def run_measured(command: list[str], env: dict[str, str]) -> Measured:
    """Run `command`: its wall time, the peak RSS and the peak PSS of its process tree and the CPU
    time of its processes by name (sampled every 0.05 s), and its result."""
    peak_rss = peak_pss = 0
    last_cpu: dict[int, tuple[str, float]] = {}
    started = time.perf_counter()
    proc = subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    def sample() -> None:
        nonlocal peak_rss, peak_pss
        while proc.poll() is None:
            stats = process_stats()
            pids = tree_pids(proc.pid, stats)
            rss, pss = tree_memory_kb(pids)
            peak_rss, peak_pss = max(peak_rss, rss), max(peak_pss, pss)
            for pid in pids:
                last_cpu[pid] = stats[pid][0], stats[pid][2]
            time.sleep(0.05)

    sampler = threading.Thread(target=sample)
    sampler.start()
    out, err = proc.communicate()
    wall = time.perf_counter() - started
    sampler.join()
    cpu: dict[str, float] = {}
    for name, seconds in last_cpu.values():
        cpu[name] = cpu.get(name, 0.0) + seconds
    return Measured(wall, peak_rss, peak_pss, cpu, subprocess.CompletedProcess(command, proc.returncode, out, err))
