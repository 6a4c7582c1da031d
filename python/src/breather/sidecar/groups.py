"""Breath groups: where a character breathes, in one of three placement styles.

A breath group is the stretch of text spoken on one breath. ``style`` (``protocol.STYLES``)
chooses how the groups are placed: ``paper``, the paper's algorithm exactly (below);
``reading``, the new default, which breathes where a person reading aloud does; and
``spontaneous``, which speaks longer and breathes off the boundaries more often. All three
tile the text exactly, keep words whole and take linear time.

The paper's style (Bernardet et al. 2017, Figure 3). From a start offset:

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

The reading style. The paper breaks at the budget unless a marker lies close, so with the
default markers only about half of its breaths fall at punctuation; people reading aloud
breathe almost only at punctuation and clause boundaries (90% of pauses in news reading
fall at punctuation, Pajupuu & Kerge 2006; Winkworth et al. 1994). ``reading`` looks at every
word boundary from the group's start up to a hard ceiling of ``CEILING_FACTOR`` times the
budget (the group never runs past it, except that a single word longer than that stays
whole) and takes the one of lowest cost:

    cost = STRENGTH_COST[strength]
         + UNDER_COST * max(0, budget - s) / budget
         + OVER_COST  * max(0, s - budget) / budget
         + (SHORT_COST if s < SHORT_SHARE * budget and strength < PARAGRAPH else 0)

where ``s`` is the group's syllables if it ends there. A tie goes to the earlier boundary.
The strengths, from strongest (``boundary_strengths``):

- ``PARAGRAPH``: a blank line follows the word (and the end of the text);
- ``SENTENCE``: the word ends with ``. ! ? …`` (not after an abbreviation or an initial,
  as for the paper's markers);
- ``CLAUSE_MARK``: it ends with ``; :``, a dash, or a closing bracket or quote;
- ``COMMA``: it ends with a comma;
- ``PHRASE``: the next word starts a clause or a phrase: a conjunction, relative pronoun or
  preposition of ``CLAUSE_WORDS`` for the language (en, de, fr, es); other languages have no
  list and fall back to punctuation only;
- ``WORD``: any other word boundary.

Full-width and CJK punctuation counts as its ASCII counterpart, as for the markers. The
configured markers still count: a word carrying one is at least a ``COMMA`` boundary (a
"\n" marker makes every line break one). ``_`` forces a pause, when it is one of the
markers: the group ends at the first ``_`` before the ceiling. ``urgencyLimit`` is the
paper's own parameter and plays no part here: the ceiling and the costs take its place.

The constants and why:

- ``STRENGTH_COST`` 0, 0.1, 0.3, 0.45, 1.0, 1.6 (paragraph ... word): in units of the
  budget's share, so a sentence end 0.35 budgets early (0.1 + 0.35) still beats a comma right
  at the budget (0.45), a comma half a budget early (0.45 + 0.5) beats a clause word at the
  budget (1.0), and a plain word boundary (1.6) loses to any punctuation within about a
  budget's distance. Tuned on tests/python/data/prose.txt and examples/passage.txt: 94% and
  100% of the breaths at punctuation (the target is 90%), groups of 13.4 syllables on average
  with an SD of 3.4 to 4.4 at the default budget of 13.94 (the paper's style: SD 2.8).
- ``UNDER_COST`` 1.0, ``OVER_COST`` 1.5: running over the budget costs more than stopping
  short, because past it the speaker draws on the expiratory reserve (physiology.md).
- ``CEILING_FACTOR`` 2: a group of twice the budget is about the most a reader says on one
  breath; past it the breath must come, boundary or not.
- ``SHORT_SHARE`` 0.3, ``SHORT_COST`` 1.0: a breath after a word or two ("Yes. |") wastes
  the breath and sounds like a gasp; only a paragraph end makes it worthwhile.

The ``break`` of a group in these styles names what it broke at: the punctuation (``.``,
``!``, ``?``, ``…``, ``;``, ``:``, ``—``, ``-``, ``,``; ``)`` for a closing bracket, ``"`` for a closing
quote), ``\n`` for a paragraph end, a marker, ``_``, ``clause`` before a clause word, ``word``
or ``end``. A break other than ``word``, ``clause`` and ``end`` is at punctuation.

The spontaneous style. Spontaneous speech has longer breath groups than reading and more
breaths at grammatically inappropriate places (Wang et al. 2010). ``spontaneous`` scales
the budget by ``SPONTANEOUS_BUDGET_FACTOR`` (1.3) and places the groups as ``reading`` does,
except that a share of them, ``SPONTANEOUS_OFF_BOUNDARY`` (20%), breaks at the plain word
boundary nearest the scaled budget instead: a hesitation breath. Which groups those are
follows from a hash of the group's start offset (CRC-32), so the same text always gives
the same groups, with no random generator to seed.

Both styles look at each word boundary of a group's window once; a window spans at most
twice the budget and the next group starts inside it, so the work stays linear in the text.
The boundary strengths are computed once per index, on first use.
"""

