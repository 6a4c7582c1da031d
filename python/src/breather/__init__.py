"""Breather's Python sidecar: breath groups from text, measured with TTS, served over OSC.

SuperCollider owns time and state; this package is a function with a cache. See
``groups`` for the breath-group parser and ``syllables`` for the syllable counts.
The version is written once, in ``pyproject.toml``, and read here from the installed
package's metadata.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("breather")
except PackageNotFoundError:  # run from a source tree that was never installed
    __version__ = "0+unknown"
