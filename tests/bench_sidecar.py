"""Benchmark: latency of "next breath group, rendered and measured" over loopback.

Starts ``breather serve`` as a real process with an empty cache, sends it a text whose
every group is new (so every render is cold), and asks for its groups one after another,
as SuperCollider does while a character speaks. Prints the median and 99th percentile of
the round trip for groups of 10 to 20 syllables, and the p99 as a share of the default
inspiration (0.6 s: BreathParams' default capacityLung of 60, by Equation 1), the time a
prefetch has to hide it.
Run: .venv/bin/python tests/bench_sidecar.py [GROUPS]
"""

from __future__ import annotations

import statistics
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).parent / "python"
sys.path.insert(0, str(HERE))

from conftest import Sidecar  # noqa: E402
from oscclient import OscClient, expect, group_reply  # noqa: E402

from breather.protocol import TextOk  # noqa: E402

DEFAULT_LENGTH_INSPIRATION = 0.6
PROSE = (HERE / "data" / "prose.txt").read_text()


def main(wanted: int = 240) -> None:
    # Each copy of the prose is numbered in words, so no two groups say the same thing.
    text = " ".join(f"Copy {n}: {PROSE}".replace(".", f" {n}.") for n in range(1, 12))
    data = text.encode()
    with tempfile.TemporaryDirectory() as cache:
        car = Sidecar(Path(cache) / "renders").start()
        client = OscClient(car.port)
        try:
            expect(TextOk, client.load_text("bench", data))
            latencies: list[float] = []
            offset, statuses = 0, set()
            while offset < len(data) and len(latencies) < wanted:
                started = time.perf_counter()
                reply = group_reply(client.group("bench", offset, 14, 28))
                elapsed = time.perf_counter() - started
                statuses.add(reply.status)
                if 10 <= reply.syllables <= 20:
                    latencies.append(elapsed)
                offset = reply.end
        finally:
            client.close()
            car.stop()
    latencies.sort()
    p99 = latencies[min(len(latencies) - 1, round(0.99 * (len(latencies) - 1)))]
    print(f"groups of 10-20 syllables: {len(latencies)} (statuses: {', '.join(sorted(statuses))}), cold cache")
    print(f"median {statistics.median(latencies) * 1000:.1f} ms, p99 {p99 * 1000:.1f} ms (goal: p99 < 25 ms)")
    print(f"p99 / default lengthInspiration ({DEFAULT_LENGTH_INSPIRATION} s): {p99 / DEFAULT_LENGTH_INSPIRATION:.3f}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 240)
