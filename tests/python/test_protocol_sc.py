"""The facts that cross the SuperCollider/Python boundary, held together.

sclang prints what the class library says (tests/e2e/facts.scd): the protocol as
BreatherProtocol defines it, the version, the model constants. Each is compared with the
Python side's single definition (breather.protocol, the package's metadata, the parser's
markers), so a change on one side that the other does not follow fails here.
"""

from __future__ import annotations

import json
from importlib import metadata

import pytest
from sclang import ROOT, run_script
from test_natural_render import PARAMS_HELP, help_presets

from breather import groups, protocol

pytestmark = pytest.mark.sclang


@pytest.fixture(scope="module")
def facts() -> dict:
    out = run_script(ROOT / "tests" / "e2e" / "facts.scd", {})
    lines = [line for line in out.splitlines() if line.startswith("FACTS ")]
    assert lines, f"sclang printed no facts:\n{out[-3000:]}"
    found: dict = json.loads(lines[0][len("FACTS "):])
    return found


def test_both_sides_speak_the_same_protocol(facts: dict) -> None:
    assert facts["protocol"] == json.loads(json.dumps(protocol.describe()))


def test_the_version_is_one(facts: dict) -> None:
    assert facts["version"] == metadata.version("breather")


def test_the_model_constants_are_one(facts: dict) -> None:
    assert facts["urgencyFactor"] == protocol.URGENCY_FACTOR
    assert facts["defaultLengthUtterance"] == pytest.approx(protocol.DEFAULT_LENGTH_UTTERANCE, abs=1e-9)
    assert facts["secondsPerSyllable"] == protocol.SECONDS_PER_SYLLABLE
    assert facts["defaultRate"] == protocol.DEFAULT_RATE


def test_the_markers_are_the_parsers(facts: dict) -> None:
    assert set(facts["markers"]) == set(groups.ALLOWED_MARKERS)


def test_the_placement_styles_are_one(facts: dict) -> None:
    assert facts["styles"] == list(protocol.STYLES)
    assert facts["defaultStyle"] == protocol.DEFAULT_STYLE
    assert facts["defaultSeed"] == protocol.DEFAULT_SEED
    assert facts["maxSeed"] == protocol.MAX_SEED


def test_the_help_gives_every_preset_and_no_other(facts: dict) -> None:
    # The presets live in BreathParams; its help's table gives each one's reason and directions.
    assert facts["presets"] == sorted(help_presets(PARAMS_HELP.read_text()))


def test_frames_carry_the_states_last(facts: dict) -> None:
    assert facts["valueNames"][-1] == "state"
    assert len(facts["valueNames"]) == 7


def test_the_mirror_values_are_one(facts: dict) -> None:
    assert facts["valueNames"] == list(protocol.MIRROR_VALUES)
    assert [name for name, _ in protocol.MIRROR_FRAME[2:]] == facts["valueNames"]


def test_the_mirrors_formats_are_one(facts: dict) -> None:
    assert facts["mirror"] == protocol.describe_mirror()
    assert len(protocol.ARKIT_BLENDSHAPES) == len(set(protocol.ARKIT_BLENDSHAPES)) == 52
