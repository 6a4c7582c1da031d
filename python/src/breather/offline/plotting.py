"""Whether a take's plot can be drawn: matplotlib, found without importing it.

Apart from ``plot`` (numpy, soundfile), so that a command can check before it starts
without loading them: ``breather render`` holds no numpy while sclang compiles its class
library, the render's peak of memory.
"""

from __future__ import annotations

import importlib.util

PLOT_MISSING = "the take's plot needs matplotlib: install the plot extra (pip install 'breather[plot]')"


def can_plot() -> bool:
    """Whether matplotlib is installed, without importing it (that takes a while)."""
    return importlib.util.find_spec("matplotlib") is not None
