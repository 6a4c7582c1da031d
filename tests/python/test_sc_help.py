"""Every class of the class library has its help file, and every method a user can call is in it.

A schelp lists a method under METHOD:: (or PRIVATE:: for the ones a user should not call),
several to a line when they share a text. Methods whose names start with `pr` are private
by SuperCollider's convention and need no entry; `init`, `initClass` and `printOn` neither.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

QUARK = Path(__file__).parents[2] / "sc" / "Breather"
HELP = QUARK / "HelpSource" / "Classes"
CLASS_FILES = sorted((QUARK / "classes").rglob("*.sc"))
UNDOCUMENTED = {"init", "initClass", "printOn"}

_CLASS = re.compile(r"^(\w+)(?:\s*:\s*\w+)?\s*\{", re.M)
_METHOD = re.compile(r"^\t\*?(\w+)\s*\{", re.M)
_ENTRY = re.compile(r"^\s*(?:METHOD|PRIVATE)::\s*(.+)$", re.M)


def _classes() -> list[tuple[str, Path]]:
    return [(m.group(1), path) for path in CLASS_FILES for m in _CLASS.finditer(path.read_text(encoding="utf-8"))]


def test_the_class_library_has_classes() -> None:
    assert len(_classes()) > 30


@pytest.mark.parametrize(("name", "path"), _classes(), ids=[name for name, _ in _classes()])
def test_each_class_has_help_for_every_method(name: str, path: Path) -> None:
    help_file = HELP / f"{name}.schelp"
    assert help_file.is_file(), f"{name} ({path.relative_to(QUARK)}) has no {help_file.name}"
    entries = {n.strip() for line in _ENTRY.findall(help_file.read_text(encoding="utf-8")) for n in line.split(",")}
    methods = set(_METHOD.findall(path.read_text(encoding="utf-8")))
    public = {m for m in methods if not m.startswith("pr") and m not in UNDOCUMENTED}
    missing = sorted(m for m in public if m not in entries and m.rstrip("_") not in entries)
    assert not missing, f"{help_file.name} lacks {missing}"
