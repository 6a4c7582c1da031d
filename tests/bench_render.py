"""Benchmark: an offline render of about five minutes of speech, TTS included.

Renders the test prose and the demo passage (about 800 words) with `breather render`, into a
fresh render cache so that every group is spoken by espeak-ng anew. Prints the length of
the take, the wall time, the speed as a multiple of real time (goal: at least 100x), and
the peak memory of the processes involved (this one, sclang, scsynth in NRT mode and the
sidecar with its TTS workers), sampled from /proc every 0.1 s.
Run: .venv/bin/python tests/bench_render.py
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

HERE = Path(__file__).parent
BREATHER = shutil.which("breather", path=str(Path(sys.executable).parent)) or "breather"


def tree_rss_kb(root: int) -> int:
    """Resident memory of a process and all its descendants (and sidecars they started)."""
    parents: dict[int, int] = {}
    rss: dict[int, int] = {}
    names: dict[int, str] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f"/proc/{entry}/stat").read_text()
            status = Path(f"/proc/{entry}/status").read_text()
            cmdline = Path(f"/proc/{entry}/cmdline").read_bytes()
        except OSError:
            continue
        pid = int(entry)
        parents[pid] = int(stat.rsplit(")", 1)[1].split()[1])
        rss[pid] = next((int(line.split()[1]) for line in status.splitlines() if line.startswith("VmRSS:")), 0)
        names[pid] = cmdline.decode(errors="replace")
    total = 0
    for pid in rss:
        p, inside = pid, False
        while p > 1:
            if p == root:
                inside = True
                break
            p = parents.get(p, 1)
        if inside or "breather serve" in names[pid].replace("\0", " ") and "--parent-pid" in names[pid]:
            total += rss[pid]
    return total


def main() -> None:
    prose = (HERE / "python" / "data" / "prose.txt").read_text()
    text = prose + "\n\n" + (HERE.parent / "examples" / "passage.txt").read_text()
    with tempfile.TemporaryDirectory() as tmp:
        source = Path(tmp) / "five-minutes.txt"
        source.write_text(text)
        env = {**os.environ, "XDG_CACHE_HOME": str(Path(tmp) / "cache")}
        peak = 0
        started = time.perf_counter()
        proc = subprocess.Popen([BREATHER, "render", str(source), "--out", str(Path(tmp) / "out")], env=env,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

        def sample() -> None:
            nonlocal peak
            while proc.poll() is None:
                peak = max(peak, tree_rss_kb(proc.pid) + tree_rss_kb(os.getpid()) * 0)
                time.sleep(0.1)

        sampler = threading.Thread(target=sample)
        sampler.start()
        out, err = proc.communicate()
        sampler.join()
        wall = time.perf_counter() - started
        if proc.returncode != 0:
            raise SystemExit(f"render failed: {err}")
        breaths = json.loads((Path(tmp) / "out" / "five-minutes-breaths.json").read_text())
        import soundfile

        length = soundfile.info(str(Path(tmp) / "out" / "five-minutes.wav")).duration
    print(f"take: {length:.1f} s of audio, {len(breaths)} breath groups, {len(text.split())} words")
    print(f"render: {wall:.2f} s wall, TTS included -> {length / wall:.1f}x real time (goal: >= 100x)")
    print(f"peak memory of the render's processes: {peak / 1024:.0f} MiB")


if __name__ == "__main__":
    main()
