"""Benchmark: the response of a `say`, from the call to the first inspiration on the server.

sclang (tests/e2e/response.scd) records the character's state channel from a time-tagged
bundle, calls `say`, and reads back the first sample of the inspiration: the server's time
of the breath, against the time `say` was called. For a fresh text (never rendered: the
sidecar's TTS runs) and a warm one (its TTS cache holds it), with the character's `lead`
at 0 (the default: the breath begins at once on an estimated plan, corrected when the group
comes) and at BreatherStateMachine.startLead (0.25 s: the group first). The goal is the
latency + 30 ms at most. Needs JACK: run inside tests/harness/with-jack.sh.
Run: tests/harness/with-jack.sh .venv/bin/python tests/bench_response.py [TRIALS]
"""

from __future__ import annotations

import os
import re
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from breather.offline.takes import free_port, sclang_command, sclang_env

ROOT = Path(__file__).parent.parent


def main() -> None:
    trials = sys.argv[1] if len(sys.argv) > 1 else "5"
    env = {"BREATHER_SERVER_PORT": str(free_port()), "BREATHER_SIDECAR_PORT": str(free_port()),
           "BREATHER_TRIALS": trials, "BREATHER_SC_DIR": str(ROOT / "sc" / "Breather"),
           "BREATHER_PYTHON": os.environ.get("BREATHER_PYTHON", str(ROOT / ".venv" / "bin" / "python"))}
    os.environ["BREATHER_SC_DIR"] = env["BREATHER_SC_DIR"]  # sclang_command finds the class library by it
    with tempfile.TemporaryDirectory() as work:
        script = ROOT / "tests" / "e2e" / "response.scd"
        command = ["timeout", "--kill-after=5", "300", *sclang_command(script, Path(work))]
        proc = subprocess.run(command, env=sclang_env(env), stdin=subprocess.DEVNULL, capture_output=True, text=True,
                              errors="replace")
    output = proc.stdout + proc.stderr
    done = re.search(r"RESPONSE DONE ([\d.]+)", output)
    if not done:
        print(output[-3000:])
        raise SystemExit("the run did not finish")
    latency = float(done.group(1)) * 1000
    rows: dict[tuple[str, str], list[tuple[float, int]]] = {}
    for lead, kind, ms, holds in re.findall(r"^RESPONSE ([\d.]+) (\w+) ([\d.na-]+) (\d+)$", output, re.M):
        rows.setdefault((lead, kind), []).append((float(ms), int(holds)))
    print(f"response: from say to the first inspiration on the server (latency {latency:.0f} ms, "
          f"goal at most {latency + 30:.0f} ms)")
    for (lead, kind), values in rows.items():
        times = [ms for ms, _ in values]
        holds = sum(h for _, h in values)
        verdict = "meets the goal" if max(times) <= latency + 30 else "misses the goal"
        print(f"  lead {float(lead):.2f} s, {kind:5}: median {statistics.median(times):7.2f} ms, "
              f"max {max(times):7.2f} ms over {len(times)} ({max(times) - latency:+.2f} ms over the latency; "
              f"{holds} held breaths) {verdict}")


if __name__ == "__main__":
    main()
