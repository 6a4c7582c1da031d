"""The placement styles other than the paper's: reading and spontaneous.

``reading`` must put nine breaths in ten at punctuation on prose (the share is measured and
printed), never run past its ceiling of twice the budget except for one long word, keep
``_`` as a forced pause and the configured markers as boundaries, and use each language's
clause words; ``spontaneous`` speaks longer groups and breaks a documented share of them off
the boundaries, the same way every time. Every style tiles every text. Unknown styles are
refused by the library, the command line and the service.
"""

from __future__ import annotations

import statistics
import subprocess
from pathlib import Path

import pytest
from commands import BREATHER
from hypothesis import given, settings
from hypothesis import strategies as st
from oscclient import OscClient, expect, group_reply

from breather.protocol import DEFAULT_LENGTH_UTTERANCE, DEFAULT_STYLE, STYLES, ErrorReply, TextOk
from breather.sidecar import groups
from breather.sidecar.groups import CEILING_FACTOR, SPONTANEOUS_BUDGET_FACTOR, BreathGroup, TextIndex, breath_groups

ROOT = Path(__file__).parents[2]
PROSE = (ROOT / "tests" / "python" / "data" / "prose.txt").read_text(encoding="utf-8")
PASSAGE = (ROOT / "examples" / "passage.txt").read_text(encoding="utf-8")
AWAY_FROM_PUNCTUATION = {"word", "clause", "end"}


def share_at_punctuation(text: str, found: list[BreathGroup]) -> float:
    """The share of breaths (every group but one that ends the text) at punctuation."""
    breaths = [g for g in found if g.end < len(text)]
    return sum(g.brk not in AWAY_FROM_PUNCTUATION for g in breaths) / len(breaths)


def assert_tiles(text: str, found: list[BreathGroup]) -> None:
    assert "".join(g.text for g in found) == text
    position = 0
    for g in found:
        assert g.start == position and g.end > g.start and text[g.start:g.end] == g.text
        position = g.end


def test_the_styles_are_defined_once_and_reading_is_the_default() -> None:
    assert STYLES == ("paper", "reading", "spontaneous") and DEFAULT_STYLE == "reading"
    assert breath_groups(PASSAGE) == breath_groups(PASSAGE, style="reading")


@pytest.mark.parametrize("name, text", [("prose.txt", PROSE), ("passage.txt", PASSAGE)])
def test_reading_breathes_at_punctuation(name: str, text: str) -> None:
    shares = {style: share_at_punctuation(text, breath_groups(text, style=style)) for style in STYLES}
    lengths = {style: [g.syllables for g in breath_groups(text, style=style)] for style in STYLES}
    for style in STYLES:
        print(f"{name} {style}: {shares[style]:.0%} of breaths at punctuation, groups of "
              f"{statistics.mean(lengths[style]):.1f} ± {statistics.pstdev(lengths[style]):.1f} syllables")
    assert shares["reading"] >= 0.9
    assert shares["reading"] > shares["paper"]
    assert statistics.mean(lengths["spontaneous"]) > statistics.mean(lengths["reading"])


@pytest.mark.parametrize("budget", [4.0, 8.0, DEFAULT_LENGTH_UTTERANCE, 20.0])
@pytest.mark.parametrize("style", ["reading", "spontaneous"])
def test_no_group_runs_past_the_ceiling(style: str, budget: float) -> None:
    scale = SPONTANEOUS_BUDGET_FACTOR if style == "spontaneous" else 1.0
    text = PROSE + " " + "word " * 200 + "Supercalifragilisticexpialidocious " * 3
    index = TextIndex(text)
    for g in breath_groups(text, budget, style=style):
        first, stop = index.word_at(g.start), index.word_at(g.end)
        assert g.syllables <= CEILING_FACTOR * scale * budget or stop - first == 1, g


def test_one_long_word_stays_whole() -> None:
    found = breath_groups("Supercalifragilisticexpialidocious is long.", 2.0)
    assert found[0].text == "Supercalifragilisticexpialidocious " and found[0].syllables > 4


