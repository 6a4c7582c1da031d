"""Figures of a take that can be set beside the speech-breathing literature.

A take's breath groups (NAME-breaths.json) and its sound give five figures, written as
NAME-stats.json beside the take and printed by ``breather render``:

- ``at_punctuation``: the share of breath groups that end at punctuation, that is, whose
  text, once trailing white space and closing quotes and brackets (``" ' ” ’ » › ) ]``) are
  set aside, ends with one of ``. , ; : ? ! — …``; or whose trailing white space holds a
  paragraph break (two line breaks, with only spaces or tabs between them; the white space
  may be at the start of the next group as well); or that is the
  last group (the end of the text). The author's pause marker ``_`` and a single line
  break do not count: they are not punctuation. The breath after a group is where it
  ends, so this is the share of breaths taken at punctuation.
- ``cycle_mean_s`` and ``cycle_sd_s``: the breath cycle, from one inspiration start to the
  next, its mean and sample standard deviation in seconds (a take of n groups has n - 1
  cycles; the mean needs one, the SD two).
- ``inspiration_share``: the time spent breathing in (the sum of the inspirations) over the
  time from the first inspiration's start to the last speech's end.
- ``inspiration_speech_r``: Pearson's r between each group's inspiration duration and the
  duration of the speech that follows it on that breath; None with fewer than 3 groups or
  when either duration does not vary.
- ``breath_to_speech_db``: for each group, 20 log10 of the RMS of the take's sound during
  its inspiration (inspiration_start..inspiration_end) over the RMS during its speech
  (speech_start..speech_end), all channels together; the median over the groups. Negative:
  the breath is quieter than the speech. The breath window could hold the tail of the
  previous group's speech only if that speech ended after the inspiration began. The
  planner (real time and offline alike) starts an inspiration only once the previous
  expiration is over, so they do not overlap; ``overlaps`` counts the groups where they
  would, and is 0 in every take we have made (a test checks a render).

The figures are rounded (seconds to the millisecond, shares to 0.01 %, r to 0.001, levels
to 0.01 dB) so that the same take gives byte-identical NAME-stats.json.
"""

from __future__ import annotations

import json
import math
import statistics
from collections.abc import Sequence
from itertools import pairwise
from typing import Any, Protocol

import numpy as np

# What may follow the punctuation at the end of a group and still leave it at punctuation.
CLOSERS = " \t\r\n\"'\u201d\u2019\u00bb\u203a)]"
# The marks that end a sentence, clause or phrase in writing.
PUNCTUATION = ".,;:?!\u2014\u2026"
# The quietest RMS a window is given: one step of a 16-bit file, which is what the take is
# written as. Digital silence has no level in dB; this keeps the figure finite (about -90 dBFS).
RMS_FLOOR = 1 / 32768
# Rounding of each kind of figure: fine enough to tell takes apart, coarse enough that the
# last bit of floating-point arithmetic never shows.
SECONDS_DIGITS = 3
SHARE_DIGITS = 4
R_DIGITS = 3
DB_DIGITS = 2
# NAME-breaths.json gives times to the microsecond: durations are rounded to that before
# they are compared, so that equal durations do not differ by floating-point noise (which
# would make r of constant inspirations a number instead of None).
TIME_DIGITS = 6
# Fewer groups than this give no correlation: r of two points is always +-1.
MIN_GROUPS_FOR_R = 3


class FileSound(Protocol):
    """``report.Sound``: a take's sound in a file, read a window at a time, so that a long
    take's statistics need no more memory than a short one's."""

    def __len__(self) -> int: ...

    def mean_square(self, start: int, stop: int) -> float: ...


# A take's sound, frames x channels: an array, or a FileSound.
Samples = np.ndarray | FileSound


def mean_square(window: Any) -> float:
    """The mean of the squares of a window of samples (frames x channels), in float64."""
    values = np.asarray(window, dtype=np.float64)
    return float(np.mean(values * values))


def ends_at_punctuation(text: str, following: str | None) -> bool:
    """Whether a breath group whose text is `text` ends at punctuation (see the module's words).
    `following` is the next group's text, None for the last group: the white space between
    the two, whichever group holds it, may be a paragraph break."""
    if following is None:
        return True
    between = text[len(text.rstrip()):] + following[:len(following) - len(following.lstrip())]
    if any(not line.strip(" \t\r") for line in between.split("\n")[1:-1]):
        return True
    core = text.rstrip(CLOSERS)
    return bool(core) and core[-1] in PUNCTUATION


def share_at_punctuation(groups: Sequence[dict[str, Any]]) -> float | None:
    if not groups:
        return None
    texts = [g["text"] for g in groups]
    hits = sum(ends_at_punctuation(t, n) for t, n in zip(texts, [*texts[1:], None], strict=True))
    return hits / len(groups)


def cycles(groups: Sequence[dict[str, Any]]) -> list[float]:
    """The breath cycles, from each inspiration start to the next, in seconds."""
    starts = [float(g["inspiration_start"]) for g in groups]
    return [b - a for a, b in pairwise(starts)]


