"""A progress bar on stderr for the long offline commands (``render``, ``batch``), drawn by tqdm.

It draws only when stderr is a terminal and ``--quiet`` was not given, so that piped or
logged output stays clean; it redraws at most ``REDRAW_HZ`` times a second, on one line,
and ``close`` clears that line. A bar that does not draw still counts, so the callers
never ask whether it is on. The line reads ``label [####......]  40% 2/5 lines, 12 s left``:
the counts only with a unit, the time left once a fiftieth is done.
"""

from __future__ import annotations

import sys
from collections.abc import MutableMapping
from typing import Any, TextIO

from tqdm import tqdm

REDRAW_HZ = 10
WIDTH = 30  # characters of the bar itself
BAR_FORMAT = "{desc} [{bar:" + str(WIDTH) + "}] {percentage:3.0f}%{counts}{left}"  # tqdm fills in the fields


class _Bar(tqdm):
    """tqdm with the two fields of BAR_FORMAT it has not: the counts and the time left
    (tqdm's documented way: a ``format_dict`` with more in it)."""

    @property
    def format_dict(self) -> MutableMapping[str, Any]:
        d = super().format_dict
        done, total, elapsed = d["n"], d["total"] or 0, d["elapsed"]
        share = done / total if total > 0 else 0.0
        d["left"] = f", {elapsed / share - elapsed:.0f} s left" if 0.02 < share < 1 else ""
        d["counts"] = f" {done:g}/{total:g} {d['unit']}" if d["unit"] else ""
        return d


class Progress:
    """`done` of `total` (any unit), with a label for the current phase."""

    def __init__(self, stream: TextIO | None = None, unit: str = ""):
        self.stream = stream
        self.unit = unit
        self.total = 0.0
        self.done = 0.0
        self.label = ""
        self._bar: _Bar | None = None

    @classmethod
    def for_terminal(cls, quiet: bool = False, unit: str = "") -> Progress:
        """A bar on stderr if it is a terminal and not `quiet`; else one that only counts."""
        shown = not quiet and sys.stderr.isatty()
        return cls(sys.stderr if shown else None, unit)

    def start(self, total: float, label: str = "") -> None:
        self.total, self.done, self.label = float(total), 0.0, label
        if self.stream is None:
            return
        if self._bar is None:
            # smoothing=0: the time left from the average rate since the start, not a recent one.
            self._bar = _Bar(total=self.total, desc=label, file=self.stream, unit=self.unit, bar_format=BAR_FORMAT,
                             ascii=".#", mininterval=1 / REDRAW_HZ, miniters=0, smoothing=0, leave=False)
        else:
            self._bar.reset(total=self.total)
            self._bar.set_description_str(label, refresh=True)

    def update(self, done: float) -> None:
        self.done = min(float(done), self.total) if self.total else float(done)
        if self._bar is not None:
            self._bar.update(self.done - self._bar.n)
            if self.done >= self.total:
                self._bar.refresh()  # the end is drawn, however soon it comes

    def advance(self, amount: float = 1.0) -> None:
        self.update(self.done + amount)

    def phase(self, label: str) -> None:
        self.label = label
        if self._bar is not None:
            self._bar.set_description_str(label, refresh=True)

    def close(self) -> None:
        """Clear the bar's line."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None
