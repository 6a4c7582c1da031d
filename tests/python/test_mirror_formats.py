"""The mirror's output formats, each read by an independent receiver of the same live take.

conftest's `mirrored` adds one client in each format (and two with the ARKit table) to one
character. Every format sends each frame as one bundle with the same time tag, so each
bundle is matched to the breather-format frame of that tag, and its values are checked
against that frame's through the format's documented default table (BreatherMapping).
"""

from __future__ import annotations

import math
from collections import defaultdict

import pytest
from mirror_sync import frames_of, tag
from sclang import Received

from breather.protocol import (
    ARKIT_BLENDSHAPES,
    MIRROR_VALUES,
    VMC_BLEND_APPLY,
    VMC_BLEND_VAL,
    VMC_BONE_POS,
    VRCHAT_PARAMETERS,
)

pytestmark = [pytest.mark.realtime, pytest.mark.sclang, pytest.mark.tts]

F32 = 1e-5  # values travel as float32


def bundles(received: list[Received]) -> dict[float, list[Received]]:
    """The frame bundles of a client, by time tag, each in its order (events left out)."""
    by_tag: dict[float, list[Received]] = defaultdict(list)
    for r in received:
        event = r.address.endswith(("/group", "/status")) or (r.address.endswith("/state") and isinstance(
            r.params[0], str))
        if not event:
            assert r.tag is not None, f"{r.address} came outside a time-tagged bundle"
            by_tag[r.tag].append(r)
    return by_tag


def frame_values(mirrored) -> dict[float, dict[str, float]]:
    """The breather client's frames by tag: each value by name."""
    return {tag(f): dict(zip(MIRROR_VALUES, f.params[2:], strict=True)) for f in frames_of(mirrored.of("breather"))}


def matched(mirrored, client: str) -> list[tuple[dict[str, float], list[Received]]]:
    frames = frame_values(mirrored)
    got = bundles(mirrored.of(client))
    assert len(got) > 0.95 * len(frames), f"{client}: {len(got)} bundles for {len(frames)} frames"
    pairs = [(frames[tag], messages) for tag, messages in got.items() if tag in frames]
    assert len(pairs) == len(got), f"{client}: every bundle has the tag of a frame"
    return pairs


def clip(x: float, lo: float, hi: float) -> float:
    return min(hi, max(lo, x))


def sent(entry: dict, values: dict[str, float]) -> float:
    """What a complete table entry (as BreatherMapping gives it) sends for a frame: a mouth shape
    weighs the frame's viseme, blended into the next one's, times the value it is from."""
    x = values[entry["from"]] if entry.get("from") else 1.0
    if "weights" in entry:
        w, blend = entry["weights"], values["visemeBlend"]
        x *= (1 - blend) * w[round(values["viseme"])] + blend * w[round(values["visemeNext"])]
    low = -math.inf if entry["min"] is None else entry["min"]
    high = math.inf if entry["max"] is None else entry["max"]
    return clip(x * entry["scale"] + entry["offset"], low, high)


def assert_mouth_shapes(entries: list[dict], got: dict[str, float], values: dict[str, float]) -> None:
    for entry in entries:
        assert got[entry["to"]] == pytest.approx(sent(entry, values), abs=F32), entry["to"]


def test_values_sends_one_address_per_value(mirrored):
    for values, messages in matched(mirrored, "values"):
        assert [m.address for m in messages] == [f"/breather/e2e/{name}" for name in MIRROR_VALUES]
        for m, name in zip(messages, MIRROR_VALUES, strict=True):
            assert m.params == pytest.approx([values[name]], abs=F32)


def test_values_sends_groups_and_status_but_no_state_event(mirrored):
    addresses = {r.address for r in mirrored.of("values")}
    assert "/breather/e2e/group" in addresses
    assert all(not a.endswith("/frame") for a in addresses)
    states = [r for r in mirrored.of("values") if r.address == "/breather/e2e/state"]
    assert all(len(r.params) == 1 and isinstance(r.params[0], float) for r in states), "state is a value only"


def angle_about_x(message: Received) -> float:
    """The bone's turn about x in degrees, from its quaternion (which must be a unit one about x)."""
    _, px, py, pz, qx, qy, qz, qw = message.params
    assert math.isclose(qx * qx + qy * qy + qz * qz + qw * qw, 1, abs_tol=1e-5), "a unit quaternion"
    assert (qy, qz) == (0, 0) and (px, py, pz) == (0, 0, 0)
    return math.degrees(2 * math.atan2(qx, qw))