def inspiration_share(groups: Sequence[dict[str, Any]]) -> float | None:
    if not groups:
        return None
    total = float(groups[-1]["speech_end"]) - float(groups[0]["inspiration_start"])
    if total <= 0:
        return None
    return sum(float(g["inspiration_end"]) - float(g["inspiration_start"]) for g in groups) / total


def pearson(xs: Sequence[float], ys: Sequence[float]) -> float | None:
    """Pearson's r, or None for fewer than MIN_GROUPS_FOR_R pairs or a series that does not vary."""
    if len(xs) != len(ys) or len(xs) < MIN_GROUPS_FOR_R:
        return None
    mx, my = statistics.fmean(xs), statistics.fmean(ys)
    dx, dy = [x - mx for x in xs], [y - my for y in ys]
    sxx, syy = sum(d * d for d in dx), sum(d * d for d in dy)
    if sxx <= 0 or syy <= 0:
        return None
    return max(-1.0, min(1.0, sum(a * b for a, b in zip(dx, dy, strict=True)) / math.sqrt(sxx * syy)))


def inspiration_speech_r(groups: Sequence[dict[str, Any]]) -> float | None:
    inspirations = [round(g["inspiration_end"] - g["inspiration_start"], TIME_DIGITS) for g in groups]
    speech = [round(g["speech_end"] - g["speech_start"], TIME_DIGITS) for g in groups]
    return pearson(inspirations, speech)


def rms(audio: Samples, sample_rate: int, start: float, end: float) -> float | None:
    """The RMS of all channels of `audio` from `start` to `end` seconds, None for an empty window."""
    first, last = max(0, round(start * sample_rate)), min(len(audio), round(end * sample_rate))
    if last <= first:
        return None
    square = mean_square(audio[first:last]) if isinstance(audio, np.ndarray) else audio.mean_square(first, last)
    return max(RMS_FLOOR, math.sqrt(square))


def breath_to_speech_db(groups: Sequence[dict[str, Any]], audio: Samples, sample_rate: int) -> float | None:
    """The median over the groups of the breath's level less its speech's, in dB."""
    differences = []
    for g in groups:
        breath = rms(audio, sample_rate, g["inspiration_start"], g["inspiration_end"])
        speech = rms(audio, sample_rate, g["speech_start"], g["speech_end"])
        if breath is not None and speech is not None:
            differences.append(20 * math.log10(breath / speech))
    return statistics.median(differences) if differences else None


def overlaps(groups: Sequence[dict[str, Any]]) -> int:
    """How many inspirations start before the previous group's speech has ended."""
    return sum(b["inspiration_start"] < a["speech_end"] for a, b in pairwise(groups))


def _rounded(value: float | None, digits: int) -> float | None:
    return None if value is None else round(value, digits) + 0.0  # + 0.0: no "-0.0"


def take_stats(groups: Sequence[dict[str, Any]], audio: Samples, sample_rate: int) -> dict[str, Any]:
    """The statistics block of a take, in the order NAME-stats.json gives it."""
    found = cycles(groups)
    return {
        "groups": len(groups),
        "at_punctuation": _rounded(share_at_punctuation(groups), SHARE_DIGITS),
        "cycles": len(found),
        "cycle_mean_s": _rounded(statistics.fmean(found) if found else None, SECONDS_DIGITS),
        "cycle_sd_s": _rounded(statistics.stdev(found) if len(found) >= 2 else None, SECONDS_DIGITS),
        "inspiration_share": _rounded(inspiration_share(groups), SHARE_DIGITS),
        "inspiration_speech_r": _rounded(inspiration_speech_r(groups), R_DIGITS),
        "breath_to_speech_db": _rounded(breath_to_speech_db(groups, audio, sample_rate), DB_DIGITS),
        "overlaps": overlaps(groups),
    }


def stats_json(stats: dict[str, Any]) -> str:
    """NAME-stats.json: one object, one key a line."""
    return json.dumps(stats, indent=1) + "\n"


def summary_lines(name: str, stats: dict[str, Any]) -> list[str]:
    """The statistics as a few plain lines, each starting with the take's name."""
    def number(value: float | None, form: str, unit: str = "") -> str:
        return "n/a" if value is None else format(value, form) + unit

    def percent(value: float | None) -> str:
        return "n/a" if value is None else f"{value * 100:.1f}%"

    level = stats["breath_to_speech_db"]
    return [
        f"{name}: {stats['groups']} breath groups, {percent(stats['at_punctuation'])} of breaths at punctuation",
        f"{name}: breath cycle {number(stats['cycle_mean_s'], '.2f', ' s')} mean, "
        f"SD {number(stats['cycle_sd_s'], '.2f', ' s')} over {stats['cycles']} cycles",
        f"{name}: breathing in {percent(stats['inspiration_share'])} of the time",
        f"{name}: r(inspiration, next speech) = {number(stats['inspiration_speech_r'], '.3f')}",
        f"{name}: breath " + ("n/a" if level is None else
                              f"{abs(level):.1f} dB {'below' if level <= 0 else 'above'} speech (median)"),
    ]
