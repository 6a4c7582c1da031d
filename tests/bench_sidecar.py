"""Benchmark: latency of "next breath group, rendered and measured" over loopback.

Starts ``breather serve`` as a real process with an empty cache, sends it a text whose
every group is new (so every render is cold), and asks for its groups one after another,
as SuperCollider does while a character speaks. Prints the median and 99th percentile of
the round trip for groups of 10 to 20 syllables, and the p99 as a share of the default
inspiration (0.6 s: BreathParams' default capacityLung of 60, by Equation 1), the time a
prefetch has to hide it. Then the CPU time per group of the sidecar's own process (OSC, placing,
measuring, the cache, the pipes to its TTS workers; goal <= 1.2 ms, issue 23) and of its TTS
worker processes (the synthesis), over every group of the 20-minute text (benchtext) asked for
in turn, from when the sidecar has warmed up.
Run: .venv/bin/python tests/bench_sidecar.py [GROUPS]

Measured 2026-12-18, two runs each, the code before issue 23's changes (0c9079f) and after: CPU
per group in the sidecar's process 2.46-2.72 ms -> 1.46-1.68 ms (goal 1.2 ms, not met), in its
TTS workers 3.7-3.8 ms both (now with the file's measurement, 0.5 ms, moved there).
"""

from __future__ import annotations

import statistics
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).parent / "python"
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent))

import psutil  # noqa: E402
from benchtext import long_text  # noqa: E402
from conftest import Sidecar  # noqa: E402
from oscclient import OscClient, expect, group_reply  # noqa: E402

from breather.protocol import TextOk  # noqa: E402

DEFAULT_LENGTH_INSPIRATION = 0.6
PROSE = (HERE / "data" / "prose.txt").read_text()


def ask_in_turn(text: str, wanted: int) -> tuple[list[float], set[str], int, tuple[float, float]]:
    """A fresh sidecar asked for a text's groups one after another (at most `wanted` of 10 to 20
    syllables): the round trips of those, the statuses, the groups asked for, and the CPU time
    (its process, its TTS workers) that asking took."""
    data = text.encode()
    with tempfile.TemporaryDirectory() as cache:
        car = Sidecar(Path(cache) / "renders").start()
        client = OscClient(car.port)
        try:
            expect(TextOk, client.load_text("bench", data))
            own = psutil.Process(car.proc.pid)
            settle(own)
            before = cpu_seconds(own)
            latencies: list[float] = []
            offset, statuses, asked = 0, set(), 0
            while offset < len(data) and len(latencies) < wanted:
                started = time.perf_counter()
                reply = group_reply(client.group("bench", offset, 14, 28))
                elapsed = time.perf_counter() - started
                asked += 1
                statuses.add(reply.status)
                if 10 <= reply.syllables <= 20:
                    latencies.append(elapsed)
                offset = reply.end
            after = cpu_seconds(own)
        finally:
            client.close()
            car.stop()
    return latencies, statuses, asked, (after[0] - before[0], after[1] - before[1])


def main(wanted: int = 240) -> None:
    # Each copy of the prose is numbered in words, so no two groups say the same thing.
    text = " ".join(f"Copy {n}: {PROSE}".replace(".", f" {n}.") for n in range(1, 12))
    latencies, statuses, _, _ = ask_in_turn(text, wanted)
    latencies.sort()
    p99 = latencies[min(len(latencies) - 1, round(0.99 * (len(latencies) - 1)))]
    print(f"groups of 10-20 syllables: {len(latencies)} (statuses: {', '.join(sorted(statuses))}), cold cache")
    print(f"median {statistics.median(latencies) * 1000:.1f} ms, p99 {p99 * 1000:.1f} ms (goal: p99 < 25 ms)")
    print(f"p99 / default lengthInspiration ({DEFAULT_LENGTH_INSPIRATION} s): {p99 / DEFAULT_LENGTH_INSPIRATION:.3f}")
    _, statuses, asked, (own, workers) = ask_in_turn(long_text(20), 10**9)
    print(f"the 20-minute text, every group in turn ({asked}, statuses: {', '.join(sorted(statuses))}): CPU per "
          f"group {own / asked * 1000:.2f} ms in the sidecar's process (goal <= 1.2 ms), "
          f"{workers / asked * 1000:.2f} ms in its TTS workers")


def settle(process: psutil.Process, limit: float = 15.0) -> None:
    """Wait until the sidecar has warmed up (its imports, the syllable dictionary, the TTS
    workers' start: work done once, not per group): until its processes are idle for 0.2 s."""
    deadline = time.monotonic() + limit
    last = sum(cpu_seconds(process))
    while time.monotonic() < deadline:
        time.sleep(0.2)
        now = sum(cpu_seconds(process))
        if now - last < 0.002:
            return
        last = now


def cpu_seconds(process: psutil.Process) -> tuple[float, float]:
    """The user and system CPU time of a process, and of its child processes (the TTS workers)."""
    def of(p: psutil.Process) -> float:
        times = p.cpu_times()
        return times.user + times.system

    return of(process), sum(of(child) for child in process.children(recursive=True))


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 240)
