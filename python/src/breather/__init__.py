"""Breather's Python sidecar: breath groups from text, measured with TTS, served over OSC.

SuperCollider owns time and state; this package is a function with a cache. See
``groups`` for the breath-group parser and ``syllables`` for the syllable counts.
"""

__version__ = "0.1.0"
