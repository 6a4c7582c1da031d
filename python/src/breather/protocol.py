"""The facts that SuperCollider and the sidecar share, written once on the Python side.

Every address, argument list, reply field order, status and error code of the sidecar's
OSC protocol (``python/PROTOCOL.md``) is defined here; ``service`` builds and parses its
messages from these definitions, and the tests use them too. The SuperCollider side has
its own single definition (``BreatherProtocol.sc``); ``tests/python/test_protocol_sc.py``
holds the two, and PROTOCOL.md's tables, together.

Also here: the breathing states the mirror sends (its 7th value) and the model constants
that both sides use (the urgency rule, the default syllable budget, the speech estimate).
"""

from __future__ import annotations

import math
from enum import IntEnum, StrEnum


class State(IntEnum):
    """The server-side breathing state, the 7th value of every mirrored frame."""

    IDLE = 0
    INSPIRATION = 1
    EXPIRATION = 2
    HOLD = 3

    @property
    def label(self) -> str:
        return self.name.lower()


def state_label(code: float) -> str:
    """The name of a state code as a frame carries it (a float); unknown codes read as idle."""
    try:
        return State(int(round(code))).label
    except ValueError:
        return State.IDLE.label


class Status(StrEnum):
    """How a breath group was measured (``/breather/group/reply``'s ``status``)."""

    OK = "ok"  # rendered: path, duration, speechStart and speechEnd are real
    EMPTY = "empty"  # nothing to say: only white space or markers
    ESTIMATED = "estimated"  # TTS failed: duration and speechEnd are an estimate


# The paper's urgencyLimit defaults to twice the syllable budget (BreathParams.lowLevel).
URGENCY_FACTOR = 2.0

# Equation 1's defaults: lengthUtterance = sqrt(capacityLung / speakingLoudness) * normSyllables,
# with capacityLung 60, speakingLoudness 1 and normSyllables 1.8 (BreathParams.sc).
DEFAULT_LENGTH_UTTERANCE = math.sqrt(60 / 1) * 1.8

# Seconds a syllable at espeak-ng's default rate, measured over tests/python/data/prose.txt:
# the speech estimate when TTS cannot measure a group.
SECONDS_PER_SYLLABLE = 0.215
DEFAULT_RATE = 175  # words per minute: espeak-ng's default, prosodyRate 1
