"""The breath-group parser: the paper's algorithm, and the groups tiling the text.

Every test here is of the ``paper`` style: ``breath_groups`` below is the library's with
``style="paper"``. The other styles are tested in test_styles.py.
"""

import re
import unicodedata

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from breather.protocol import DEFAULT_LENGTH_UTTERANCE
from breather.sidecar import groups as parser
from breather.sidecar.groups import DEFAULT_MARKERS, BreathGroup, TextIndex, parse_markers, spoken_text
from breather.sidecar.syllables import SYLLABIC_CHARS

CJK_SYLLABLE = re.compile(f"[{SYLLABIC_CHARS}]")

def breath_groups(text: str, length_utterance: float = DEFAULT_LENGTH_UTTERANCE, urgency_limit: float | None = None,
                  markers: tuple[str, ...] = DEFAULT_MARKERS, lang: str = "en") -> list[BreathGroup]:
    return parser.breath_groups(text, length_utterance, urgency_limit, markers, lang, style="paper")


PAPER_EXAMPLE = "Hello there. I was wondering_ whether you could help me."


def texts(groups):
    return [g.text for g in groups]


def assert_tiles(text, groups):
    assert "".join(g.text for g in groups) == text
    position = 0
    for g in groups:
        assert g.start == position and g.end > g.start
        assert text[g.start:g.end] == g.text
        position = g.end
    assert position == len(text)


def assert_no_word_split(text, groups):
    for g in groups[:-1]:
        # The group ends with white space, or the next one starts with a CJK syllable (a word
        # of its own): never a break between two other non-space characters.
        assert g.text[-1].isspace() or CJK_SYLLABLE.match(text[g.end]), (g, text[g.end:g.end + 5])


def assert_spoken_keeps_what_is_said(text, spoken):
    """`spoken` is the text without "_", with single spaces, and without only symbols and
    marks (emoji, their joiners and selectors): every letter, digit and punctuation stays."""
    assert "_" not in spoken and spoken == " ".join(spoken.split())
    said = iter(spoken.replace(" ", ""))
    expected = next(said, None)
    for ch in text:
        if ch.isspace() or ch == "_":
            continue
        if ch == expected:
            expected = next(said, None)
        else:
            # Cn: a pictograph newer than this Python's Unicode data (U+1F774 is Unicode 15's).
            assert unicodedata.category(ch) in ("So", "Sk", "Mn", "Me", "Cf", "Cn"), (ch, text, spoken)
    assert expected is None, (spoken, text)


def test_breaks_at_the_period_within_the_urgency_limit():
    groups = breath_groups(PAPER_EXAMPLE, length_utterance=4, urgency_limit=8)
    assert texts(groups)[0] == "Hello there. "
    assert groups[0].brk == "."


def test_the_period_wins_over_a_nearer_underscore():
    # Budget reached at "wondering_" (8 syllables); "." is 17 characters back, "_" right here.
    groups = breath_groups(PAPER_EXAMPLE, length_utterance=8, urgency_limit=20)
    assert texts(groups)[0] == "Hello there. "
    groups = breath_groups(PAPER_EXAMPLE, length_utterance=8, urgency_limit=16)
    assert texts(groups)[0] == "Hello there. I was wondering_ "
    assert groups[0].brk == "_"


def test_breaks_at_a_word_when_every_marker_is_too_far():
    text = "one two three four five six seven eight nine ten eleven twelve."
    groups = breath_groups(text, length_utterance=3, urgency_limit=2)
    assert texts(groups)[0] == "one two three "
    assert groups[0].brk == "word"
    assert groups[-1].brk == "end"


def test_a_tie_between_forward_and_backward_goes_backward():
    # One syllable a word: the budget is reached at "c" (end 9); "ah." ends 6 characters
    # back, "eh." ends 6 characters ahead.
    text = "ah. bbb c d eh. f"
    index = TextIndex(text)
    assert list(index.cumulative[:4]) == [0, 1, 2, 3]
    assert [index.word_ends[i] for i in index.marker_words["."]] == [3, 15]
    groups = breath_groups(text, length_utterance=3, urgency_limit=10)
    assert texts(groups)[0] == "ah. "


