"""Breath groups: the paper's text-parsing algorithm (Bernardet et al. 2017, Figure 3).

A breath group is the stretch of text spoken on one breath. From a start offset:

1. step through the words until ``length_utterance`` syllables are reached;
2. map that position back onto the original text (the end of the word that reached it);
3. search forward and backward from there for pause markers, by default "." and "_";
4. if every marker is farther than ``urgency_limit`` characters away, break at that
   word boundary;
5. otherwise break at a marker, preferring earlier markers of the list ("." > "_");
6. the rest of the text is the new input.

What the paper leaves open, decided here:

- *Words* are maximal runs of non-white-space characters, except in Chinese, Japanese and
  Korean, which are written without spaces: each Han ideograph, kana or Hangul syllable
  (``syllables.SYLLABIC_CHARS``, about one syllable each) starts a word of its own, which
  takes the punctuation after it (``文。``), so that the budget can split such text. A group
  always ends at a word boundary, and the white space after its last word belongs to it,
  so the groups tile the text exactly: joined, they give back the original, character for
  character. Leading white space belongs to the first group.
- *A marker* counts where a word ends with it (closing quotes and brackets after it are
  allowed: ``end."``, ``文。」``) and ``"\\n"`` counts where the white space after a word
  holds a line break. Full-width and CJK punctuation counts as its ASCII counterpart
  (``MARKER_EQUIVALENTS``: "。" as ".", "、" and "，" as ",", "！" as "!"...). A "." is
  no marker after a title or Latin abbreviation ("Dr.", "e.g.") or a single-letter initial
  ("J."), and never inside a word ("3.14", "p.m" in "p.m.," is fine: the token ends with
  ","). Marker distance is counted in characters from the end of the word that reached
  the budget to the end of the word carrying the marker.
- *A tie* between a forward and a backward marker of the same kind goes backward: the
  breath comes earlier and the group stays within its budget.
- *A single word longer than the budget* stays whole: it is a group of its own.
- *Text that ends before the budget* is one last group, with break ``"end"``.
- *The underscore* marks a pause and is never spoken: it is removed from ``spoken``.
- *Runs of white space*, tabs and line ends collapse to one space in ``spoken``.
- *Emoji and other pictographs* (``_PICTOGRAPHS``, with their joiners, skin tones and
  variation selectors) count no syllables, and they are left out of ``spoken``: espeak-ng
  would read them by name ("grinning face"). They stay in ``text``, which still tiles.
- Empty text gives no groups; text with no words (only white space, markers or emoji) gives one
  group whose ``spoken`` is empty, so that the text is still tiled.

Parsing is linear in the text: the words, their syllables and the marker positions are
indexed once (``TextIndex``), and each group is found by bisection in that index.
"""

from __future__ import annotations

import bisect
import re
from array import array
from dataclasses import asdict, dataclass
from itertools import accumulate

from breather import normalize, syllables
from breather.protocol import DEFAULT_LENGTH_UTTERANCE, URGENCY_FACTOR
from breather.syllables import SYLLABIC_CHARS

DEFAULT_MARKERS: tuple[str, ...] = (".", "_")
ALLOWED_MARKERS = frozenset(".,;:?!_\n-–—…")
# Punctuation of other scripts that ends a word as an allowed marker does: it counts as that
# marker, so that "。" breaks where "." would. (Full-width and small forms, CJK, Arabic, Devanagari.)
MARKER_EQUIVALENTS = {
    "。": ".", "．": ".", "｡": ".", "﹒": ".", "।": ".", "॥": ".",
    "、": ",", "，": ",", "､": ",", "﹐": ",", "﹑": ",", "،": ",",
    "；": ";", "﹔": ";", "؛": ";", "：": ":", "﹕": ":",
    "？": "?", "﹖": "?", "؟": "?", "⁇": "?", "⁈": "?", "⁉": "?",
    "！": "!", "﹗": "!", "‼": "!", "－": "-", "‥": "…",
}
_CLOSERS = "\"'“”‘’»)]}）］｝」』】〕〉》〗〙〟＂＇"
_OPENERS = "\"'“‘«([{（［｛「『【〔〈《〖〘〝＂＇"
# Every CJK syllabic character starts a word; other words are runs of non-white-space.
_WORD = re.compile(f"[{SYLLABIC_CHARS}][^\\s{SYLLABIC_CHARS}]*|[^\\s{SYLLABIC_CHARS}]+")
_INITIAL = re.compile(f"(?![{SYLLABIC_CHARS}])[^\\W\\d_]\\.")  # "J." but not "文."
# Emoji and other pictographs that espeak-ng reads by name: the emoji planes, Miscellaneous
# Technical (⌚), Geometric Shapes (▶), Miscellaneous Symbols and Dingbats (☀ ❤), Miscellaneous
# Symbols and Arrows (⭐). Letter-like signs that are words (© ™ °) and arrows stay.
_PICTOGRAPHS = "\U0001f000-\U0001faff\u2300-\u23ff\u25a0-\u25ff\u2600-\u27bf\u2b00-\u2bff"
_EMOJI_MARKS = "\ufe0e\ufe0f\u20e3\U000e0020-\U000e007f"  # variation selectors, keycap, tags
_UNSPOKEN = re.compile(f"[{_PICTOGRAPHS}](?:[{_EMOJI_MARKS}]|\u200d[{_PICTOGRAPHS}])*|[{_EMOJI_MARKS}]")


