"""Syllable counts: the CMU dictionary first, normalized tokens, and the estimate."""

import json
import random
import re
import subprocess
import sys
from pathlib import Path

import pytest

from breather.sidecar import cmu, normalize, syllables

PROSE = Path(__file__).parent / "data" / "prose.txt"


@pytest.mark.parametrize(
    "token, expected",
    [
        ("every", 3), ("idea", 3), ("rhythm", 2), ("hello", 2), ("the", 1),
        ("1999", 5),  # nineteen ninety-nine
        ("Dr.", 2),  # doctor
        ("I'm", 1), ("I’m", 1), ("don't", 1),
        ("3.14", 4),  # three point one four
        ("$42.50", 8),  # forty-two dollars, fifty cents
        ("42", 3), ("1,000,000", 3), ("2024", 5), ("2005", 5),
        ("4th", 1), ("21st", 3), ("1990s", 4),
        ("p.m.", 2), ("e.g.,", 4), ("50%", 4),
        ("HTML", 4), ("MP3", 3),
        ("well-known", 2), ("mother-in-law", 4),
        ("hello,", 2), ('"Yes!"', 1), ("(maybe)", 2),
        ("James's", 2), ("dogs'", 1),
        ("naïve", 2),
        ("—", 0), ("_", 0), ("...", 0), ("😀", 0),
        ("日本語", 3),
    ],
)
def test_counts_of_tokens(token, expected):
    assert syllables.count_word(token) == expected


def test_a_text_is_the_sum_of_its_tokens():
    assert syllables.count_text("Hello there, Dr. Smith.") == 2 + 1 + 2 + 1
    assert syllables.count_text("") == 0
    assert syllables.count_text(" \t\n ") == 0


def test_agrees_with_the_cmu_dictionary_on_ordinary_prose():
    """At least 98% of the prose's words get the dictionary's count (first pronunciation)."""
    words = re.findall(r"[A-Za-z]+(?:'[a-z]+)?", PROSE.read_text())
    assert len(words) > 600
    judged = [w for w in words if cmu.syllable_count(w.lower()) is not None]
    agree = sum(syllables.count_word(w) == cmu.syllable_count(w.lower()) for w in judged)
    assert len(judged) / len(words) > 0.97, "the fixture is ordinary prose: nearly all of it is in the dictionary"
    assert agree / len(judged) >= 0.98


def test_the_estimate_alone_agrees_with_the_dictionary_on_most_words():
    """The fallback, as if the dictionary lacked every word: 5,000 random CMU entries.

    pyphen's hyphenation points alone agree about 61% of the time; the estimate reaches
    about 92% (mostly proper names are missed). The bar is set just below that.
    """
    counts = cmu.syllable_counts()
    words = sorted(w for w in counts if re.fullmatch(r"[a-z]+", w))
    sample = random.Random(1).sample(words, 5000)
    agree = sum(syllables.estimate(w) == counts[w] for w in sample)
    assert agree / len(sample) >= 0.90


@pytest.mark.parametrize("word, expected", [("tremendous", 3), ("stagehand", 2), ("walked", 1),
                                             ("table", 2), ("makes", 1), ("induces", 3), ("mcfate", 2),
                                             ("happier", 3), ("zxqv", 1)])
def test_estimate_rules(word, expected):
    assert syllables.estimate(word) == expected


@pytest.mark.parametrize("lang, word, expected", [("de", "Wasser", 2), ("de", "Schmetterling", 3),
                                                  ("fr", "bonjour", 2), ("es", "biblioteca", 4),
                                                  ("it", "ciao", 1)])
def test_other_languages_use_their_hyphenation_dictionary(lang, word, expected):
    assert syllables.count_word(word, lang) == expected


def test_an_unknown_language_is_refused():
    with pytest.raises(ValueError, match="no hyphenation dictionary"):
        syllables.check_language("xx_YY")


def test_numbers_are_read_as_spoken():
    assert normalize.spoken_words("1999") == ["nineteen", "ninety", "nine"]
    assert normalize.spoken_words("3.14") == ["three", "point", "one", "four"]
    assert normalize.spoken_words("Dr.") == ["doctor"]
    assert normalize.spoken_words("dr") != ["doctor"], "without its period it is no abbreviation"
    assert normalize.spoken_words("12345678901234567890")[:2] == ["one", "two"]


def test_normalize_uses_the_dictionary_without_importing_syllables():
    """normalize and syllables share the CMU lookup in cmu.py; neither imports the other."""
    code = ("import sys; from breather.sidecar import normalize; normalize.spoken_words('HTML'); "
            "print('breather.sidecar.syllables' in sys.modules)")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "False"


def test_the_dictionarys_counts_are_cached_and_a_bad_cache_is_counted_again(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    path = cmu.cache_file()
    assert tmp_path in path.parents
    counted = cmu._load()
    assert json.loads(path.read_text()) == counted == cmu._count_dictionary()
    assert counted["breathing"] == 2
    path.write_text('{"breathing": 9')  # cut short, as a full disk could leave it
    assert cmu._load() == counted
    assert json.loads(path.read_text()) == counted  # and written again
    assert [p.name for p in path.parent.iterdir()] == [path.name]  # no temporary files left


def test_an_unwritable_cache_folder_only_means_counting_again(tmp_path, monkeypatch):
    blocked = tmp_path / "file"
    blocked.write_text("")  # a file where the folder would be: no folder can be made in it
    monkeypatch.setenv("XDG_CACHE_HOME", str(blocked))
    assert cmu._load()["breathing"] == 2
