"""Benchmark: how well Breather's word ends (interrupt(\\word), interrupt(\\now)) are estimated.

Breather estimates where each word of a breath group ends by syllable share
(BreathPlanner.wordEnds in sc/Breather/classes/planner/BreathPlanner.sc, mirrored here): the
group's speech, from its first to its last voiced sample, is shared out over its words by
their vowel groups (a digit counts one). This renders clauses of the test prose with the
sidecar's own engine (espeak-ng through pyttsx3, at the default rate) and takes espeak-ng's
word events (the audio position where each word begins) as the truth: a word ends where the
next begins (the pause after it included), the last where the speech ends. Prints the error
of the estimate, in ms and as a share of the group. No audio server is needed.
Run: .venv/bin/python tests/bench_word_ends.py [CLAUSES]
"""

from __future__ import annotations

import ctypes
import re
import statistics
import sys
import tempfile
import threading
from pathlib import Path
from typing import Any

from breather.protocol import DEFAULT_RATE
from breather.sidecar import measure, tts

ROOT = Path(__file__).parent.parent


class WordTimedEngine(tts.Pyttsx3Engine):
    """The sidecar's engine, keeping espeak-ng's word events (text position, audio ms)."""

    def __init__(self) -> None:
        self.words: list[tuple[int, int]] = []
        super().__init__()

    def _collect(self, wav: Any, count: int, events: Any) -> int:
        if count > 0:
            self._chunks.append(ctypes.string_at(wav, count * 2))
        i = 0
        while events[i].type != self._espeak.EVENT_LIST_TERMINATED:
            if events[i].type == self._espeak.EVENT_WORD:
                self.words.append((events[i].text_position - 1, events[i].audio_position))
            if events[i].type == self._espeak.EVENT_MSG_TERMINATED:
                self._done.set()
            i += 1
        return 0


def tokens(text: str) -> list[tuple[int, int, int]]:
    """(start, end, weight) of each word, as BreathPlanner.wordEnds weighs it."""
    found = []
    for m in re.finditer(r"\S+", text):
        weight, in_vowel = 0, False
        for c in m.group():
            if c.isdigit():
                weight, in_vowel = weight + 1, False
                continue
            vowel = c in "aeiouyAEIOUY" or ord(c) > 127
            if vowel and not in_vowel:
                weight += 1
            in_vowel = vowel
        found.append((m.start(), m.end(), max(1, weight)))
    return found


def clauses(limit: int) -> list[str]:
    prose = (ROOT / "tests" / "python" / "data" / "prose.txt").read_text()
    found = [c.strip() for c in re.split(r"(?<=[,.;:!?])\s+", " ".join(prose.split()))]
    return [c for c in found if 5 <= len(c.split()) <= 22 and c.isascii()][:limit]


def main() -> None:
    limit = int(sys.argv[1]) if len(sys.argv) > 1 else 40
    engine = WordTimedEngine()
    errors: list[float] = []
    shares: list[float] = []
    within_word: list[bool] = []
    with tempfile.TemporaryDirectory() as work:
        for n, text in enumerate(clauses(limit)):
            engine.words = []
            path = str(Path(work) / f"{n}.wav")
            engine.render(text, path, DEFAULT_RATE, 1.0, "")
            m = measure.measure(path)
            words = tokens(text)
            starts: dict[int, float] = {}
            for position, ms in engine.words:
                for i, (start, end, _) in enumerate(words):
                    if start <= position < end and i not in starts:
                        starts[i] = ms / 1000
            if len(starts) != len(words):
                continue  # espeak-ng split or joined words here: no truth to compare with
            length = m.speech_end - m.speech_start
            total = sum(w for _, _, w in words)
            cumulative = 0
            for i, (_, _, weight) in enumerate(words):
                cumulative += weight
                estimate = m.speech_start + length * cumulative / total
                truth = starts[i + 1] if i + 1 < len(words) else m.speech_end
                errors.append(estimate - truth)
                shares.append(abs(estimate - truth) / length)
                # Within the word: the estimate falls after the word's start and before the next word's end.
                after = starts[i + 2] if i + 2 < len(words) else m.speech_end
                within_word.append(starts[i] <= estimate <= after if i + 1 < len(words) else True)
    absolute = sorted(abs(e) for e in errors)
    print(f"word ends: {len(errors)} words in {limit} clauses, syllable share against espeak-ng's word events")
    print(f"  error: median {statistics.median(absolute) * 1000:.0f} ms, 90th percentile "
          f"{absolute[int(0.9 * len(absolute))] * 1000:.0f} ms, max {absolute[-1] * 1000:.0f} ms; "
          f"mean signed {statistics.mean(errors) * 1000:+.0f} ms")
    print(f"  as a share of the group's speech: median {statistics.median(shares) * 100:.1f}%")
    print(f"  estimates falling within the word or the next one: {sum(within_word) / len(within_word) * 100:.0f}%")


if __name__ == "__main__":
    threading.current_thread().name = "bench"
    main()
