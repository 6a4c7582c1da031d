"""Benchmark: a crowd of live characters on one server, each mirrored at 60 Hz to one client.

For each count of characters (default 8, 32 and 128), every character speaks a text of its
own at once (the says spread over two seconds, each breathing in two seconds after its say,
the sidecar's render cache cold) on one private server on JACK, and mirrors its frames to
this process (tests/python/crowd.py), which counts what it received. Prints per count:
frames lost (gaps in each character's counters), late groups (breaths begun before their
group was back), holds, characters whose words were not each spoken once; the server's
own CPU figures (s.avgCPU, its peak) and the CPU its process and sclang used, as shares of
one core over the speaking time; the frames a second this client received; and the
sidecar's reply times to the characters' group requests (p50, p99) under that load.
Needs JACK: run inside tests/harness/with-jack.sh.
Run: tests/harness/with-jack.sh .venv/bin/python tests/bench_crowd.py [COUNT ...] [--server scsynth|supernova|both]

Measured on the machine this was written on (2 cores, JACK's dummy driver, 2026-12-15):
  scsynth 8: 0 lost, 0 late, 0 held; avgCPU 2.6% (peak 4.9%); scsynth 2%, sclang 2% of a core; p99 14.4 ms
  scsynth 32: 0 lost, 0 late, 0 held; avgCPU 8.3% (peak 10.5%); scsynth 8%, sclang 7% of a core
    (34 µs of sclang a bundle forwarded); sidecar p99 14.0 ms
  scsynth 128: does not finish. First all 128 started, then sclang printed "scheduler queue is
    full" once they spoke. With the waits that filled that queue mended (a sweep for the
    sidecar's time-outs, one wake per loaded set of breath takes, a polled end here), two runs
    then stalled at the start instead: from about the 60th character on, 44-46 characters never
    left \\starting while the others breathed and mirrored; sclang, forwarding their frames on a
    core it shares, is the likely limit (not proved)
  supernova 8: avgCPU 24.6% (peak 36.2%), process 7% of a core; 32: avgCPU 38.7% (peak 83.6%),
    process 26% of a core; otherwise as scsynth. On 2 cores, shared with sclang and the sidecar,
    supernova's ParGroup costs more than it gives (its threads wait for each other every block,
    and a character is a few cheap UGens): use scsynth here; supernova pays on more cores.
No before/after figure of BreatherReplies (one responder per server instead of one per
character) was taken: started all at once, 32 characters hung in \\starting (the 17th to the
26th) with and without it, and the comparison in waves was not run.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent / "python"))

from crowd import crowd_texts, run_crowd  # noqa: E402

WORDS = 40  # each text: about fifteen seconds of speech


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("counts", nargs="*", type=int, default=[8, 32, 128])
    parser.add_argument("--server", choices=["scsynth", "supernova", "both"], default="scsynth")
    args = parser.parse_args()
    programs = ["scsynth", "supernova"] if args.server == "both" else [args.server]
    print(f"{os.cpu_count()} cores; {WORDS} words a character, 60 frames a second each")
    for program in programs:
        for count in args.counts:
            run = run_crowd(crowd_texts(count, WORDS), program=program, limit=120, timeout=300 + 2 * count)
            if run.seconds <= 0:
                print(run.output[-3000:])
                print(f"{program} {count:4d}: the run did not finish")
                continue
            print(f"{program} {count:4d} characters ({run.protocol}): {run.frames_lost} frames lost, "
                  f"{run.late_groups} late groups, "
                  f"{run.holds} holds, {len(run.misspoken())} texts misspoken; "
                  f"server avgCPU {run.figure('CPU', 'avg'):.1f}% peak {run.figure('CPU', 'peak'):.1f}%, "
                  f"process {run.server_cpu / run.seconds:.0%} of a core; sclang {run.sclang_cpu / run.seconds:.0%} "
                  f"of a core ({run.sclang_cpu / max(1, run.received) * 1e6:.0f} µs a bundle forwarded); "
                  f"{run.received / run.seconds:.0f} bundles/s received over {run.seconds:.1f} s; sidecar "
                  f"p50 {run.figure('SIDECAR', 'p50'):.1f} ms p99 {run.figure('SIDECAR', 'p99'):.1f} ms "
                  f"({run.figure('SIDECAR', 'replies'):.0f} group replies); {run.sclang_drops} datagrams dropped "
                  f"at sclang's UDP socket")


if __name__ == "__main__":
    main()
