"""Benchmark: breath-group parsing is linear in the length of the text.

Parses 1 MB and 4 MB of prose (the test fixture repeated, with its numbers and
abbreviations) and prints the best of three runs for each and their ratio. A linear parser gives a
ratio near 4; the goal is 1 MB in under 1 s and a ratio under 4.5. Then the whole command as a user
runs it, `breather parse FILE` of 1 MB (Python's start and the syllable dictionary's load included),
and a million characters of Chinese without spaces, where every character is a word. All with the
default budget, style and urgency rule.
Run: .venv/bin/python tests/bench_parse.py

Measured 2026-12-18, before issue 23's changes (0c9079f) and after: 1 MB 0.83-0.86 s -> 0.55 s,
4 MB 3.40 s -> 2.21 s (ratio 4.05), the whole command on 1 MB 1.34 s -> 0.91 s, a million
characters of Chinese 3.84 s -> 2.09 s; the same groups, byte for byte, on 108 cases (texts,
styles, markers, languages).
"""

import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from breather.sidecar import syllables
from breather.sidecar.groups import breath_groups

CHINESE = "我们今天去公园散步，然后回家吃饭。天气很好，风也不大。"

PROSE = (Path(__file__).parent / "python" / "data" / "prose.txt").read_text()


def text_of(size: int, prose: str = PROSE) -> str:
    # Numbered paragraphs, so that the words are not all the same few hundred.
    parts, total, n = [], 0, 0
    while total < size:
        piece = f"Chapter {n}. {prose}\n\n"
        parts.append(piece)
        total += len(piece)
        n += 1
    return "".join(parts)[:size]


def seconds(text: str, repeats: int = 3) -> tuple[float, int]:
    """The best of a few runs, each counting its words afresh (no warm syllable cache)."""
    best, count = float("inf"), 0
    for _ in range(repeats):
        syllables.count_word.cache_clear()
        start = time.perf_counter()
        count = len(breath_groups(text))
        best = min(best, time.perf_counter() - start)
    return best, count


def main() -> None:
    syllables.count_text(PROSE)  # load the dictionary outside the timing
    one, four = text_of(1_000_000), text_of(4_000_000)
    t1, g1 = seconds(one)
    t4, g4 = seconds(four)
    print(f"1 MB: {t1:.3f} s ({g1} groups)")
    print(f"4 MB: {t4:.3f} s ({g4} groups)")
    print(f"ratio 4 MB / 1 MB: {t4 / t1:.2f}  (linear = 4.0; goal < 4.5, and 1 MB < 1 s)")
    with tempfile.NamedTemporaryFile("w", suffix=".txt", encoding="utf-8") as file:
        file.write(one)
        file.flush()
        command = [str(Path(sys.executable).parent / "breather"), "parse", file.name]
        walls = []
        for _ in range(3):
            start = time.perf_counter()
            subprocess.run(command, check=True, stdout=subprocess.DEVNULL)
            walls.append(time.perf_counter() - start)
    print(f"breather parse of 1 MB, the whole command: {statistics.median(walls):.3f} s (median of 3)")
    tc, gc = seconds(text_of(1_000_000, CHINESE * 40))
    print(f"1 M characters of Chinese (each a word): {tc:.3f} s ({gc} groups)")


if __name__ == "__main__":
    main()