def test_an_underscore_forces_a_pause_and_a_better_break_may_come_before_it() -> None:
    found = breath_groups("I was wondering_ whether you could help me with this today.", 14.0)
    assert found[0].text == "I was wondering_ " and found[0].brk == "_"
    text = "The sea was grey. Outside the wind was pushing hard_ against the glass of the room."
    found = breath_groups(text, 8.0)
    assert [g.brk for g in found][:2] == [".", "_"]


def test_without_underscore_among_the_markers_it_forces_nothing() -> None:
    text = "I was wondering_ whether you could help me with this today."
    assert breath_groups(text, 14.0, markers=(".",))[0].text != "I was wondering_ "


def test_a_configured_marker_counts_as_a_boundary() -> None:
    text = ("one two three four five six seven eight nine ten eleven twelve thirteen fourteen\nfifteen sixteen "
            "seventeen eighteen nineteen twenty twenty-one twenty-two twenty-three twenty-four twenty-five")
    plain = breath_groups(text, 12.0)
    lines = breath_groups(text, 12.0, markers=groups.parse_markers("\\n."))
    assert plain[0].brk == "word"
    assert lines[0].text.endswith("fourteen\n") and lines[0].brk == "\n"


def test_paragraph_ends_and_sentence_ends_are_the_strongest() -> None:
    text = "Once upon a time there lived a king.\n\nHe had three daughters, and every one of them sang."
    found = breath_groups(text, 14.0)
    assert found[0].text == "Once upon a time there lived a king.\n\n" and found[0].brk == "\n"


CLAUSE_SAMPLES = {
    # Long stretches without punctuation: the break falls before a clause word of the language.
    "en": ("the old man walked slowly down the long road towards the village and the children ran "
           "ahead of him laughing loudly in the bright warm morning sun", "and"),
    "de": ("der alte Mann ging langsam die lange Straße hinunter zum kleinen Dorf und die Kinder liefen "
           "lachend vor ihm her in der hellen warmen Morgensonne", "und"),
    "fr": ("le vieil homme marchait lentement sur la longue route du petit village et les enfants couraient "
           "devant lui en riant sous le soleil chaud du matin", "et"),
    "es": ("el viejo caminaba despacio por el largo camino del pequeño pueblo mientras los niños corrían "
           "delante de él riendo bajo el cálido sol de la mañana", "mientras"),
}


@pytest.mark.parametrize("lang", sorted(CLAUSE_SAMPLES))
def test_each_language_breaks_before_its_clause_words(lang: str) -> None:
    text, word = CLAUSE_SAMPLES[lang]
    found = breath_groups(text, 14.0, lang=lang)
    assert found[0].brk == "clause", found
    breaths = [g for g in found if g.brk != "end"]
    assert all(g.brk == "clause" for g in breaths), found
    assert any(text[g.end:].split()[0] == word for g in breaths), found
    assert word in groups.CLAUSE_WORDS[lang]


def test_a_language_without_a_list_falls_back_to_punctuation() -> None:
    text = CLAUSE_SAMPLES["en"][0]
    assert {g.brk for g in breath_groups(text, 14.0, lang="it")} <= {"word", "end"}


def test_spontaneous_breaks_a_share_off_the_boundaries_the_same_way_every_time() -> None:
    text = (PROSE + "\n\n") * 4
    found = breath_groups(text, style="spontaneous")
    assert found == breath_groups(text, style="spontaneous")
    off = share_at_punctuation(text, found)
    reading = share_at_punctuation(text, breath_groups(text, style="reading"))
    print(f"spontaneous: {off:.0%} of breaths at punctuation; reading: {reading:.0%}")
    assert reading - 0.35 < off < reading - 0.05


PIECES = [*"ab cd,.;:!?_—\n\"')(", "und ", "and ", "et ", "y ", "文", "。", "Dr. ", "\n\n"]
TEXTS = st.lists(st.sampled_from(PIECES), max_size=120).map("".join)


