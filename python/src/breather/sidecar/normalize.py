"""English tokens as the words a speaker says, for counting syllables.

A token is a white-space-delimited piece of text such as ``"Dr."``, ``"1999,"``,
``"$42.50"``, ``"I'm"`` or ``"COVID-19"``. ``spoken_words`` turns it into lower-case words
(``["doctor"]``, ``["nineteen", "ninety", "nine"]``...) that a dictionary can look up.
Numbers are read with num2words: four-digit numbers from 1100 to 2099 as years (except
2000 to 2009), decimals digit by digit after "point", ordinals ("4th") and decades
("1990s") as spoken. All-capital tokens that the dictionary does not list are spelled out.
"""

from __future__ import annotations

import re
from typing import Any

from breather.sidecar import cmu


def num2words(number: int | float, **options: Any) -> str:
    """num2words' reading of a number, its library imported at the first number: a render's own
    process, and its sidecar while sclang compiles, hold none of it (3.5 MiB, 35 ms)."""
    from num2words import num2words as read

    return str(read(number, **options))

# Expanded only when written with a period ("Dr." but not "dr"); words that are also
# ordinary English words ("no", "sun", "mar") are left out: "No." ends sentences.
ABBREVIATIONS: dict[str, str] = {
    "dr": "doctor", "mr": "mister", "mrs": "missus", "ms": "miz", "st": "saint",
    "jr": "junior", "sr": "senior", "prof": "professor", "sgt": "sergeant", "capt": "captain",
    "lt": "lieutenant", "mt": "mount", "vs": "versus", "etc": "et cetera",
    "approx": "approximately", "dept": "department", "inc": "incorporated", "ltd": "limited",
    "corp": "corporation", "e.g": "for example", "i.e": "that is", "a.m": "a m",
    "p.m": "p m", "u.s": "u s", "u.k": "u k", "jan": "january", "feb": "february",
    "apr": "april", "aug": "august", "sept": "september", "oct": "october",
    "nov": "november", "tue": "tuesday", "thu": "thursday", "fri": "friday",
}

# Abbreviations whose period ends no sentence unless the text ends there: titles and
# Latin abbreviations always precede more words. Others ("etc.", "p.m.") may end one.
NON_FINAL_ABBREVIATIONS = frozenset(
    {"dr", "mr", "mrs", "ms", "st", "jr", "sr", "prof", "sgt", "capt", "lt", "mt", "vs",
     "e.g", "i.e", "approx", "dept"}
)

_CURRENCY = {"$": "USD", "€": "EUR", "£": "GBP"}
_SYMBOLS = {"%": "percent", "&": "and", "+": "plus", "=": "equals", "@": "at", "#": "number"}
_LETTER_NAMES = {"w": ["double", "u"]}
_NUMBER = re.compile(r"\d{1,3}(?:,\d{3})+(?:\.\d+)?|\d+(?:\.\d+)?|\.\d+")
_ORDINAL = re.compile(r"(\d+)(st|nd|rd|th)")
_DECADE = re.compile(r"(\d+)'?s")
_EDGE_PUNCT = "\"'“”‘’«»()[]{}<>.,;:!?¡¿…—–-_*/\\|~^`"
_SPLIT = re.compile(r"[-–—_/\\|~^*+=&]+")
_RUNS = re.compile(r"[^\W\d_]+(?:'[^\W\d_]+)*|\d+(?:[.,]\d+)*|[$€£%&+=@#]")


def _words(text: str) -> list[str]:
    return re.findall(r"[^\W\d_]+(?:'[^\W\d_]+)*", text.lower())


def number_words(digits: str) -> list[str]:
    """Words for a number written with digits, commas and at most one decimal point."""
    plain = digits.replace(",", "")
    if "." in plain:
        whole, _, frac = plain.partition(".")
        head = number_words(whole) if whole else []
        return head + ["point"] + [w for d in frac for w in _words(num2words(int(d)))]
    value = int(plain)
    if len(plain) == 4 and "," not in digits and 1100 <= value <= 2099 and not 2000 <= value <= 2009:
        return _words(num2words(value, to="year"))
    if len(plain) > 15:  # past num2words' comfort: read digit by digit
        return [w for d in plain for w in _words(num2words(int(d)))]
    return _words(num2words(value))


def has_abbreviation_period(token: str) -> bool:
    """True when the token's letters are followed by a period: "Dr.", "(e.g.,"."""
    return token.rstrip("\"'“”‘’»)]},;:!?").endswith(".")


def abbreviation_of(token: str) -> str | None:
    """The lower-case abbreviation a token ends with a period for, or None."""
    core = token.replace("’", "'").strip(_EDGE_PUNCT).lower()
    if core in ABBREVIATIONS and has_abbreviation_period(token):
        return core
    return None


def spoken_words(token: str) -> list[str]:
    """The lower-case words a speaker says for one token; [] for pure punctuation."""
    token = token.replace("’", "'").replace("‘", "'")
    core = token.strip(_EDGE_PUNCT)
    if not core:
        return []
    lower = core.lower()
    if lower in ABBREVIATIONS and has_abbreviation_period(token):
        return ABBREVIATIONS[lower].split()
    if cmu.syllable_count(lower) is not None:
        return [lower]
    if core[0] in _CURRENCY and _NUMBER.fullmatch(core[1:]):
        return _words(num2words(float(core[1:].replace(",", "")), to="currency", currency=_CURRENCY[core[0]]))
    if _NUMBER.fullmatch(core):
        return number_words(core)
    if m := _ORDINAL.fullmatch(lower):
        return _words(num2words(int(m.group(1)), to="ordinal"))
    if m := _DECADE.fullmatch(lower):
        return number_words(m.group(1))
    if lower.endswith("'s") and len(lower) > 2:
        base = spoken_words(core[:-2])
        if base and re.search(r"(?:[sxz]|ch|sh|ce|ge)$", base[-1]):
            return base + ["iz"]
        return base
    if lower.endswith("s'") or lower.endswith("'"):
        return spoken_words(core[:-1])
    parts = [p for p in _SPLIT.split(core) if p]
    if len(parts) > 1:
        return [w for p in parts for w in spoken_words(p)]
    runs = _RUNS.findall(core)
    if len(runs) > 1 or (runs and runs[0] != core):
        return [w for r in runs for w in spoken_words(r)]
    if core in _SYMBOLS:
        return [_SYMBOLS[core]]
    if core.isalpha() and core.isupper() and (len(core) <= 3 or not re.search("[AEIOUY]", core)):
        return [name for ch in lower for name in _LETTER_NAMES.get(ch, [ch])]
    return [lower]