def test_forward_marker_when_nearer():
    text = "aa bb. cc dd ee ff gg. hh"
    groups = breath_groups(text, length_utterance=3, urgency_limit=10)
    assert texts(groups)[0] == "aa bb. "
    groups = breath_groups(text, length_utterance=6, urgency_limit=10)
    assert texts(groups)[0] == "aa bb. cc dd ee ff gg. "


def test_a_word_longer_than_the_budget_stays_whole():
    word = "antidisestablishmentarianism"
    groups = breath_groups(f"{word} is long", length_utterance=2, urgency_limit=0)
    assert groups[0].text == f"{word} "
    assert groups[0].syllables > 2


def test_text_that_ends_before_the_budget_is_one_group():
    groups = breath_groups("Just a few words", length_utterance=50)
    assert len(groups) == 1 and groups[0].brk == "end"


def test_the_underscore_is_never_spoken_and_white_space_collapses():
    groups = breath_groups("Wait_ for it _ now\t\tplease\r\n", length_utterance=100)
    assert groups[0].spoken == "Wait for it now please"
    assert spoken_text("a_b") == "a b"


def test_periods_that_end_no_sentence_are_no_markers():
    text = "Dr. Smith met J. Doe at 3.14 and e.g. them all."
    index = TextIndex(text)
    assert [text[index.word_starts[i]:index.word_ends[i]] for i in index.marker_words["."]] == ["all."]
    # At the end of the text an abbreviation's period does end the sentence.
    assert list(TextIndex("Ask the Dr.").marker_words["."]) == [2]
    # "p.m." and "etc." may end sentences.
    assert len(TextIndex("It was 5 p.m. Then etc. So").marker_words["."]) == 2


def test_markers_after_closing_quotes_and_line_breaks():
    text = 'He said "stop." Then\nleft'
    index = TextIndex(text, parse_markers(".\\n"))
    assert list(index.marker_words["."]) == [2]
    assert list(index.marker_words["\n"]) == [3]


def test_user_markers_and_priority():
    text = "first part, second part; third part, and the end"
    groups = breath_groups(text, length_utterance=4, urgency_limit=30, markers=(";", ","))
    assert groups[0].text == "first part, second part; "
    assert groups[0].brk == ";"


def test_marker_specs():
    assert parse_markers(None) == DEFAULT_MARKERS
    assert parse_markers("._,,") == (".", "_", ",")
    assert parse_markers("\\n—") == ("\n", "—")
    for bad in ["", "x", ".a"]:
        with pytest.raises(ValueError):
            parse_markers(bad)


@pytest.mark.parametrize("budget, limit", [(0, 10), (-1, 10), (float("nan"), 10), (float("inf"), 3), (3, -1)])
def test_bad_budgets_are_refused(budget, limit):
    with pytest.raises(ValueError):
        breath_groups("some text", budget, limit)


def test_empty_and_wordless_texts():
    assert breath_groups("") == []
    for text in ["   ", "\n\t", "_ _ _", "..."]:
        groups = breath_groups(text)
        assert_tiles(text, groups)
        assert len(groups) == 1 and groups[0].syllables == 0


def test_next_group_from_an_offset_matches_the_whole_parse():
    text = PAPER_EXAMPLE * 5
    whole = breath_groups(text, 6, 12)
    index = TextIndex(text)
    for g in whole:
        assert index.next_group(g.start, 6, 12, "paper") == g
    with pytest.raises(ValueError, match="not a group boundary"):
        index.next_group(2, 6, 12)
    with pytest.raises(ValueError, match="outside"):
        index.next_group(len(text), 6, 12)


def test_groups_of_read_prose_have_the_budget_on_average():
    from pathlib import Path

    text = (Path(__file__).parent / "data" / "prose.txt").read_text()
    groups = breath_groups(text, 14, 28)
    mean = sum(g.syllables for g in groups) / len(groups)
    assert 10 <= mean <= 18
    assert_tiles(text, groups)


