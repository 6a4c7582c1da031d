"""Phonemes to mouth shapes: each IPA phoneme's viseme, and each viseme's jaw opening.

A viseme is one of ``protocol.VISEMES`` (Oculus/Meta's 15, by index). ``visemes_of(phoneme)``
reads a phoneme as both engines name it (espeak-ng's IPA phoneme events, Piper's espeak-ng IPA
code points): stress and length marks, tone letters and other modifiers are stripped, a known
unit is looked up whole (the affricates ``tʃ dʒ ts dz``), and anything else is read letter by
letter, each letter by its base letter (``ã`` is ``a``, so every language espeak-ng speaks gets
a shape from the letters it writes its IPA with). A phoneme of several shapes (a diphthong
``aɪ``, a triphthong ``aɪə``) gives them all in order: the mouth track splits the phone among
them, which is what the mouth does. A pause ("" or punctuation) is ``sil``; a letter no table
knows is ``DD`` (a neutral, half-closed consonant mouth), so nothing unknown ever shuts or
opens the mouth wide.

``JAW`` is the jaw's opening for each viseme, 0 (shut) to 1 (wide), for outputs that have a
jaw (``jawOpen``) and for the track's smooth ``jaw`` channel: open vowels open it most, the
lip closures not at all.
"""

from __future__ import annotations

import unicodedata
from functools import lru_cache

from breather.protocol import VISEMES

SIL, PP, FF, TH, DD, KK, CH, SS, NN, RR, AA, E, IH, OH, OU = range(len(VISEMES))
VOWELS = frozenset((AA, E, IH, OH, OU))
UNKNOWN = DD

# Per viseme, in VISEMES order.
JAW: dict[int, float] = {
    SIL: 0.0, PP: 0.0,  # at rest; lips pressed
    FF: 0.1, SS: 0.1,  # teeth nearly together
    TH: 0.15, CH: 0.15,  # tongue between or behind the teeth
    DD: 0.2, NN: 0.2, RR: 0.2, KK: 0.25,  # tongue-made consonants: jaw a little open
    AA: 0.75,  # "ah": the open vowel
    E: 0.5, OH: 0.5,  # mid vowels
    IH: 0.3,  # close front vowels: spread, not open
    OU: 0.25,  # close rounded: lips do the work
}

# Whole units, looked up before letters.
UNITS: dict[str, int] = {"tʃ": CH, "dʒ": CH, "tɕ": CH, "dʑ": CH, "tʂ": CH, "dʐ": CH, "ts": SS, "dz": SS,
                         "pf": FF, "ɚ": RR, "ɝ": RR}

_LETTERS: dict[int, str] = {
    PP: "pbmɓʙ",
    FF: "fvɱʋɸβⱱ",
    TH: "θðʘ",
    DD: "tdɾʈɖɗɽcɟʄǀǁǂǃ",  # the clicks too: tongue on the teeth or the ridge
    KK: "kgɡŋqɢxɣχhɦʔɠħʕʜʢɧɰʛʡ",
    CH: "ʃʒɕʑʂʐçʝ",
    SS: "sz",
    NN: "nlɲɳɫɬɮʎɭʟɴɺ",
    RR: "rɹɻʀʁ",
    AA: "aɑɐæɒʌɶ",
    E: "eɛəɜɘɞε",  # ε: a Greek epsilon written for ɛ
    IH: "iɪɨɯjᵻ",
    OH: "oɔɤɵøœ",
    OU: "uʊyʏʉwɥʍ",
}
LETTERS: dict[str, int] = {letter: viseme for viseme, letters in _LETTERS.items() for letter in letters}

STRESS_AND_LENGTH = "ˈˌːˑ↓↑‿"  # and downstep, upstep, linking: no sound of their own
PAUSES = "_ ,.;:!?-'\"()…"  # espeak-ng's pause is ""; Piper's pauses are punctuation


def _letters(phoneme: str) -> str:
    """The phoneme's letters: no stress, length, tone or other modifier marks; a letter no table
    holds (``ã``, not ``ç``) as its base letter."""
    letters = []
    for c in phoneme:
        if c not in LETTERS and c not in UNITS:
            c = unicodedata.normalize("NFD", c)[:1]
        if c in STRESS_AND_LENGTH or c.isdigit() or unicodedata.category(c[:1]) in ("Mn", "Lm", "Sk"):
            continue
        letters.append(c)
    return "".join(letters)


# A language has a few dozen phonemes, and every group asks again for the same ones.
@lru_cache(maxsize=4096)
def visemes_of(phoneme: str) -> tuple[int, ...]:
    """The shapes of a phoneme, in order, at least one (see the module's words)."""
    letters = _letters(phoneme)
    if not letters or all(c in PAUSES for c in letters):
        return (SIL,)
    shapes: list[int] = []
    i = 0
    while i < len(letters):
        unit = letters[i:i + 2]
        found: int | None
        if unit in UNITS:
            found, i = UNITS[unit], i + 2
        else:
            found = _letter(letters[i])
            i += 1
        if found is None:
            continue
        if not shapes or shapes[-1] != found:
            shapes.append(found)
    return tuple(shapes) or (SIL,)


def _letter(letter: str) -> int | None:
    if letter in PAUSES:
        return None
    if letter in UNITS:
        return UNITS[letter]
    if letter in LETTERS:
        return LETTERS[letter]
    base = unicodedata.normalize("NFKD", letter.lower())[:1]  # a letter with a stroke or hook: its base
    return LETTERS.get(base, UNKNOWN)


def viseme_of(phoneme: str) -> int:
    """The phoneme's first shape (a diphthong's first vowel): one viseme a phone, for listings."""
    return visemes_of(phoneme)[0]


def is_known(phoneme: str) -> bool:
    """Whether every letter of the phoneme is in a table (not read as UNKNOWN)."""
    letters = _letters(phoneme)
    i = 0
    while i < len(letters):
        if letters[i:i + 2] in UNITS:
            i += 2
            continue
        c = letters[i]
        if c not in PAUSES and c not in UNITS and c not in LETTERS:
            return False
        i += 1
    return True