from __future__ import annotations

import bisect
import re
import zlib
from array import array
from collections.abc import Iterable
from dataclasses import asdict, dataclass
from itertools import accumulate

from breather.protocol import DEFAULT_LENGTH_UTTERANCE, DEFAULT_STYLE, STYLES, URGENCY_FACTOR
from breather.sidecar import normalize, syllables
from breather.sidecar.syllables import SYLLABIC_CHARS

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
# White space after a word that holds a line break (the "\n" marker), or a blank line (a
# paragraph end: two line feeds, or two carriage returns, in the one run of white space).
_LINE_BREAK = re.compile(r"[\n\r]")
_BLANK_LINE = re.compile(r"\n\s*\n|\r\s*\r")
_UNSPOKEN = re.compile(f"[{_PICTOGRAPHS}](?:[{_EMOJI_MARKS}]|\u200d[{_PICTOGRAPHS}])*|[{_EMOJI_MARKS}]")

# Boundary strengths of the reading and spontaneous styles, weakest first (the module's text).
WORD, PHRASE, COMMA, CLAUSE_MARK, SENTENCE, PARAGRAPH = range(6)
STRENGTH_COST = (1.6, 1.0, 0.45, 0.3, 0.1, 0.0)  # by strength, in budget shares: see the module's text
UNDER_COST = 1.0  # per budget share short of the budget
OVER_COST = 1.5  # per budget share over it: the expiratory reserve is drawn on
CEILING_FACTOR = 2.0  # the hard ceiling, in budgets
SHORT_SHARE = 0.3  # a group shorter than this share of the budget...
SHORT_COST = 1.0  # ...costs this much more, unless it ends a paragraph
SPONTANEOUS_BUDGET_FACTOR = 1.3  # spontaneous breath groups are longer than read ones
SPONTANEOUS_OFF_BOUNDARY = 0.20  # the share of spontaneous breaths at a plain word boundary
# What ends a sentence, and so the breaks after which a character waits BreathPlanner.sentencePause
# before breathing (its sentenceBreaks; held together by tests/python/test_protocol_sc.py). "…"
# is one: a reader pauses at a trailing-off at least as long as at a period, and "..." breaks as ".".
SENTENCE_MARKS = frozenset(".!?…")
_CLAUSE_MARKS = frozenset(";:—–-")
_BRACKET_CLOSERS = frozenset(")]}）］｝」』】〕〉》〗〙")
_QUOTE_CLOSERS = frozenset("\"”»〟＂")  # not "'" or "’", which end words as apostrophes too
# Words that start a clause or a phrase, lower case: coordinating and subordinating
# conjunctions, relative pronouns and the common prepositions. A reader may breathe before
# them; the breath then comes between two phrases, not inside one.
CLAUSE_WORDS: dict[str, frozenset[str]] = {
    "en": frozenset("""and but or nor so yet because although though while whereas since unless until
        which who whom whose where when whether that if after before as about above across against along
        among around at behind below beneath beside between beyond by during for from in inside into near
        of off on onto out outside over through throughout to toward towards under underneath upon with
        within without""".split()),
    "de": frozenset("""und aber oder denn sondern doch weil obwohl obgleich während da damit dass daß ob
        wenn als bevor nachdem bis seit sobald solange welcher welche welches deren dessen wo
        auf aus bei mit nach von zu an in über unter vor hinter neben zwischen durch für gegen
        ohne um trotz wegen""".split()),
    "fr": frozenset("""et mais ou donc or ni car parce puisque quand lorsque si comme bien qui que quoi
        dont où afin pendant avant après depuis dans sur sous avec sans pour par chez entre vers contre
        malgré selon jusqu""".split()),
    "es": frozenset("""y e o u pero sino ni porque aunque pues mientras cuando si como que quien quienes
        cual cuales cuyo donde después antes a ante bajo con contra de desde durante en entre hacia hasta
        mediante para por según sin sobre tras""".split()),
}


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


