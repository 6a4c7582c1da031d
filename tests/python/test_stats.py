"""The statistics of a take (breather.offline.stats), each figure on breaths and sound made by hand.

Three groups, times chosen so that every figure can be worked out on paper:

    group  inspiration  speech      text
    1      0.0 - 0.5    0.5 - 3.0   "Hello there. "
    2      3.0 - 3.5    3.5 - 7.0   "I was wondering_ "
    3      7.0 - 8.0    8.0 - 12.0  "whether you could help me."

Cycles 3.0 and 4.0 s (mean 3.5, sample SD sqrt(0.5) = 0.707); breathing in 2.0 of 12.0 s;
inspirations 0.5, 0.5, 1.0 against speech 2.5, 3.5, 4.0 give r = 2 / sqrt(7) = 0.756; two of
three groups end at punctuation (the second ends at the pause marker, the third at the end
of the text). The sound is constant: 0.1 during speech, 0.01 during breaths (-20 dB).
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np
import pytest

from breather.offline import stats

RATE = 100  # samples a second: enough for constant windows, small enough to build by hand
SPEECH_LEVEL = 0.1
BREATH_LEVEL = 0.01  # 20 dB below the speech


def group(text: str, inspiration: tuple[float, float], speech: tuple[float, float]) -> dict[str, Any]:
    return {"text": text, "inspiration_start": inspiration[0], "inspiration_end": inspiration[1],
            "speech_start": speech[0], "speech_end": speech[1]}


GROUPS = [group("Hello there. ", (0.0, 0.5), (0.5, 3.0)),
          group("I was wondering_ ", (3.0, 3.5), (3.5, 7.0)),
          group("whether you could help me.", (7.0, 8.0), (8.0, 12.0))]


def sound(groups: list[dict[str, Any]], breath_levels: list[float] | None = None) -> np.ndarray:
    """Stereo sound at RATE: each group's breath at its level, its speech at SPEECH_LEVEL."""
    audio = np.zeros((round(max(g["speech_end"] for g in groups) * RATE), 2))
    levels = breath_levels or [BREATH_LEVEL] * len(groups)
    for g, level in zip(groups, levels, strict=True):
        audio[round(g["inspiration_start"] * RATE):round(g["inspiration_end"] * RATE)] = level
        audio[round(g["speech_start"] * RATE):round(g["speech_end"] * RATE)] = SPEECH_LEVEL
    return audio


def test_every_figure_of_the_hand_made_take():
    figures = stats.take_stats(GROUPS, sound(GROUPS), RATE)
    assert figures == {
        "groups": 3,
        "at_punctuation": 0.6667,
        "cycles": 2,
        "cycle_mean_s": 3.5,
        "cycle_sd_s": 0.707,
        "inspiration_share": 0.1667,
        "inspiration_speech_r": 0.756,
        "breath_to_speech_db": -20.0,
        "overlaps": 0,
    }
    assert list(figures) == ["groups", "at_punctuation", "cycles", "cycle_mean_s", "cycle_sd_s",
                             "inspiration_share", "inspiration_speech_r", "breath_to_speech_db", "overlaps"]


def test_the_unrounded_figures():
    assert stats.cycles(GROUPS) == [3.0, 4.0]
    assert stats.inspiration_share(GROUPS) == pytest.approx(2 / 12)
    assert stats.inspiration_speech_r(GROUPS) == pytest.approx(2 / math.sqrt(7))
    assert stats.share_at_punctuation(GROUPS) == pytest.approx(2 / 3)


@pytest.mark.parametrize("text, following, expected", [
    ("Hello there. ", "Next", True),
    ("she said.\u201d ", "Next", True),
    ('he said, "wait!" ', "Next", True),
    ("wait \u2014 ", "next", True),
    ("and so\u2026 ", "next", True),
    ("(really?) ", "Next", True),
    ("first; ", "second", True),
    ("as follows: ", "one", True),
    ("the end of it\n\n", "New paragraph", True),
    ("the end of it", "\n \nNew paragraph", True),
    ("the end of it\n", "\nNew paragraph", True),
    ("a line\n", "goes on", False),
    ("I was wondering_ ", "whether", False),
    ("a word ", "and more", False),
    ("a hyphen- ", "ated", False),
    ("no full stop at the end", None, True),
])
def test_what_counts_as_punctuation(text, following, expected):
    assert stats.ends_at_punctuation(text, following) is expected


