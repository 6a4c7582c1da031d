"""The facts that cross the SuperCollider/Python boundary, held together.

sclang prints what the class library says (tests/e2e/facts.scd, conftest's `facts`): the
protocol as BreatherProtocol defines it, the version, the model constants, the sidecar's port,
the frame rates, the take files' headers, the lung's top, where a sentence ends. Each is
compared with the Python side's single definition (breather.protocol, the package's metadata,
the parser's markers, breather.report, the viewer's page), so a change on one side that the
other does not follow fails here.
"""

from __future__ import annotations

import json
from importlib import metadata

import pytest
from test_blender_example import load_example
from test_natural_render import PARAMS_HELP, help_presets
from viewing import viewer_constant

from breather import protocol
from breather.offline import takefiles
from breather.sidecar import groups

pytestmark = pytest.mark.sclang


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


def test_frames_carry_the_first_seven_as_before_then_the_mouth(facts: dict) -> None:
    assert facts["valueNames"][:7] == ["lung", "thorax", "abdomen", "neck", "nostril", "mouth", "state"]
    assert facts["valueNames"][7:] == ["jaw", "viseme", "visemeNext", "visemeBlend"]


def test_the_mouth_track_has_the_channels_the_sidecar_writes(facts: dict) -> None:
    from breather.sidecar import mouth

    assert facts["mouthTrackChannels"] == mouth.CHANNELS == len(protocol.MOUTH_CHANNELS)


def test_the_mirror_values_are_one(facts: dict) -> None:
    assert facts["valueNames"] == list(protocol.MIRROR_VALUES)
    assert [name for name, _ in protocol.MIRROR_FRAME[2:]] == facts["valueNames"]


def test_the_mirrors_formats_are_one(facts: dict) -> None:
    assert facts["mirror"] == protocol.describe_mirror()
    assert len(protocol.ARKIT_BLENDSHAPES) == len(set(protocol.ARKIT_BLENDSHAPES)) == 52


def test_the_sidecars_default_port_is_one(facts: dict) -> None:
    assert facts["sidecarDefaultPort"] == protocol.DEFAULT_PORT


def test_the_frame_rates_are_one(facts: dict) -> None:
    assert facts["defaultFrameRate"] == protocol.DEFAULT_FRAME_RATE
    assert facts["maxFrameRate"] == protocol.MAX_FRAME_RATE


def test_the_take_files_are_read_as_they_are_written(facts: dict, tmp_path) -> None:
    assert facts["timelineHeader"] == "\t".join(takefiles.TIMELINE_COLUMNS) + "\n"
    assert facts["framesTsvColumns"] == takefiles.FRAMES_TSV_COLUMNS
    info = tmp_path / "info.tsv"
    info.write_text(facts["infoText"])
    assert list(takefiles.read_info(info)) == [takefiles.INFO_FRAME_RATE, takefiles.INFO_SAMPLE_RATE]
    assert takefiles.frame_rate(info) == protocol.DEFAULT_FRAME_RATE


def test_the_lung_is_drawn_and_keyed_up_to_the_largest_breath(facts: dict) -> None:
    assert viewer_constant("LUNG_TOP") == facts["lungTop"]
    assert load_example().LUNG_TOP == facts["lungTop"]


def test_the_planner_pauses_where_the_parser_ends_a_sentence(facts: dict) -> None:
    assert set(facts["sentenceBreaks"]) == groups.SENTENCE_MARKS
    # "..." breaks as ".", "…" as itself: both a sentence's pause; a dash is none.
    for text, expected in [("He waited and waited... then he left the house.", "."),
                           ("He waited and waited… then he left the house.", "…"),
                           ("He waited and waited - then he left the house.", "-")]:
        first = groups.breath_groups(text, 5.0, 10.0, style="reading")[0]
        assert first.brk == expected, (text, first)
        assert (first.brk in facts["sentenceBreaks"]) == (expected != "-"), text



def test_the_neural_voice_is_named_alike(facts: dict) -> None:
    assert facts["neuralVoice"] == protocol.NEURAL_VOICE


def test_the_visemes_are_one_list(facts: dict) -> None:
    assert facts["visemes"] == list(protocol.VISEMES)


# The (voice, lang) pairs facts.scd asks BreatherProtocol.voiceFor about, in its order.
VOICE_CASES = [("", ""), ("", "en"), ("", "EN_us"), ("", "en-gb"), ("", "de"), ("de", "en"), ("piper:x", "fr")]


def test_the_default_voice_follows_one_rule(facts: dict) -> None:
    assert facts["neuralByDefault"] == protocol.NEURAL_BY_DEFAULT
    assert facts["voicesFor"] == [protocol.voice_for(voice, lang) for voice, lang in VOICE_CASES]
    english = [protocol.NEURAL_VOICE] * 3 if protocol.NEURAL_BY_DEFAULT else ["", "en", "EN_us"]
    assert facts["voicesFor"][:5] == [*english, "en-gb", "de"]


def test_the_scope_shades_as_the_plot_does(facts: dict) -> None:
    from matplotlib.colors import to_rgb

    from breather.offline import plot

    inspiration, speech = facts["scopeShades"]
    assert inspiration == pytest.approx(to_rgb(plot.INSPIRATION_COLOR), abs=0.002)
    assert speech == pytest.approx(to_rgb(plot.SPEECH_COLOR), abs=0.002)
