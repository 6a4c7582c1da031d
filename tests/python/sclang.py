"""Running sclang from pytest: headless, with the project's class library, time-limited."""

from __future__ import annotations

import os
import subprocess
import tempfile
from pathlib import Path

ROOT = Path(__file__).parents[2]


def sclang_command(script: Path, config_dir: Path) -> list[str]:
    config = config_dir / "sclang_conf.yaml"
    config.write_text(f"includePaths:\n    - {ROOT / 'sc'}\nexcludePaths: []\npostInlineWarnings: false\n")
    return ["sclang", "-l", str(config), str(script)]


def sclang_env(extra: dict[str, str]) -> dict[str, str]:
    env = {**os.environ, "QT_QPA_PLATFORM": "offscreen", **extra}
    if os.geteuid() == 0:
        env["QTWEBENGINE_DISABLE_SANDBOX"] = "1"
    return env


def start_sclang(script: Path, extra_env: dict[str, str]) -> tuple[subprocess.Popen, tempfile.TemporaryDirectory]:
    """Start sclang on a script; the caller waits for it (and kills it on time-out)."""
    tmp = tempfile.TemporaryDirectory()
    proc = subprocess.Popen(sclang_command(script, Path(tmp.name)), env=sclang_env(extra_env),
                            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    return proc, tmp
