"""The ``paper`` style is today's parser, exactly: the golden files in ``golden/``.

Each golden file holds, for one text and a set of budgets, urgency limits and marker lists,
the groups that ``breather parse --json`` printed before placement styles existed (written by
``golden/regenerate.py``, which the tests never run). ``paper`` must give the same offsets,
``break``, ``syllables`` and ``text``, through the library and through the command line.
"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path
from typing import Any

import pytest

from breather import cli
from breather.protocol import DEFAULT_LENGTH_UTTERANCE
from breather.sidecar.groups import breath_groups, parse_markers

GOLDEN = Path(__file__).parent / "golden"
ROOT = Path(__file__).parents[2]
FILE_TEXTS = {"prose": ROOT / "tests" / "python" / "data" / "prose.txt", "passage": ROOT / "examples" / "passage.txt"}


def _short_texts() -> dict[str, str]:
    """The short texts, as the regenerating script defines them (importing it runs nothing)."""
    spec = importlib.util.spec_from_file_location("golden_regenerate", GOLDEN / "regenerate.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    texts: dict[str, str] = module.SHORT_TEXTS
    return texts


def _text(name: str) -> str:
    if name in FILE_TEXTS:
        return FILE_TEXTS[name].read_text(encoding="utf-8")
    return _short_texts()[name]


GOLDEN_FILES = sorted(GOLDEN.glob("*.json"))


def test_there_are_golden_files_for_every_text() -> None:
    names = {path.stem for path in GOLDEN_FILES}
    assert names == set(_short_texts()) | set(FILE_TEXTS)


def _fields(groups: list[Any]) -> list[dict[str, object]]:
    return [{"start": g.start, "end": g.end, "break": g.brk, "syllables": g.syllables, "text": g.text}
            for g in groups]


@pytest.mark.parametrize("path", GOLDEN_FILES, ids=lambda p: p.stem)
def test_paper_reproduces_the_golden_groups(path: Path) -> None:
    golden = json.loads(path.read_text(encoding="utf-8"))
    text = _text(golden["text"])
    for case, expected in golden["cases"].items():
        call = expected["call"]
        markers = parse_markers(call["markers"])
        budget = call["length_utterance"] or DEFAULT_LENGTH_UTTERANCE
        found = breath_groups(text, budget, call["urgency_limit"], markers, style="paper")
        assert _fields(found) == expected["groups"], f"{golden['text']}, case {case}"


@pytest.mark.parametrize("name", ["passage", "abbreviations"])
def test_paper_on_the_command_line_reproduces_them(name: str, tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    golden = json.loads((GOLDEN / f"{name}.json").read_text(encoding="utf-8"))
    source = tmp_path / "text.txt"
    source.write_text(_text(name), encoding="utf-8")
    for case, expected in golden["cases"].items():
        assert cli.main(["parse", "--json", "--style", "paper", *expected["args"], str(source)]) == 0
        printed = json.loads(capsys.readouterr().out)
        assert [{k: g[k] for k in ("start", "end", "break", "syllables", "text")} for g in printed] \
            == expected["groups"], case
