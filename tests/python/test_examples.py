"""Every examples/*.scd compiles, a paragraph at a time, as the IDE evaluates it (real sclang).

tests/e2e/examples.scd compiles each paragraph (the lines between blank lines) and names
those that do not: a renamed class or method, a block cut in two, a missing bracket.
"""

from __future__ import annotations

import pytest
from sclang import ROOT, run_script

pytestmark = pytest.mark.sclang


def test_every_paragraph_of_every_example_compiles() -> None:
    examples = sorted((ROOT / "examples").glob("*.scd"))
    assert examples, "no examples/*.scd"
    out = run_script(ROOT / "tests" / "e2e" / "examples.scd", {})
    totals = [line.split() for line in out.splitlines() if line.startswith("EXAMPLES ")]
    assert totals, f"sclang did not finish compiling the examples:\n{out[-3000:]}"
    count, bad = int(totals[0][1]), int(totals[0][2])
    assert count >= len(examples), f"{count} paragraphs in {len(examples)} files"
    failures = [line for line in out.splitlines() if line.startswith("EXAMPLE-BAD ")]
    assert bad == 0, "examples that do not compile:\n" + "\n".join(failures)
