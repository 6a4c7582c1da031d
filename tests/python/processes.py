"""Processes as Linux's /proc/PID/stat gives them: name, parent and CPU time, for the benchmarks
and the crowd test."""

from __future__ import annotations

import os
from pathlib import Path

CLOCK_TICKS = os.sysconf("SC_CLK_TCK")  # the unit of /proc/PID/stat's times


def parse_stat(stat: str) -> tuple[str, int, float]:
    """A /proc/PID/stat line's process name, parent pid and CPU seconds used (user and system)."""
    name, rest = stat.split("(", 1)[1].rsplit(")", 1)
    fields = rest.split()
    return name, int(fields[1]), (int(fields[11]) + int(fields[12])) / CLOCK_TICKS


def cpu_seconds(pid: int) -> float:
    """User and system CPU time a process has used."""
    return parse_stat(Path(f"/proc/{pid}/stat").read_text())[2]


def process_stats() -> dict[int, tuple[str, int, float]]:
    """Every process's name, parent pid and CPU seconds used so far."""
    found = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                found[int(entry)] = parse_stat(Path(f"/proc/{entry}/stat").read_text())
            except OSError:
                continue
    return found
