"""Processes as psutil reads them: name, parent and CPU time, for the benchmarks and the crowd test."""

from __future__ import annotations

import psutil


def cpu_seconds(pid: int) -> float:
    """User and system CPU time a process has used (its own, not its children's)."""
    times = psutil.Process(pid).cpu_times()
    return times.user + times.system


def process_stats() -> dict[int, tuple[str, int, float]]:
    """Every process's name, parent pid and CPU seconds used so far (each process read once)."""
    found = {}
    for process in psutil.process_iter(["name", "ppid", "cpu_times"]):
        info = process.info  # None for what could not be read: a process gone meanwhile
        if info["cpu_times"] is not None and info["ppid"] is not None:
            found[process.pid] = (info["name"], info["ppid"], info["cpu_times"].user + info["cpu_times"].system)
    return found
