"""Benchmark: a crowd of live characters on one server, each mirrored at 60 Hz to one client.

For each count of characters (default 8, 32 and 128), all started at once, every character
speaks a text of its own at once (the says spread over two seconds, each breathing in two seconds after its say,
the sidecar's render cache cold) on one private server on JACK, and mirrors its frames to
this process (tests/python/crowd.py), which counts what it received. Prints per count:
frames lost (gaps in each character's counters), late groups (breaths begun before their
group was back), holds, characters whose words were not each spoken once; the server's
own CPU figures (s.avgCPU, its peak) and the CPU its process and sclang used, as shares of
one core over the speaking time; the frames a second this client received; and the
sidecar's reply times to the characters' group requests (p50, p99) under that load.
Needs JACK: run inside tests/harness/with-jack.sh.
Run: tests/harness/with-jack.sh .venv/bin/python tests/bench_crowd.py [COUNT ...] [--server scsynth|supernova|both]

Measured on the machine this was written on (2 cores, JACK's dummy driver, 2026-12-15), after
the SynthDefs went once per boot, the /sync that is sent again (BreatherSync) and TCP between
server and sclang above 16 characters (Breather.prepareOptions):
  scsynth    8 (udp): 0 lost, 0 late, 0 held; avgCPU 2.5% (peak 3.1%); scsynth 3%, sclang 2% of a core;
    sidecar p50 10.5 ms, p99 15.3 ms
  scsynth   32 (tcp): 0 lost, 0 late, 0 held; avgCPU 9.1% (peak 12.1%); scsynth 10%, sclang 7% of a core
    (35 µs a bundle forwarded); sidecar p99 18.2 ms
  scsynth  128 (tcp): 0 lost, 0 late, 0 held, every word once; avgCPU 50.6% (peak 79.6%); scsynth 36%,
    sclang 22% of a core (29 µs a bundle, 7,568 bundles/s to the client); sidecar p50 7.9 ms, p99 26.3 ms
  supernova  8 (udp): avgCPU 6.3% (peak 16.6%), process 7%; 32 (tcp): avgCPU 14.3% (peak 18.1%), process 20%;
    128 (tcp): avgCPU 66.4% (peak 93.4%), process 73% of a core, sclang 24%; otherwise as scsynth, nothing
    lost, late or held. On 2 cores, shared with sclang and the sidecar, supernova's ParGroup costs more than
    it gives (its threads wait for each other every block, and a character is a few cheap UGens): use
    scsynth here; supernova pays on more cores.
  0 datagrams dropped at sclang's UDP socket in every run. Those runs started the characters in
  waves of 8; 128 started at once were all running 3.9 s after the boot, and spoke with nothing
  late or held (avgCPU 63.6%, peak 98.0%; sidecar p99 29.5 ms).
Before (UDP at every size, every character reading and sending the SynthDefs): 128 never finished. From
about the 20th character started at once, a character now and then stayed in \\starting for good: the
socket had dropped its /synced (212,992 bytes of receive buffer, about 200 small datagrams, overflow
whenever the interpreter is busy for 26 ms of 128 characters' frames; each start kept it busy 25 ms
reading the SynthDefs), and Server:sync waits for that answer with no time-out. Over UDP with those
fixed, 128 started and spoke, but 146 datagrams were dropped, and two characters waited for good for a
/b_info of their speech buffer after their first group (2 late, 2 held).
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
    parser.add_argument("--voice", default="en-us",
                        help="every character's voice (default en-us, espeak-ng; piper:en_US-joe-medium for the cost "
                             "of a crowd of neural voices)")
    args = parser.parse_args()
    programs = ["scsynth", "supernova"] if args.server == "both" else [args.server]
    print(f"{os.cpu_count()} cores; {WORDS} words a character, 60 frames a second each, voice {args.voice}")
    for program in programs:
        for count in args.counts:
            run = run_crowd(crowd_texts(count, WORDS), program=program, limit=120, timeout=300 + 2 * count,
                            voice=args.voice)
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
