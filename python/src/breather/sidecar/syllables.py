"""Syllable counts for words and texts.

The breath-group parser budgets speech in syllables, so the count must be close to what a
speaker says. For English the CMU Pronouncing Dictionary is the reference: a word it lists
gets the number of vowel phonemes of its first pronunciation. Tokens the dictionary cannot
answer directly are first turned into the words a speaker would say (numbers, currency,
abbreviations, acronyms, compounds; see ``normalize``), and words it does not list at all
get an estimate: pyphen's hyphenation points split the word, and vowel-group rules count
the syllables of each piece. Other languages use pyphen's dictionary for the language and
the same estimate.

Chinese, Japanese and Korean are written without spaces between words, and each Han
ideograph, kana and Hangul syllable block (``SYLLABIC_CHARS``) is spoken as about one
syllable (a mora, for kana): each counts one, in any language, and the breath-group parser
treats each as a word of its own so that the budget can split such text. Characters that
are no letters (punctuation, emoji, symbols) count nothing.
"""

from __future__ import annotations

import re
from functools import lru_cache
from typing import TYPE_CHECKING

from breather.sidecar import cmu, normalize

if TYPE_CHECKING:
    import pyphen  # imported where it is used: see _hyphenator

# Vowel letters for the estimate: Latin vowels with their accented forms, plus y.
_VOWELS = "aeiouyàáâãäåæèéêëìíîïòóôõöøœùúûüýÿāăąēĕėęěīĭįıōŏőūŭůűų"
_VOWEL_RUN = re.compile(f"[{_VOWELS}]+")
# Characters spoken as about one syllable each (a regular-expression class): hiragana and
# katakana letters with the long-vowel and iteration marks (not the combining voicing marks
# or the middle dot, which are no morae), Han ideographs with 々 and 〇, Hangul syllables.
SYLLABIC_CHARS = (
    "\u3041-\u3096\u309d-\u309f\u30a1-\u30fa\u30fc-\u30ff\u31f0-\u31ff"
    "\u3005\u3007\u3400-\u4dbf\u4e00-\u9fff\uf900-\ufaff\U00020000-\U0003134f"
    "\uac00-\ud7a3"
)
_SYLLABIC_CHAR = re.compile(f"[{SYLLABIC_CHARS}]")
# Vowel pairs that English speakers split into two syllables ("i-de-a", "cre-ate").
_SPLIT_PAIRS = re.compile(
    r"(?<![gqst])(?:ia|io|iu|eo|ua|uo|ya|yo)"
    r"|(?<=[^aeiou])ea(?=[^dlnrstkvmcgpuhf]|$)"
    r"|(?<=[^aeiou])ie(?=(?:st|rs?)$)"  # "show-i-est", "hap-pi-er"
)


@lru_cache(maxsize=64)
def _hyphenator(lang: str) -> pyphen.Pyphen:
    # Imported at the first word to hyphenate or language other than English: a render's own
    # process, and its sidecar while sclang compiles, hold none of it (2.6 MiB, 20 ms).
    import pyphen

    return pyphen.Pyphen(lang=lang)


def _english_estimate(word: str, pieces: list[str]) -> int:
    count = 0
    for i, piece in enumerate(pieces):
        count += len(_VOWEL_RUN.findall(piece)) + len(_SPLIT_PAIRS.findall(piece))
        last = i == len(pieces) - 1
        if not last and re.search(f"[^{_VOWELS}]e$", piece) and len(_VOWEL_RUN.findall(piece)) > 1:
            count -= 1  # silent e inside a compound: "stage-hand", "peace-keeper"
    count -= _english_silent_endings(word)
    if word.startswith("mc"):
        count += 1  # "Mc" is a syllable of its own
    if re.search(r"isms?$", word):
        count += 1  # "-ism" is two syllables
    return count


def _english_silent_endings(word: str) -> int:
    """Vowel groups written but not spoken at the end of an English word."""
    if len(_VOWEL_RUN.findall(word)) < 2:
        return 0
    if word.endswith("e") and not word.endswith(("ee", "ie", "ye", "oe")):
        if word.endswith("le") and len(word) > 2 and word[-3] not in _VOWELS:
            return 0  # syllabic -le: "ta-ble"
        return 1  # silent e: "make", "stone"
    if word.endswith("es"):
        if re.search(r"(?:[sxzcg]|ch|sh|[^aeiouy]l)es$", word) or word.endswith(("ies", "ees")):
            return 0  # "in-du-ces", "jug-gles"
        return 1  # "makes", "stones"
    if word.endswith("ed") and not re.search(r"(?:[td]|ee|ie|[^aeiouy]l)ed$", word):
        return 1  # "walked", "jumped"
    return 0


def estimate(word: str, lang: str = "en") -> int:
    """Syllables of a word no dictionary lists: pyphen pieces, vowel groups in each."""
    word = word.lower()
    syllabic = len(_SYLLABIC_CHAR.findall(word))
    latin = "".join(ch for ch in _SYLLABIC_CHAR.sub("", word) if ch.isalpha())
    if not latin:
        return syllabic
    hyphenator = _hyphenator(_pyphen_lang(lang))
    if lang.lower().startswith("en"):
        # A diaeresis opens a syllable of its own: "na-ive", "co-operate".
        latin = re.sub(f"(?<=[{_VOWELS}])([äëïöüÿ])", r"-\1", latin)
        pieces = [p for part in latin.split("-") for p in hyphenator.inserted(part).split("-")]
        count = _english_estimate(latin.replace("-", ""), pieces)
    else:
        pieces = hyphenator.inserted(latin).split("-")
        count = sum(len(_VOWEL_RUN.findall(p)) for p in pieces)
    return syllabic + max(1, count)


def _pyphen_lang(lang: str) -> str:
    lang = lang.replace("-", "_")
    if lang.lower() in ("en", "en_us"):
        return "en_US"
    import pyphen

    if lang in pyphen.LANGUAGES:
        return lang
    fallback: str | None = pyphen.language_fallback(lang)
    if fallback is None:
        raise ValueError(f"no hyphenation dictionary for language {lang!r}")
    return fallback


def check_language(lang: str) -> str:
    """Return the pyphen dictionary used for a language, or raise ValueError."""
    return _pyphen_lang(lang)


@lru_cache(maxsize=200_000)
def count_word(token: str, lang: str = "en") -> int:
    """Syllables spoken for one white-space-delimited token (punctuation is ignored)."""
    if not lang.lower().startswith("en"):
        return estimate(token, lang)
    total = 0
    for word in normalize.spoken_words(token):
        known = cmu.syllable_count(word)
        total += known if known is not None else estimate(word, lang)
    return total


def count_text(text: str, lang: str = "en") -> int:
    """Syllables of a text: the sum over its white-space-delimited tokens."""
    return sum(count_word(token, lang) for token in text.split())
