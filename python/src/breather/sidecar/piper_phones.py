"""A Piper sentence's phones, from the frames its graph gave each phoneme id.

A Piper (VITS) voice computes how many frames of ``hop_length`` samples each phoneme id lasts
(``piper_engine`` makes the graph output them); the sentence's sound is exactly their sum times
the hop. Piper's ids are espeak-ng's IPA, one code point an id (``eɪ`` is ``e`` and ``ɪ``, a
stress mark or a length mark is an id of its own), framed by ``phonemes_to_ids``: BOS, PAD, then
each phoneme followed by PAD, then EOS. The phones are made from them so:

- a PAD (and a word space, the same kind of join) is no phone: its frames are split between the
  two tokens beside it, the left one taking the odd frame (the join belongs to both sounds; an
  even spread over the sentence would move every phone);
- BOS and EOS are the silence before and after: they become no phone (silence is the absence of
  phones), and so the first and last PADs give half to silence;
- a stress mark gives its frames to the phone after it; a length mark, a combining diacritic or a
  modifier letter (``ː``, ``̃``, ``ʰ``) joins the phone before it; ``t``/``d`` followed by
  ``ʃ``/``ʒ`` is one affricate phone (``tʃ``, ``dʒ``);
- punctuation is a phone of its own (a pause: the viseme table reads it as silence).

Frames are kept as integers until the end, so the phones tile the sentence exactly.
"""

from __future__ import annotations

import unicodedata
from collections.abc import Mapping, Sequence

from breather.sidecar.tts import Phones

PAD, BOS, EOS = "_", "^", "$"  # piper.const
JOINS = (PAD, " ")  # tokens whose frames go to their neighbours
STRESS = ("ˈ", "ˌ")
AFFRICATES = {("t", "ʃ"): "tʃ", ("d", "ʒ"): "dʒ"}


def _joins_before(symbol: str) -> bool:
    """A mark that lengthens or colours the phone before it."""
    return symbol in ("ː", "ˑ") or unicodedata.category(symbol[:1]) in ("Mn", "Lm") and symbol not in STRESS


def sentence_phones(phoneme_ids: Sequence[int], frames: Sequence[int], id_map: Mapping[str, Sequence[int]],
                    hop: int, sample_rate: int, offset: int = 0) -> Phones | None:
    """The phones of one sentence, in seconds from ``offset`` samples before it (the sound of the
    sentences before); None when the ids cannot be read as ``id_map``'s symbols."""
    if len(phoneme_ids) != len(frames):
        return None
    symbol_of: dict[int, str] = {}
    for symbol, ids in id_map.items():
        if len(ids) == 1:
            symbol_of.setdefault(int(ids[0]), symbol)
    tokens = [symbol_of.get(int(i)) for i in phoneme_ids]
    if any(t is None for t in tokens):
        return None
    # Each token's own frames, then the joins' frames handed to their neighbours.
    owned = [int(f) for f in frames]
    kept = [t not in JOINS for t in tokens]
    shares = [0] * len(tokens)
    for i in range(len(tokens)):
        if kept[i]:
            shares[i] += owned[i]
            continue
        # BOS and EOS are kept: a join always has a neighbour on some side.
        left = next((j for j in range(i - 1, -1, -1) if kept[j]), None)
        right = next((j for j in range(i + 1, len(tokens)) if kept[j]), None)
        if left is not None and right is not None:
            shares[left] += owned[i] - owned[i] // 2
            shares[right] += owned[i] // 2
        elif left is not None or right is not None:
            shares[left if left is not None else right] += owned[i]  # type: ignore[index]
    # Frame spans of the kept tokens, with marks merged into their phones.
    spans: list[list] = []  # [symbol, start frame, end frame]: contiguous phones, gaps where silence is
    position = 0
    carried = 0  # a stress mark's frames, for the phone after it
    for i, token in enumerate(tokens):
        start = position
        position += shares[i]
        if not kept[i] or token is None:
            continue
        if token in (BOS, EOS):
            carried = 0
            continue
        if token in STRESS:
            carried += shares[i]
            continue
        if _joins_before(token) and spans and spans[-1][2] == start:
            spans[-1][0] += token
            spans[-1][2] = position
            continue
        if spans and spans[-1][2] == start and (spans[-1][0], token) in AFFRICATES:
            spans[-1][0] = AFFRICATES[(spans[-1][0], token)]
            spans[-1][2] = position
            carried = 0
            continue
        spans.append([token, start - carried, position])
        carried = 0
    return [((offset + s * hop) / sample_rate, (offset + e * hop) / sample_rate, str(name))
            for name, s, e in spans if e > s]