# Adversarial text: words, markers, white space of every kind, scripts of every direction.
_pieces = st.sampled_from(
    ["word", "Dr.", "3.14", "e.g.", "end.", "_", "__", ".", "...", " ", "  ", "\t", "\n", "\r\n",
     "\u00a0", "\u2028", "é", "naïve", "日本語の文", "😀", "👩‍👩‍👧", "שלום", "مرحبا", "1999", "$42.50",
     "I'm", "—", ",", ";", "?!", "x" * 1000, "\u200b", "\x00", "A.", "e\u0301",
     "今天天气很好。", "、", "，", "！", "？", "「東京」", "안녕하세요", "コーヒー", "文.", "👍🏽", "1️⃣", "❤️", "©"]
)
adversarial = st.lists(_pieces, max_size=60).map("".join)
anything = st.text(max_size=300)


@settings(max_examples=300, deadline=None)
@given(text=st.one_of(adversarial, anything), budget=st.floats(0.5, 40), limit=st.floats(0, 80),
       markers=st.sampled_from([".", "._", "._,;:?!", "\\n._—", "_"]))
def test_groups_tile_any_text_and_never_split_a_word(text, budget, limit, markers):
    groups = breath_groups(text, budget, limit, parse_markers(markers))
    assert_tiles(text, groups)
    assert_no_word_split(text, groups)
    for g in groups:
        assert_spoken_keeps_what_is_said(g.text, g.spoken)
        assert not re.search("[😀👩👧👍]", g.spoken)
        assert g.brk in (*parse_markers(markers), "word", "end")
    if groups:
        assert groups[-1].brk == "end" or groups[-1].end == len(text)


@settings(max_examples=100, deadline=None)
@given(words=st.lists(st.from_regex(r"[a-z]{1,8}[._]?", fullmatch=True), min_size=1, max_size=80),
       budget=st.integers(1, 20))
def test_a_group_reaches_its_budget_unless_it_is_the_last(words, budget):
    text = " ".join(words)
    groups = breath_groups(text, budget, 2 * budget)
    words_spoken = [w for g in groups for w in g.text.split()]
    assert words_spoken == text.split(), "no word is lost or doubled"
    for g in groups:
        if g.brk == "word":
            assert g.syllables >= budget


def test_cjk_punctuation_breaks_like_its_ascii_counterpart():
    text = "今天天气很好。我们去公园散步吧！然后回家吃饭、看电视、睡觉。"
    groups = breath_groups(text, length_utterance=6, urgency_limit=12, markers=(".", "!"))
    assert_tiles(text, groups)
    assert texts(groups)[:2] == ["今天天气很好。", "我们去公园散步吧！"]
    assert [g.brk for g in groups[:2]] == [".", "!"]
    commas = breath_groups("回家吃饭、看电视，睡觉", length_utterance=3, urgency_limit=6, markers=(",",))
    assert texts(commas) == ["回家吃饭、", "看电视，", "睡觉"]
    assert [g.brk for g in commas] == [",", ",", "end"]
    assert parse_markers("。、！") == (".", ",", "!")
    assert list(TextIndex('He said "stop。」 Then').marker_words["."]) == [2]


def test_cjk_text_without_spaces_is_split_by_the_budget():
    """Each ideograph, kana or Hangul syllable is a word of about one syllable."""
    text = "我们今天去公园散步然后回家吃饭" * 30  # 450 syllables, no space, no marker
    groups = breath_groups(text, length_utterance=14)
    assert_tiles(text, groups)
    assert len(groups) == 33 and max(g.syllables for g in groups) == 14
    assert [g.syllables for g in breath_groups("コーヒーを飲みます", 100)] == [9]
    assert [g.text for g in breath_groups("안녕하세요 여러분", 3, 0)] == ["안녕하", "세요 여", "러분"]


def test_an_ascii_period_after_an_ideograph_is_no_initial():
    assert list(TextIndex("日本語. 次").marker_words["."]) == [2]
    assert list(TextIndex("J. Doe").marker_words["."]) == []


def test_emoji_are_not_spoken_and_the_text_still_tiles():
    text = "Hello 😀 there 👩‍👩‍👧! Thumbs 👍🏽 up 1️⃣ ❤️ ☀ ⭐. © 25° → ok"
    groups = breath_groups(text, length_utterance=100)
    assert_tiles(text, groups)
    assert groups[0].spoken == "Hello there ! Thumbs up 1 . © 25° → ok"
    assert spoken_text("😀 😀") == ""
    assert [g.syllables for g in breath_groups("😀 👍🏽", 5)] == [0]
