"""Regenerate the golden breath groups of the ``paper`` style (run by hand, never by the tests).

The golden files hold what ``breather parse --json`` printed before placement styles
existed: for every text in ``TEXTS`` and every case in ``CASES`` (a syllable budget and an
urgency limit, ``None`` for the paper's default of twice the budget), the groups' offsets,
``break``, ``syllables`` and ``text``. ``tests/python/test_golden.py`` checks that the
``paper`` style still gives exactly these. Regenerating overwrites them with what the parser
gives *now*, so do it only when the paper's algorithm itself is meant to change:

    .venv/bin/python tests/python/golden/regenerate.py
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[2]

# Short texts that exercise the corners: markers, abbreviations, a long word, CJK, emoji,
# line breaks, a text with no words.
SHORT_TEXTS = {
    "paper-example": "Hello there. I was wondering_ whether you could help me.",
    "abbreviations": "Dr. J. Smith met e.g. Mrs. Jones at 3.14 p.m., and they said: \"Go!\" (Really.) Then home.",
    "long-word": "Supercalifragilisticexpialidocious antidisestablishmentarianism is long. Short.",
    "lines": "  First line\nsecond line, still going\n\nA new paragraph_ with a pause; and more —  dashes…\n",
    "cjk": "我们今天去公园散步，然后回家吃饭。天气很好，风也不大。",
    "emoji": "Hi 👋🏽 there! 😀 Nice day, isn't it? ❤️ Yes.",
    "no-words": " . _ \n ",
}
FILE_TEXTS = {"prose": ROOT / "tests" / "python" / "data" / "prose.txt",
              "passage": ROOT / "examples" / "passage.txt"}
# (lengthUtterance, urgencyLimit or None for the default 2 x budget).
CASES: list[tuple[float, float | None]] = [
    (4, None), (8, None), (13.94, None), (20, None), (13.94, 0), (13.94, 100), (8, 0), (20, 100)]
# Extra marker lists, run with the default budget, to pin their handling too.
MARKER_CASES = ["._,", ",;:?!", "\\n.", "—-…"]


def texts() -> dict[str, str]:
    found = dict(SHORT_TEXTS)
    for name, path in FILE_TEXTS.items():
        found[name] = path.read_text(encoding="utf-8")
    return found


def cases() -> list[tuple[str, list[str], dict[str, object]]]:
    """(case name, extra ``breather parse`` arguments, the same as ``breath_groups`` arguments)."""
    found: list[tuple[str, list[str], dict[str, object]]] = []
    for budget, limit in CASES:
        args = ["--syllables", repr(float(budget))]
        name = f"s{budget:g}"
        if limit is not None:
            args += ["--urgency-limit", repr(float(limit))]
            name += f"-u{limit:g}"
        found.append((name, args, {"length_utterance": float(budget), "urgency_limit": limit, "markers": None}))
    for i, markers in enumerate(MARKER_CASES):
        found.append((f"m{i}", ["--markers", markers], {"length_utterance": None, "urgency_limit": None,
                                                         "markers": markers}))
    return found


def parse(text: str, args: list[str]) -> list[dict[str, object]]:
    """What ``breather parse --json`` prints, without ``spoken`` (it follows from ``text``)."""
    out = subprocess.run([sys.executable, "-m", "breather", "parse", "--json", *args, "-"],
                         input=text.encode("utf-8"), capture_output=True, check=True).stdout
    return [{k: g[k] for k in ("start", "end", "break", "syllables", "text")} for g in json.loads(out)]


def main() -> None:
    for name, text in texts().items():
        golden = {"text": name, "cases": {case: {"args": args, "call": call, "groups": parse(text, args)}
                                          for case, args, call in cases()}}
        (HERE / f"{name}.json").write_text(json.dumps(golden, ensure_ascii=False, indent=0) + "\n", encoding="utf-8")
        print(f"wrote {name}.json")


if __name__ == "__main__":
    main()