def test_the_median_level_difference_over_groups():
    # Breaths at -20, -40 and -20 dB against the speech: the median is -20.
    quiet = sound(GROUPS, [BREATH_LEVEL, BREATH_LEVEL / 10, BREATH_LEVEL])
    assert stats.breath_to_speech_db(GROUPS, quiet, RATE) == pytest.approx(-20.0)
    # Louder breaths: -20, +0 and +6.02 dB; the median is the middle one.
    loud = sound(GROUPS, [BREATH_LEVEL, SPEECH_LEVEL, 2 * SPEECH_LEVEL])
    assert stats.breath_to_speech_db(GROUPS, loud, RATE) == pytest.approx(0.0)


def test_a_silent_breath_is_one_step_of_a_16_bit_file():
    silent = sound(GROUPS, [0.0, 0.0, 0.0])
    assert stats.breath_to_speech_db(GROUPS, silent, RATE) == pytest.approx(20 * math.log10(1 / 32768 / 0.1))
    assert stats.take_stats(GROUPS, silent, RATE)["breath_to_speech_db"] == -70.31


def test_windows_outside_the_sound_are_left_out():
    short = sound(GROUPS)[:round(7.5 * RATE)]  # the third group's speech is missing
    assert stats.rms(short, RATE, 8.0, 12.0) is None
    assert stats.breath_to_speech_db(GROUPS, short, RATE) == pytest.approx(-20.0)


def test_no_correlation_from_too_few_groups_or_constant_durations():
    assert stats.inspiration_speech_r(GROUPS[:2]) is None
    constant = [group("a. ", (0.5, 1.1), (1.1, 4.186667)), group("b. ", (4.186667, 4.786667), (4.786667, 7.1)),
                group("c.", (7.1, 7.7), (7.7, 11.0))]
    assert [g["inspiration_end"] - g["inspiration_start"] for g in constant] != [0.6] * 3, "float noise"
    assert stats.inspiration_speech_r(constant) is None, "0.6 s each, to the microsecond: no variance"
    same_speech = [group("a. ", (0.0, 0.5), (0.5, 2.5)), group("b. ", (2.5, 3.5), (3.5, 5.5)),
                   group("c.", (5.5, 5.8), (5.8, 7.8))]
    assert stats.inspiration_speech_r(same_speech) is None
    assert stats.pearson([1, 2, 3], [2, 4, 6]) == pytest.approx(1.0)
    assert stats.pearson([1, 2, 3], [3, 2, 1]) == pytest.approx(-1.0)


def test_one_group_and_none():
    one = stats.take_stats(GROUPS[:1], sound(GROUPS[:1]), RATE)
    assert one["at_punctuation"] == 1.0 and one["cycles"] == 0
    assert one["cycle_mean_s"] is None and one["cycle_sd_s"] is None and one["inspiration_speech_r"] is None
    assert one["inspiration_share"] == 0.1667
    two = stats.take_stats(GROUPS[:2], sound(GROUPS[:2]), RATE)
    assert two["cycle_mean_s"] == 3.0 and two["cycle_sd_s"] is None
    empty = stats.take_stats([], np.zeros((0, 2)), RATE)
    assert empty == {"groups": 0, "at_punctuation": None, "cycles": 0, "cycle_mean_s": None, "cycle_sd_s": None,
                     "inspiration_share": None, "inspiration_speech_r": None, "breath_to_speech_db": None,
                     "overlaps": 0}


def test_overlapping_windows_are_counted():
    overlapping = [GROUPS[0], group("I was wondering_ ", (2.8, 3.5), (3.5, 7.0)), GROUPS[2]]
    assert stats.overlaps(overlapping) == 1
    assert stats.overlaps(GROUPS) == 0


def test_the_json_is_stable():
    figures = stats.take_stats(GROUPS, sound(GROUPS), RATE)
    text = stats.stats_json(figures)
    assert text == stats.stats_json(stats.take_stats(GROUPS, sound(GROUPS), RATE))
    assert json.loads(text) == figures and text.endswith("}\n") and "-0.0" not in text
    assert text.splitlines()[1] == ' "groups": 3,'


def test_the_plain_lines():
    lines = stats.summary_lines("line", stats.take_stats(GROUPS, sound(GROUPS), RATE))
    assert lines == [
        "line: 3 breath groups, 66.7% of breaths at punctuation",
        "line: breath cycle 3.50 s mean, SD 0.71 s over 2 cycles",
        "line: breathing in 16.7% of the time",
        "line: r(inspiration, next speech) = 0.756",
        "line: breath 20.0 dB below speech (median)",
    ]
    none = stats.summary_lines("one", stats.take_stats(GROUPS[:1], sound(GROUPS[:1]), RATE))
    assert none[1] == "one: breath cycle n/a mean, SD n/a over 0 cycles"
    assert none[3] == "one: r(inspiration, next speech) = n/a"