@dataclass(frozen=True)
class BreathGroup:
    """One breath group: ``text`` is exactly ``source[start:end]``."""

    text: str
    start: int
    end: int
    spoken: str
    syllables: int
    brk: str  # the marker it broke at, "word" or "end"

    def as_dict(self) -> dict[str, object]:
        d = asdict(self)
        d["break"] = d.pop("brk")
        return d


def parse_markers(spec: str | None) -> tuple[str, ...]:
    """Markers in priority order from a string of marker characters; "\\n" is a line break.

    A marker's equivalent ("。" for ".") names the same marker.
    """
    if spec is None:
        return DEFAULT_MARKERS
    chars = spec.replace("\\n", "\n")
    markers: list[str] = []
    for ch in (MARKER_EQUIVALENTS.get(c, c) for c in chars):
        if ch not in ALLOWED_MARKERS:
            shown = "\\n" if ch == "\n" else ch
            raise ValueError(f"unknown pause marker {shown!r}; use any of . , ; : ? ! _ - – — … \\n")
        if ch not in markers:
            markers.append(ch)
    if not markers:
        raise ValueError("the marker list is empty")
    return tuple(markers)


def spoken_text(text: str) -> str:
    """The words of a slice as they are to be spoken: no underscores, no emoji, single spaces."""
    return " ".join(_UNSPOKEN.sub(" ", text).replace("_", " ").split())