def test_vmc_sends_blendshapes_then_apply_then_bones(mirrored, facts):
    pairs = matched(mirrored, "vmc")
    shapes = [e for e in facts["tables"]["blend"] if "weights" in e]
    assert [e["to"] for e in shapes] == ["A", "I", "U", "E", "O"], "the VRM mouth presets"
    for values, messages in pairs:
        assert [m.address for m in messages] == [VMC_BLEND_VAL] * 6 + [VMC_BLEND_APPLY, VMC_BONE_POS, VMC_BONE_POS]
        *mouth, breath, _, chest, neck = messages
        assert_mouth_shapes(shapes, {m.params[0]: m.params[1] for m in mouth}, values)
        assert breath.params == ["Breath", pytest.approx(clip(values["lung"] * 2.5, 0, 1), abs=F32)]
        assert chest.params[0] == "Chest" and neck.params[0] == "Neck"
        assert angle_about_x(chest) == pytest.approx(-2 * values["thorax"], abs=1e-3)
        assert angle_about_x(neck) == pytest.approx(-values["neck"], abs=1e-3)
    assert max(v["mouth"] for v, _ in pairs) > 0.2 and max(v["lung"] for v, _ in pairs) > 0.05, "a take that moves"
    assert len({round(v["viseme"]) for v, _ in pairs}) >= 10, "and shapes its words"


def test_vmc_and_vrchat_send_no_breather_events(mirrored):
    for client in ("vmc", "vrchat", "vmc:arkit"):
        assert not [r for r in mirrored.of(client) if r.address.startswith("/breather/")], client


def test_vrchat_sends_avatar_parameters_within_their_ranges(mirrored, facts):
    # (value, scale, least): the body's parameters stop at 0, air debt shown as rest (MIRROR.md).
    table = {"BreatherLung": ("lung", 2.5, 0), "BreatherThorax": ("thorax", 1, 0), "BreatherAbdomen": ("abdomen", 1, 0),
             "BreatherNeck": ("neck", 0.1, 0), "BreatherNostril": ("nostril", 1, -1), "BreatherMouth": ("mouth", 1, -1),
             "BreatherJaw": ("jaw", 1, -1), "FT/v2/JawOpen": ("jaw", 1, -1)}
    shapes = [e for e in facts["tables"]["parameters"] if "weights" in e]
    assert [e["to"] for e in shapes] == ["FT/v2/MouthClosed", "FT/v2/LipFunnel", "FT/v2/LipPucker",
                                         "FT/v2/MouthStretchLeft", "FT/v2/MouthStretchRight", "FT/v2/LipSuckLower"]
    for values, messages in matched(mirrored, "vrchat"):
        names = [*table, *(e["to"] for e in shapes)]
        assert [m.address for m in messages] == [VRCHAT_PARAMETERS + name for name in names]
        for m, (value, scale, least) in zip(messages, table.values(), strict=False):
            (x,) = m.params
            assert least <= x <= 1 and x == pytest.approx(clip(values[value] * scale, least, 1), abs=F32)
        got = {m.address.removeprefix(VRCHAT_PARAMETERS): m.params[0] for m in messages}
        assert_mouth_shapes(shapes, got, values)


@pytest.mark.parametrize("client", ["vmc:arkit", "values:arkit"])
def test_the_arkit_table_drives_arkit_blendshapes(mirrored, client, facts):
    table = {"jawOpen": ("jaw", 1), "noseSneerLeft": ("nostril", 1), "noseSneerRight": ("nostril", 1),
             "cheekPuff": ("lung", 0.5)}
    shapes = [e for e in facts["tables"]["arkit"] if "weights" in e]
    names = [*table, *(e["to"] for e in shapes)]
    assert set(names) <= set(ARKIT_BLENDSHAPES)
    for values, messages in matched(mirrored, client):
        if client == "vmc:arkit":
            blends = [m for m in messages if m.address == VMC_BLEND_VAL]
            assert [m.params[0] for m in blends] == names
            assert [m.address for m in messages[len(blends):]] == [VMC_BLEND_APPLY, VMC_BONE_POS, VMC_BONE_POS], \
                "the bones stay the default ones"
            got = dict(m.params for m in blends)
        else:
            assert [m.address for m in messages] == [f"/breather/e2e/{name}" for name in names]
            got = {m.address.removeprefix("/breather/e2e/"): m.params[0] for m in messages}
        want = [clip(values[value] * scale, 0, 1) for value, scale in table.values()]
        assert [got[name] for name in table] == pytest.approx(want, abs=F32)
        assert_mouth_shapes(shapes, got, values)