def _starts_clause(token: str, clause_words: frozenset[str]) -> bool:
    """Whether a word starts a clause or a phrase (``CLAUSE_WORDS``), as "qu'il" does."""
    word = token.lstrip(_OPENERS).lower()
    head = word.split("'")[0].split("’")[0]  # "qu'il", "jusqu'à"
    return word.rstrip(".,;:!?…\"”»)") in clause_words or head in clause_words


def spoken_text(text: str) -> str:
    """The words of a slice as they are to be spoken: no underscores, no emoji, single spaces."""
    return " ".join(_UNSPOKEN.sub(" ", text).replace("_", " ").split())


class TextIndex:
    """Words, syllables and marker positions of one text, computed once."""

    def __init__(self, text: str, markers: tuple[str, ...] = DEFAULT_MARKERS, lang: str = "en"):
        syllables.check_language(lang)
        self._strengths: bytearray | None = None  # boundary_strengths(), on first use
        self._candidates: array[int] | None = None  # boundary_candidates(), on first use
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
        self._index_markers()

    def _index_markers(self) -> None:
        text, starts, ends = self.text, self.word_starts, self.word_ends
        if "\n" in self.markers:
            self.marker_words["\n"] = array("I", self._words_before(_LINE_BREAK))
        token_markers = tuple(m for m in self.markers if m != "\n")
        if not token_markers:
            return
        # A token's markers depend on the token alone, except for the last word's (a period
        # there is no abbreviation's): natural text repeats its tokens, so each is looked at once.
        seen: dict[str, tuple[str, ...]] = {}
        last = len(starts) - 1
        for i in range(last + 1):
            token = text[starts[i]:ends[i]]
            found = seen.get(token)
            if found is None or i == last:
                found = self._token_markers(token, i, token_markers)
                if i != last:
                    seen[token] = found
            for m in found:
                self.marker_words[m].append(i)

    def _words_before(self, gap: re.Pattern[str]) -> list[int]:
        """The words whose following white space holds a match of ``gap``, ascending: found
        in the text at once, not gap by gap (only white space lies between two words)."""
        found: list[int] = []
        for match in gap.finditer(self.text):
            word = bisect.bisect_right(self.word_ends, match.start()) - 1
            if word >= 0 and (not found or found[-1] != word):  # leading white space has none
                found.append(word)
        return found

    def _token_markers(self, token: str, i: int, markers: tuple[str, ...]) -> tuple[str, ...]:
        bare = token.rstrip(_CLOSERS)
        last = MARKER_EQUIVALENTS.get(bare[-1:], bare[-1:])
        if last not in markers or (bare.endswith(".") and self._is_abbreviation(bare, i)):
            return ()
        return (last,)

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

    def next_group(self, start: int, length_utterance: float, urgency_limit: float,
                   style: str = DEFAULT_STYLE) -> BreathGroup:
        """The breath group that starts at character offset ``start``, placed in ``style``."""
        if style == "paper":
            return self.paper_group(start, length_utterance, urgency_limit)
        if style == "reading":
            return self.placed_group(start, length_utterance, off_boundary=False)
        if style == "spontaneous":
            share = (zlib.crc32(start.to_bytes(8, "little")) % 10_000) / 10_000
            return self.placed_group(start, SPONTANEOUS_BUDGET_FACTOR * length_utterance,
                                     off_boundary=share < SPONTANEOUS_OFF_BOUNDARY)
        raise ValueError(f"unknown style {style!r}; use one of {', '.join(STYLES)}")

    def _check_start(self, start: int) -> int:
        """The index of the first word of a group starting at ``start``, or ValueError."""
        if not 0 <= start < len(self.text):
            raise ValueError(f"offset {start} is outside the text (length {len(self.text)})")
        first = self.word_at(start)
        if first > 0 and self.boundary_after(first - 1) != start:
            raise ValueError(f"offset {start} is not a group boundary (inside a word or its trailing space)")
        return first

    def paper_group(self, start: int, length_utterance: float, urgency_limit: float) -> BreathGroup:
        """The paper's breath group that starts at character offset ``start``."""
        first = self._check_start(start)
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

    def placed_group(self, start: int, budget: float, off_boundary: bool) -> BreathGroup:
        """The group at ``start`` ending at the boundary of lowest cost (the module's text);
        with ``off_boundary``, at the plain word boundary nearest the budget instead."""
        first = self._check_start(start)
        words = len(self.word_starts)
        if first == words:
            return self._group(start, len(self.text), first, first, "end")
        base = self.cumulative[first]
        if self.cumulative[words] - base <= budget:
            return self._group(start, len(self.text), first, words, "end")
        strengths = self.boundary_strengths()
        # The last word that keeps the group within the ceiling; the first word always goes.
        ceiling = bisect.bisect_right(self.cumulative, base + CEILING_FACTOR * budget, lo=first + 1) - 2
        ceiling = min(max(ceiling, first), words - 1)
        # A "_" forces a pause: the group ends there or at a better boundary before it.
        forced = self._first_marker("_", first, ceiling)
        if forced is not None:
            ceiling = forced
        best, best_cost = first, float("inf")
        cumulative = self.cumulative
        if off_boundary:
            for word in range(first, ceiling + 1):
                if strengths[word] == WORD:
                    cost = abs(cumulative[word + 1] - base - budget)
                    if cost < best_cost:
                        best, best_cost = word, cost
            if best_cost < float("inf"):
                return self._finish(start, first, best, "word")
        # Every plain word boundary costs at least STRENGTH_COST[WORD]: the others are weighed
        # first (about a third of the boundaries), and the plain ones only when none beats that.
        candidates = self.boundary_candidates()
        lo = bisect.bisect_left(candidates, first)
        hi = bisect.bisect_right(candidates, ceiling, lo=lo)
        # (A forced "_" is a marker, so at least a COMMA boundary: it is among them.)
        best, best_cost = self._cheapest(candidates[lo:hi], forced, base, budget)
        if best_cost >= STRENGTH_COST[WORD]:
            best, best_cost = self._cheapest(range(first, ceiling + 1), forced, base, budget)
        label = "_" if best == forced else self._break_label(best, strengths[best])
        return self._finish(start, first, best, label)

    def _cheapest(self, words: Iterable[int], forced: int | None, base: int, budget: float) -> tuple[int, float]:
        """The word of lowest cost among ``words`` (ascending); a tie goes to the earlier."""
        strengths, cumulative = self.boundary_strengths(), self.cumulative
        best, best_cost = -1, float("inf")
        for word in words:
            strength = PARAGRAPH if word == forced else strengths[word]
            cost = self._cost(strength, cumulative[word + 1] - base, budget)
            if cost < best_cost:
                best, best_cost = word, cost
        return best, best_cost

    @staticmethod
    def _cost(strength: int, said: int, budget: float) -> float:
        """The cost of ending a group of ``said`` syllables at a boundary (the module's text)."""
        cost = STRENGTH_COST[strength]
        if said < budget:
            cost += UNDER_COST * (budget - said) / budget
            if said < SHORT_SHARE * budget and strength < PARAGRAPH:
                cost += SHORT_COST
        else:
            cost += OVER_COST * (said - budget) / budget
        return cost

    def boundary_candidates(self) -> array[int]:
        """The words after which the boundary is stronger than a plain word's, ascending."""
        if self._candidates is None:
            strengths = self.boundary_strengths()
            self._candidates = array("I", (i for i, s in enumerate(strengths) if s > WORD))
        return self._candidates

    def _first_marker(self, marker: str, first: int, last: int) -> int | None:
        """The first word from ``first`` to ``last`` carrying ``marker``, if it is a marker."""
        words = self.marker_words.get(marker)
        if words is None:
            return None
        at = bisect.bisect_left(words, first)
        return words[at] if at < len(words) and words[at] <= last else None

    def boundary_strengths(self) -> bytearray:
        """The strength of the boundary after every word (the module's text), computed once."""
        if self._strengths is None:
            self._strengths = self._compute_strengths()
        return self._strengths

    def _compute_strengths(self) -> bytearray:
        text, starts, ends = self.text, self.word_starts, self.word_ends
        count = len(starts)
        clause_words = CLAUSE_WORDS.get(self.lang.lower().replace("_", "-").split("-")[0], frozenset())
        strengths = bytearray(count)
        # Both depend on a token alone (but for the last word, a paragraph end anyway), and
        # natural text repeats its tokens: each is classified once.
        punctuation: dict[str, int] = {}
        starts_clause: dict[str, bool] = {}
        following = text[starts[0]:ends[0]] if count else ""
        for i in range(count - 1):
            token = following
            following = text[starts[i + 1]:ends[i + 1]]
            strength = punctuation.get(token)
            if strength is None:
                strength = punctuation[token] = self._punctuation_strength(token, i)
            if strength < PHRASE and clause_words:
                clause = starts_clause.get(following)
                if clause is None:
                    clause = starts_clause[following] = _starts_clause(following, clause_words)
                if clause:
                    strength = PHRASE
            strengths[i] = strength
        if count:
            strengths[count - 1] = PARAGRAPH
        for i in self._words_before(_BLANK_LINE):
            strengths[i] = PARAGRAPH
        for marked in self.marker_words.values():
            for i in marked:
                strengths[i] = max(strengths[i], COMMA)
        return strengths

    def _punctuation_strength(self, token: str, i: int) -> int:
        bare = token.rstrip(_CLOSERS)
        last = MARKER_EQUIVALENTS.get(bare[-1:], bare[-1:])
        if last in SENTENCE_MARKS:
            if last == "." and self._is_abbreviation(bare, i):
                return WORD
            return SENTENCE
        if last in _CLAUSE_MARKS:
            return CLAUSE_MARK
        if last == ",":
            return COMMA
        if bare != token and (token[-1] in _BRACKET_CLOSERS or token[-1] in _QUOTE_CLOSERS):
            return CLAUSE_MARK
        return WORD

    def _break_label(self, word: int, strength: int) -> str:
        """What a placed group broke at, for its ``break`` (the module's text)."""
        last_word = word + 1 == len(self.word_starts)
        if strength == PARAGRAPH and not last_word:
            return "\n"
        if strength == PHRASE:
            return "clause"
        if strength == WORD:
            return "word"
        token = self.text[self.word_starts[word]:self.word_ends[word]]
        bare = token.rstrip(_CLOSERS)
        last = MARKER_EQUIVALENTS.get(bare[-1:], bare[-1:])
        if last in ALLOWED_MARKERS:
            return "—" if last == "–" else last
        if token[-1] in _BRACKET_CLOSERS:
            return ")"
        if token[-1] in _QUOTE_CLOSERS:
            return '"'
        marker = next((m for m in self.markers if self._first_marker(m, word, word) is not None), None)
        return marker if marker is not None else "end" if last_word else "word"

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
    style: str = DEFAULT_STYLE,
) -> list[BreathGroup]:
    """All breath groups of a text, in order, placed in ``style``; they tile it exactly.

    ``urgency_limit`` defaults to the paper's rule, ``URGENCY_FACTOR`` times the budget (only
    ``paper`` uses it).
    """
    if style not in STYLES:
        raise ValueError(f"unknown style {style!r}; use one of {', '.join(STYLES)}")
    if urgency_limit is None:
        urgency_limit = default_urgency_limit(length_utterance)
    check_budget(length_utterance, urgency_limit)
    index = TextIndex(text, markers, lang)
    groups: list[BreathGroup] = []
    offset = 0
    while offset < len(text):
        group = index.next_group(offset, length_utterance, urgency_limit, style)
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