class TextIndex:
    """Words, syllables and marker positions of one text, computed once."""

    def __init__(self, text: str, markers: tuple[str, ...] = DEFAULT_MARKERS, lang: str = "en"):
        syllables.check_language(lang)
        self.text = text
        self.markers = markers
        self.lang = lang
        spans = [m.span() for m in _WORD.finditer(text)]
        # Unsigned 32-bit arrays, not lists of ints: 4 bytes a number instead of about 36, for
        # texts up to the sidecar's limit (16 MiB, far below 2**32). bisect works on them.
        self.word_starts = array("I", (a for a, _ in spans))
        self.word_ends = array("I", (b for _, b in spans))
        counts = (syllables.count_word(text[a:b], lang) for a, b in spans)
        self.cumulative = array("I", accumulate(counts, initial=0))
        # For each marker: the indices of the words after which it falls, ascending.
        self.marker_words: dict[str, array[int]] = {m: array("I") for m in markers}
        for i, (a, b) in enumerate(spans):
            for m in self._markers_after(i, a, b):
                self.marker_words[m].append(i)

    def _markers_after(self, i: int, a: int, b: int) -> list[str]:
        token = self.text[a:b]
        bare = token.rstrip(_CLOSERS)
        last = MARKER_EQUIVALENTS.get(bare[-1:], bare[-1:])
        found = []
        for m in self.markers:
            if m == "\n":
                gap_end = self.word_starts[i + 1] if i + 1 < len(self.word_starts) else len(self.text)
                if "\n" in self.text[b:gap_end] or "\r" in self.text[b:gap_end]:
                    found.append(m)
            elif last == m:
                if bare.endswith(".") and self._is_abbreviation(bare, i):
                    continue
                found.append(m)
        return found

    def _is_abbreviation(self, bare: str, i: int) -> bool:
        if i + 1 == len(self.word_starts):
            return False  # the text ends here: the period ends a sentence after all
        if _INITIAL.fullmatch(bare.lstrip(_OPENERS)):
            return True
        abbreviation = normalize.abbreviation_of(bare)
        return abbreviation in normalize.NON_FINAL_ABBREVIATIONS

    def word_at(self, offset: int) -> int:
        """Index of the first word that starts at or after ``offset``."""
        return bisect.bisect_left(self.word_starts, offset)

    def boundary_after(self, word: int) -> int:
        """The offset where the group ending with word ``word`` ends: the next word's start."""
        nxt = word + 1
        return self.word_starts[nxt] if nxt < len(self.word_starts) else len(self.text)

    def next_group(self, start: int, length_utterance: float, urgency_limit: float) -> BreathGroup:
        """The breath group that starts at character offset ``start``."""
        if not 0 <= start < len(self.text):
            raise ValueError(f"offset {start} is outside the text (length {len(self.text)})")
        first = self.word_at(start)
        if first > 0 and self.boundary_after(first - 1) != start:
            raise ValueError(f"offset {start} is not a group boundary (inside a word or its trailing space)")
        if first == len(self.word_starts):
            return self._group(start, len(self.text), first, first, "end")
        # Step 1: the first word at which the syllable count reaches the budget.
        target = self.cumulative[first] + length_utterance
        reach = bisect.bisect_left(self.cumulative, target, lo=first + 1) - 1
        if reach >= len(self.word_starts):
            return self._group(start, len(self.text), first, len(self.word_starts), "end")
        reach = max(reach, first)  # a word longer than the budget stays whole
        # Steps 2-5: from the end of that word in the original text, the marker of highest
        # priority within the urgency limit.
        for marker in self.markers:
            word = self._nearest_marker(marker, first, reach, urgency_limit)
            if word is not None:
                return self._finish(start, first, word, marker)
        return self._finish(start, first, reach, "word")

    def _nearest_marker(self, marker: str, first: int, reach: int, limit: float) -> int | None:
        """The word carrying ``marker`` nearest to the end of word ``reach``, within the limit."""
        words = self.marker_words[marker]
        lo = bisect.bisect_left(words, first)  # the group keeps at least one word
        at = bisect.bisect_right(words, reach, lo=lo)
        position = self.word_ends[reach]
        back = words[at - 1] if at > lo else None
        fwd = words[at] if at < len(words) else None
        back_distance = position - self.word_ends[back] if back is not None else None
        fwd_distance = self.word_ends[fwd] - position if fwd is not None else None
        if back_distance is not None and back_distance <= limit:
            if fwd_distance is None or back_distance <= fwd_distance:
                return back  # a tie goes backward
        if fwd_distance is not None and fwd_distance <= limit:
            return fwd
        return None

    def _finish(self, start: int, first: int, last: int, brk: str) -> BreathGroup:
        end = self.boundary_after(last)
        if end == len(self.text) and brk == "word":
            brk = "end"
        return self._group(start, end, first, last + 1, brk)

    def _group(self, start: int, end: int, first: int, stop: int, brk: str) -> BreathGroup:
        text = self.text[start:end]
        count = self.cumulative[stop] - self.cumulative[first]
        return BreathGroup(text, start, end, spoken_text(text), count, brk)


def breath_groups(
    text: str,
    length_utterance: float = DEFAULT_LENGTH_UTTERANCE,
    urgency_limit: float | None = None,
    markers: tuple[str, ...] = DEFAULT_MARKERS,
    lang: str = "en",
) -> list[BreathGroup]:
    """All breath groups of a text, in order; they tile it exactly.

    ``urgency_limit`` defaults to the paper's rule, ``URGENCY_FACTOR`` times the budget.
    """
    if urgency_limit is None:
        urgency_limit = default_urgency_limit(length_utterance)
    check_budget(length_utterance, urgency_limit)
    index = TextIndex(text, markers, lang)
    groups: list[BreathGroup] = []
    offset = 0
    while offset < len(text):
        group = index.next_group(offset, length_utterance, urgency_limit)
        groups.append(group)
        offset = group.end
    return groups


def default_urgency_limit(length_utterance: float) -> float:
    """The urgency limit in characters when none is given: the paper's 2 x budget."""
    return URGENCY_FACTOR * length_utterance


def check_budget(length_utterance: float, urgency_limit: float) -> None:
    """Raise ValueError unless the syllable budget is positive and the limit not negative."""
    if not length_utterance > 0 or length_utterance != length_utterance or length_utterance == float("inf"):
        raise ValueError(f"the syllable budget must be a positive number, not {length_utterance!r}")
    if not urgency_limit >= 0 or urgency_limit == float("inf"):
        raise ValueError(f"the urgency limit must be zero or more characters, not {urgency_limit!r}")
