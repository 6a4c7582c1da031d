"""Benchmark: how much a take's breathing looks like a person reading aloud.

Renders (offline, ``breather render``) texts of four genres — narrative (the demo passage),
news, dialogue and a long-sentence classic (tests/python/data/genres/) — once for each style
in breather.protocol.STYLES, and
prints, per style and genre, the five figures of the take's NAME-stats.json beside the
targets from the literature that issue 8 sets for reading:

- at least 90 % of breaths at punctuation (news reading: 90 %, Pajupuu & Kerge 2006);
- a breath cycle of 3.0-4.8 s on average with an SD of at least 1.0 s (3.84 +- 2.05 s,
  Winkworth et al. 1995; 3.06 s in Korean read speech);
- 5-20 % of the time breathing in (about 10 % in speech breathing);
- r(inspiration, next speech) of at least 0.4 (inspiration lengthens with the coming
  utterance, Whalen & Kinsella-Shaw 1997);
- breaths 10-30 dB below the speech.

A figure that meets its target is marked ``+``, one that misses ``-``, one that cannot be
computed ``?``. Each style renders all genres in one session, within RENDER_LIMIT seconds.
Run: .venv/bin/python tests/bench_realism.py
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from breather.protocol import DEFAULT_STYLE, STYLES

HERE = Path(__file__).parent
BREATHER = shutil.which("breather", path=str(Path(sys.executable).parent)) or "breather"
GENRES = {
    "narrative": HERE.parent / "examples" / "passage.txt",
    "news": HERE / "python" / "data" / "genres" / "news.txt",
    "dialogue": HERE / "python" / "data" / "genres" / "dialogue.txt",
    "classic": HERE / "python" / "data" / "genres" / "classic.txt",
}
# One style's renders (four texts of 100-200 words, TTS included) take seconds; this bounds
# a hung render, so that the benchmark always ends.
RENDER_LIMIT = 300


def met(low: float | None, high: float | None) -> Callable[[float | None], str]:
    """A check of a figure against [low, high] (either may be open): '+', '-', or '?' for None."""
    def check(value: float | None) -> str:
        if value is None:
            return "?"
        inside = (low is None or value >= low) and (high is None or value <= high)
        return "+" if inside else "-"
    return check


# The five targets: a column title, the target as printed, how the figure is shown, the check.
TARGETS: list[tuple[str, str, Callable[[dict[str, Any]], str], Callable[[dict[str, Any]], str]]] = [
    ("at punct.", ">= 90%",
     lambda s: _percent(s["at_punctuation"]),
     lambda s: met(0.9, None)(s["at_punctuation"])),
    ("cycle mean/SD s", "3.0-4.8 / >= 1.0",
     lambda s: f"{_number(s['cycle_mean_s'], '.2f')} / {_number(s['cycle_sd_s'], '.2f')}",
     lambda s: _both(met(3.0, 4.8)(s["cycle_mean_s"]), met(1.0, None)(s["cycle_sd_s"]))),
    ("breathing in", "5-20%",
     lambda s: _percent(s["inspiration_share"]),
     lambda s: met(0.05, 0.20)(s["inspiration_share"])),
    ("r(insp, speech)", ">= 0.4",
     lambda s: _number(s["inspiration_speech_r"], ".2f"),
     lambda s: met(0.4, None)(s["inspiration_speech_r"])),
    ("breath vs speech dB", "-30 to -10",
     lambda s: _number(s["breath_to_speech_db"], "+.1f"),
     lambda s: met(-30.0, -10.0)(s["breath_to_speech_db"])),
]


def _number(value: float | None, form: str) -> str:
    return "n/a" if value is None else format(value, form)


def _percent(value: float | None) -> str:
    return "n/a" if value is None else f"{value * 100:.0f}%"


def _both(a: str, b: str) -> str:
    """Both parts of a target: met only when both are."""
    return "?" if "?" in (a, b) else "+" if a == b == "+" else "-"


def styles() -> list[str]:
    """Every placement style, the default first (breather.protocol holds the list)."""
    return [DEFAULT_STYLE, *(s for s in STYLES if s != DEFAULT_STYLE)]


def render_style(style: str, out: Path) -> dict[str, dict[str, Any]]:
    """Render every genre in one session; each genre's NAME-stats.json."""
    command = [BREATHER, "render", *(str(p) for p in GENRES.values()), "--out", str(out), "--style", style]
    try:
        result = subprocess.run(command, capture_output=True, text=True, timeout=RENDER_LIMIT)
    except subprocess.TimeoutExpired:
        raise SystemExit(f"style {style}: the render took more than {RENDER_LIMIT} s") from None
    if result.returncode != 0:
        raise SystemExit(f"style {style}: render failed: {result.stderr.strip()}")
    return {genre: json.loads((out / f"{path.stem}-stats.json").read_text()) for genre, path in GENRES.items()}


def table(style: str, figures: dict[str, dict[str, Any]]) -> list[str]:
    widths = [10] + [max(len(title), len(target)) + 2 for title, target, _, _ in TARGETS] + [6]
    def row(cells: list[str]) -> str:
        return "  ".join(cell.ljust(width) for cell, width in zip(cells, widths, strict=True)).rstrip()

    lines = [f"style {style}",
             row(["genre"] + [title for title, _, _, _ in TARGETS] + ["met"]),
             row(["target"] + [target for _, target, _, _ in TARGETS] + [""])]
    for genre, stats in figures.items():
        checks = [check(stats) for _, _, _, check in TARGETS]
        cells = [f"{show(stats)} {mark}" for (_, _, show, _), mark in zip(TARGETS, checks, strict=True)]
        lines.append(row([genre] + cells + [f"{checks.count('+')}/{len(TARGETS)}"]))
    for title, _, _, check in TARGETS:
        missed = [genre for genre, stats in figures.items() if check(stats) != "+"]
        verdict = "met in every genre" if not missed else "not met in " + ", ".join(missed)
        lines.append(f"  {title}: {verdict}")
    return lines


def main() -> None:
    started = time.perf_counter()
    found = styles()
    words = ", ".join(f"{g} ({len(p.read_text().split())} words)" for g, p in GENRES.items())
    print(f"styles: {', '.join(found)}; genres: {words}")
    with tempfile.TemporaryDirectory() as tmp:
        for style in found:
            figures = render_style(style, Path(tmp) / re.sub(r"\W", "_", style))
            print()
            print("\n".join(table(style, figures)))
    print(f"\n+ met, - missed, ? cannot be computed; {time.perf_counter() - started:.1f} s in all")


if __name__ == "__main__":
    main()
