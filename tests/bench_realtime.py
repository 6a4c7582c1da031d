"""Benchmark: a long real-time run, mirrored to this process.

A character (sclang, scsynth on JACK, the real sidecar) reads the test prose aloud, about
four minutes of speech, mirroring 60 frames a second here. Prints the frames lost (gaps
in the counters), the late groups and held breaths, and the drift: how far the frames'
sample clock and the events' logical clock have moved apart from the wall clock by the
end. Needs JACK: `make bench` runs it inside tests/harness/with-jack.sh.
Run: tests/harness/with-jack.sh .venv/bin/python tests/bench_realtime.py [SECONDS_OF_TEXT]
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

HERE = Path(__file__).parent / "python"
sys.path.insert(0, str(HERE))

from sclang import run_mirrored  # noqa: E402


def main() -> None:
    text = (HERE / "data" / "prose.txt").read_text()
    if len(sys.argv) > 1:  # roughly: 2.6 words a second
        text = " ".join(text.split()[: int(float(sys.argv[1]) * 2.6)])
    import os
    os.environ["BREATHER_LIMIT"] = "900"
    received, _, output = run_mirrored(text, timeout=1000)
    done = re.search(r"E2E DONE groups (\d+) holds (\d+) late (\d+)", output)
    if not done:
        print(output[-3000:])
        raise SystemExit("the run did not finish")
    frames = [(arrived, p) for arrived, address, p in received if address.endswith("/frame")]
    groups = [p for _, address, p in received if address.endswith("/group")]
    counters = [p[0] for _, p in frames]
    lost = (counters[-1] - counters[0] + 1) - len(counters)
    wall = frames[-1][0] - frames[0][0]
    audio = frames[-1][1][1] - frames[0][1][1]
    # The last expiration: its event time (logical clock) against the first frame in state 2 after it.
    last = groups[-1]
    later = [p for _, p in frames if p[8] == 2 and p[1] >= last[4] - 1.0]
    event_vs_frames = last[4] - later[0][1] if later else float("nan")
    print(f"run: {wall:.1f} s of frames, {done.group(1)} breath groups")
    print(f"frames: {len(counters)} received, {lost} lost ({lost / max(1, len(counters)) * 100:.3f}%)")
    print(f"late groups: {done.group(3)}, held breaths: {done.group(2)}")
    print(f"drift of the frames' sample clock from the wall clock: {wall - audio:+.3f} s over {wall:.0f} s")
    print(f"events' clock minus frames' clock at the last expiration: {event_vs_frames:+.3f} s")


if __name__ == "__main__":
    main()