@settings(max_examples=150, deadline=None)
@given(text=TEXTS, budget=st.floats(min_value=0.5, max_value=40), style=st.sampled_from(STYLES),
       lang=st.sampled_from(["en", "de", "fr", "es", "it"]))
def test_every_style_tiles_every_text(text: str, budget: float, style: str, lang: str) -> None:
    found = breath_groups(text, budget, style=style, lang=lang)
    assert_tiles(text, found)
    if text:
        assert found
    index = TextIndex(text, lang=lang)
    for g in found:  # every group can be asked for on its own, as the service does
        assert index.next_group(g.start, budget, 2 * budget, style) == g


@pytest.mark.parametrize("between, expected", [(" - ", "-"), (" – ", "—"), (" — ", "—"), ("... ", "."),
                                               ("… ", "…"), (". ", ".")])
def test_a_dash_breaks_apart_from_words_and_an_ellipsis_ends_a_sentence(between: str, expected: str) -> None:
    """As python/PROTOCOL.md says of `break`; the planner pauses after the sentence marks."""
    text = f"He waited and waited{between}then he left the house."
    first = breath_groups(text, 5.0, 10.0, style="reading")[0]
    assert first.text == f"He waited and waited{between}" and first.brk == expected, first
    assert (first.brk in groups.SENTENCE_MARKS) == ("." in between or "…" in between)


def test_a_dash_inside_a_word_is_no_break() -> None:
    for text in ("He was a well-known writer who lived alone.", "He waited and waited—then he left the house."):
        for style in STYLES:
            found = breath_groups(text, 3.0, 6.0, ("-", "–", "—", ".", "_"), style=style)
            assert not [g for g in found if g.text.rstrip()[-1] in "-—"], (style, found)


def test_unknown_styles_are_refused() -> None:
    with pytest.raises(ValueError, match="paper, reading, spontaneous"):
        breath_groups("Some text.", style="poetry")
    with pytest.raises(ValueError, match="paper, reading, spontaneous"):
        TextIndex("Some text.").next_group(0, 14.0, 28.0, "poetry")


@pytest.mark.parametrize("command", [["parse", "-"], ["render", "x.txt", "--out", "out"]])
def test_the_command_line_refuses_an_unknown_style(command: list[str]) -> None:
    result = subprocess.run([BREATHER, *command, "--style", "poetry"], input=b"Hi.", capture_output=True, timeout=60)
    assert result.returncode == 2 and result.stdout == b""
    lines = result.stderr.decode().splitlines()
    assert len(lines) == 1 and "poetry" in lines[0] and "paper, reading, spontaneous" in lines[0], lines


def test_parse_takes_a_style() -> None:
    result = subprocess.run([BREATHER, "parse", "--style", "spontaneous", "-"], input=PASSAGE.encode(),
                            capture_output=True, timeout=60)
    assert result.returncode == 0
    assert len(result.stdout.decode().splitlines()) == len(breath_groups(PASSAGE, style="spontaneous"))


@pytest.mark.tts
def test_the_service_places_groups_in_the_style_asked_for(sidecar_factory) -> None:
    car = sidecar_factory()
    client = OscClient(car.port)
    try:
        data = PASSAGE.encode()
        expect(TextOk, client.load_text("p", data))
        for style in ("", *STYLES):
            expected = breath_groups(PASSAGE, 14.0, 28.0, style=style or DEFAULT_STYLE)
            offset, got = 0, []
            while offset < len(data):
                reply = group_reply(client.group("p", offset, 14.0, 28.0, style=style))
                got.append((reply.start, reply.end, reply.break_))
                offset = reply.end
            assert got == [(g.start, g.end, g.brk) for g in expected], style  # ASCII: bytes are characters
        error = expect(ErrorReply, client.group("p", 0, style="poetry"))
        assert error.code == "bad-request" and "paper, reading, spontaneous" in error.message
    finally:
        client.close()
