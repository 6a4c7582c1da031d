"""Breather installs as a quark: `Quarks.install(path)` in a headless sclang, then a fresh
sclang with the configuration the install wrote has the class library, its SynthDefs and
its sounds, and none of the tests."""

from __future__ import annotations

import shutil
import subprocess
from importlib import metadata
from pathlib import Path

import pytest
from sclang import ROOT

from breather.offline.takes import sclang_env

pytestmark = pytest.mark.sclang

QUARK = ROOT / "sc" / "Breather"
# quark-check.scd's line for a whole class library and nothing else from the installed folder.
EXPECTED = "CHECK breather true version {version} synthdefs 8 sounds true tests 0 outside 0"


def _sclang(config: Path, script: str, env: dict[str, str]) -> str:
    command = ["timeout", "--kill-after=5", "120", "sclang", "-l", str(config), str(ROOT / "tests" / "e2e" / script)]
    done = subprocess.run(command, env=sclang_env(env), stdin=subprocess.DEVNULL, capture_output=True, text=True)
    return done.stdout + done.stderr


def _line(out: str, head: str) -> str:
    lines = [line for line in out.splitlines() if line.startswith(head + " ")]
    assert lines, f"no {head} line in:\n{out[-3000:]}"
    return lines[0]


def _install(tmp_path: Path, folder: Path) -> str:
    """`Quarks.install(folder)` into a fresh configuration, then what a fresh sclang compiles."""
    config = tmp_path / "sclang_conf.yaml"
    config.write_text("includePaths: []\nexcludePaths: []\npostInlineWarnings: false\n")
    out = _sclang(config, "quark-install.scd", {"BREATHER_QUARK": str(folder)})
    includes = _line(out, "INCLUDES").split(" ", 1)[1].split("|")
    assert includes == [str(folder)], "only the quark's folder"
    assert str(folder) in config.read_text(), "the install was written into the configuration"
    return _sclang(config, "quark-check.scd", {"BREATHER_INSTALLED": str(folder)})


def test_quarks_install_of_the_checkout(tmp_path: Path) -> None:
    config = tmp_path / "sclang_conf.yaml"
    config.write_text("includePaths: []\nexcludePaths: []\npostInlineWarnings: false\n")
    out = _sclang(config, "quark-install.scd", {"BREATHER_QUARK": str(QUARK)})
    assert _line(out, "QUARK") == f"QUARK Breather {metadata.version('breather')}"

    out = _install(tmp_path, QUARK)
    assert _line(out, "CHECK") == EXPECTED.format(version=metadata.version("breather"))


def test_quarks_install_of_a_clone_of_the_repository(tmp_path: Path) -> None:
    """What installing by URL does: the whole repository is the quark's folder. sclang must compile
    exactly the class library: no test classes, never the offline start-up's overrides (they would
    blank SystemSynthDefs in an interactive session); the default breath sounds are the clone's."""
    # The working tree as a clone has it (committed or not: this change's layout is what is tested).
    clone = tmp_path / "breather"
    shutil.copytree(ROOT, clone, symlinks=True,
                    ignore=shutil.ignore_patterns(".git", ".venv", "out", "__pycache__", "*.egg-info", ".*_cache"))
    out = _install(tmp_path, clone)
    assert _line(out, "CHECK") == EXPECTED.format(version=metadata.version("breather")), out
    assert _line(out, "SOUNDS") == f"SOUNDS {clone / 'sounds' / 'breaths'}"
