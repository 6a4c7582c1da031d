"""How the mirror's frames line up with its events, read from what a client received.

For the sync tests (test_mirror_e2e.py) and the benchmarks (tests/bench_mirror_*.py): each
frame and event is a bundle whose time tag says when it is on the server's output. A state
event's tag is when the server changes state; the first frame that shows the new state
should carry about the same tag, ahead of it by at most a control block (the server acts at
the start of the block that holds an event's time) and behind it by at most a frame.
"""

from __future__ import annotations

import statistics
from dataclasses import dataclass
from itertools import pairwise

from sclang import Received

from breather.protocol import MIRROR_FRAME, State

# Where a frame carries its state (its code), among its arguments.
STATE_AT = [name for name, _ in MIRROR_FRAME].index("state")


def tag(r: Received) -> float:
    """A message's time tag; it must have one."""
    assert r.tag is not None, f"{r.address} came outside a time-tagged bundle"
    return r.tag


def frames_of(received: list[Received]) -> list[Received]:
    """The frames, in the order of their counters."""
    return sorted((r for r in received if r.address.endswith("/frame")), key=lambda r: r.params[0])


def tag_steps(frames: list[Received]) -> list[float]:
    """Seconds between the tags of consecutive frames (of consecutive counters)."""
    return [tag(b) - tag(a) for a, b in pairwise(frames) if b.params[0] == a.params[0] + 1]


@dataclass(frozen=True)
class Transition:
    state: State
    event_tag: float  # the state event's time tag
    event_time: float  # and its time field
    first_tag: float  # the first frame in the new state
    first_time: float
    last_tag: float  # the frame before it, still in the old state

    @property
    def offset(self) -> float:
        """The first frame's tag less the event's, in seconds."""
        return self.first_tag - self.event_tag


def transitions(received: list[Received]) -> tuple[list[Transition], list[Received]]:
    """Each state event matched to where the frames change to its state (the change nearest
    its tag); and the events that no change of the frames matches."""
    frames = frames_of(received)
    changes = [(a, b) for a, b in pairwise(frames) if round(b.params[STATE_AT]) != round(a.params[STATE_AT])]
    found: list[Transition] = []
    missed: list[Received] = []
    for event in (r for r in received if r.address.endswith("/state")):
        state = State[str(event.params[0]).upper()]
        candidates = [(a, b) for a, b in changes if round(b.params[STATE_AT]) == state]
        if not candidates:
            missed.append(event)
            continue
        a, b = min(candidates, key=lambda ab: abs(tag(ab[1]) - tag(event)))
        found.append(Transition(state, tag(event), event.params[1], tag(b), b.params[1], tag(a)))
    return found, missed


def drift(found: list[Transition]) -> tuple[float, float]:
    """How the first frames' offsets from their events move over the run: the slope of a
    least-squares line through them (seconds per second) and its standard error."""
    if len(found) < 3:
        return float("nan"), float("nan")
    xs = [t.event_tag - found[0].event_tag for t in found]
    ys = [t.offset for t in found]
    mx, my = statistics.fmean(xs), statistics.fmean(ys)
    sxx = sum((x - mx) ** 2 for x in xs)
    slope = sum((x - mx) * (y - my) for x, y in zip(xs, ys, strict=True)) / sxx
    residual = sum((y - my - slope * (x - mx)) ** 2 for x, y in zip(xs, ys, strict=True)) / (len(xs) - 2)
    return slope, (residual / sxx) ** 0.5


def percentile(values: list[float], p: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, max(0, round(p / 100 * (len(ordered) - 1))))]
