"""The `breather` command of the environment the tests run in, and a way to run it."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

# The console script beside this Python (the project's .venv), else the one on the PATH.
BREATHER = shutil.which("breather", path=str(Path(sys.executable).parent)) or "breather"


def breather(*args: str, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    """Run `breather ARGS`, its output captured as text."""
    return subprocess.run([BREATHER, *args], capture_output=True, text=True, timeout=timeout)
