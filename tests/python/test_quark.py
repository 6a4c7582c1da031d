"""Breather installs as a quark: `Quarks.install(path)` in a headless sclang, then a fresh
sclang with the configuration the install wrote has the class library, its SynthDefs and
its sounds, and none of the tests."""

from __future__ import annotations

import subprocess
from importlib import metadata
from pathlib import Path

import pytest
from sclang import ROOT

from breather.takes import sclang_env

pytestmark = pytest.mark.sclang

QUARK = ROOT / "sc" / "Breather"


def _sclang(config: Path, script: str, env: dict[str, str]) -> str:
    command = ["timeout", "--kill-after=5", "120", "sclang", "-l", str(config), str(ROOT / "tests" / "e2e" / script)]
    done = subprocess.run(command, env=sclang_env(env), stdin=subprocess.DEVNULL, capture_output=True, text=True)
    return done.stdout + done.stderr


def _line(out: str, head: str) -> str:
    lines = [line for line in out.splitlines() if line.startswith(head + " ")]
    assert lines, f"no {head} line in:\n{out[-3000:]}"
    return lines[0]


def test_quarks_install_of_the_checkout(tmp_path: Path) -> None:
    config = tmp_path / "sclang_conf.yaml"
    config.write_text("includePaths: []\nexcludePaths: []\npostInlineWarnings: false\n")
    out = _sclang(config, "quark-install.scd", {"BREATHER_QUARK": str(QUARK)})
    assert _line(out, "QUARK") == f"QUARK Breather {metadata.version('breather')}"
    includes = _line(out, "INCLUDES").split(" ", 1)[1].split("|")
    assert includes == [str(QUARK)], "only the quark folder, never the tests"
    assert str(QUARK) in config.read_text(), "the install was written into the configuration"

    out = _sclang(config, "quark-check.scd", {})
    version = metadata.version("breather")
    assert _line(out, "CHECK") == f"CHECK breather true version {version} synthdefs 7 sounds true tests 0"
