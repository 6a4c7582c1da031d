"""The OSCQuery tree of a mirror client (breather.clients.oscquery_tree) and the server's answers
(breather.clients.oscquery.OSCQueryServer), on descriptions made here, with no sockets."""

from __future__ import annotations

import http
import json

import pytest
from pythonosc.osc_bundle_builder import OscBundleBuilder
from pythonosc.osc_message_builder import OscMessageBuilder

from breather.clients.oscquery import ATTRIBUTES, OSCQueryServer
from breather.clients.oscquery_tree import Description, DescriptionError, build_tree, find, methods
from breather.protocol import (
    MIRROR_FORMAT_EVENTS,
    MIRROR_FRAME,
    MIRROR_VALUES,
    VMC_BLEND_APPLY,
    VMC_BLEND_VAL,
    VMC_BONE_POS,
    VRCHAT_PARAMETERS,
    mirror_address,
)

LUNG = (-0.05, 0.4)
SPECS = {name: {"min": 0, "max": 1, "unit": ""} for name in MIRROR_VALUES}
SPECS["lung"] = {"min": LUNG[0], "max": LUNG[1], "unit": ""}
SPECS["neck"] = {"min": -3.75, "max": 30, "unit": "angle.degree"}
SCLANG_PORT = 57120


def entry(source, to, scale=1.0, offset=0.0, low=None, high=None):
    return {"from": source, "to": to, "scale": scale, "offset": offset, "min": low, "max": high}


def bone(source, to, degrees, rise=(0, 0, 0), rest=(0, 0, 0)):
    return {"from": source, "to": to, "axis": [1, 0, 0], "degrees": degrees, "rest": list(rest), "rise": list(rise)}


def described(format_, tables=None, name="ada"):
    return Description.from_data({"name": name, "format": format_, "oscPort": SCLANG_PORT, "rate": 60,
                                  "values": SPECS, "tables": tables or {}})


def by_path(description):
    return {node["FULL_PATH"]: node for node in methods(description)}


def test_values_format_has_one_method_per_entry_with_its_scaled_range():
    d = described("values", {"values": [entry(v, v) for v in MIRROR_VALUES]
                             + [entry("lung", "breath", scale=2.5, low=0, high=1), entry("neck", "tilt", scale=-0.1)]})
    nodes = by_path(d)
    for value in MIRROR_VALUES:
        node = nodes[mirror_address("ada", value)]
        assert node["TYPE"] == "f" and node["ACCESS"] == 1
        assert node["RANGE"] == [{"MIN": SPECS[value]["min"], "MAX": SPECS[value]["max"]}]
        assert node["UNIT"] == [SPECS[value]["unit"] or None]
    # lung × 2.5 is -0.125 .. 1, held in 0..1; the neck × -0.1 turns its range round, and loses its unit.
    assert nodes["/breather/ada/breath"]["RANGE"] == [{"MIN": 0, "MAX": 1}]
    assert nodes["/breather/ada/tilt"]["RANGE"] == [{"MIN": pytest.approx(-3.0), "MAX": pytest.approx(0.375)}]
    assert nodes["/breather/ada/tilt"]["UNIT"] == [None]
    events = [path for path in nodes if path.rsplit("/", 1)[1] in MIRROR_FORMAT_EVENTS["values"]]
    assert sorted(p.rsplit("/", 1)[1] for p in events) == sorted(MIRROR_FORMAT_EVENTS["values"])


def test_breather_format_describes_the_frame_field_by_field():
    nodes = by_path(described("breather"))
    frame = nodes[mirror_address("ada", "frame")]
    assert frame["TYPE"] == "".join(t for _, t in MIRROR_FRAME)
    assert len(frame["RANGE"]) == len(frame["UNIT"]) == len(MIRROR_FRAME)
    lung = [name for name, _ in MIRROR_FRAME].index("lung")
    assert frame["RANGE"][lung] == {"MIN": LUNG[0], "MAX": LUNG[1]}
    assert frame["UNIT"][[name for name, _ in MIRROR_FRAME].index("neck")] == "angle.degree"
    assert frame["UNIT"][1] == "time.second"
    assert frame["RANGE"][[name for name, _ in MIRROR_FRAME].index("state")] == {"VALS": [0, 1, 2, 3]}
    state = nodes[mirror_address("ada", "state")]
    assert state["TYPE"] == "sf" and state["RANGE"][0]["VALS"] == ["idle", "inspiration", "expiration", "hold"]
    assert sorted(p.rsplit("/", 1)[1] for p in nodes if p != frame["FULL_PATH"]) == \
        sorted(MIRROR_FORMAT_EVENTS["breather"])


def test_vmc_format_names_its_blendshapes_and_bones():
    d = described("vmc", {"blend": [entry("mouth", "A", low=0, high=1), entry("lung", "Breath", 2.5, low=0, high=1)],
                          "bones": [bone("thorax", "Chest", -2, rise=(0, 0.01, 0)), bone("neck", "Neck", -1)]})
    nodes = by_path(d)
    blend = nodes[VMC_BLEND_VAL]
    assert blend["TYPE"] == "sf" and blend["RANGE"] == [{"VALS": ["A", "Breath"]}, {"MIN": 0, "MAX": 1}]
    assert nodes[VMC_BLEND_APPLY]["ACCESS"] == 0 and "TYPE" not in nodes[VMC_BLEND_APPLY]
    bones = nodes[VMC_BONE_POS]
    assert bones["TYPE"] == "s" + "f" * 7 and bones["RANGE"][0] == {"VALS": ["Chest", "Neck"]}
    # The chest rises 1 cm a unit of thorax (0..1); the neck does not move: y spans 0 .. 0.01.
    assert bones["RANGE"][2] == {"MIN": 0, "MAX": pytest.approx(0.01)}
    assert bones["RANGE"][4:] == [{"MIN": -1, "MAX": 1}] * 4
    assert bones["UNIT"] == [None, "distance.m", "distance.m", "distance.m"] + ["orientation.quaternion"] * 4


def test_vrchat_format_sends_parameters_within_minus_one_to_one():
    d = described("vrchat", {"parameters": [entry("lung", "BreatherLung", 2.5, low=-1, high=1),
                                            entry("neck", "BreatherNeck", 0.1, low=-1, high=1)]})
    nodes = by_path(d)
    assert set(nodes) == {VRCHAT_PARAMETERS + "BreatherLung", VRCHAT_PARAMETERS + "BreatherNeck"}
    assert nodes[VRCHAT_PARAMETERS + "BreatherLung"]["RANGE"] == [{"MIN": -0.125, "MAX": 1}]
    assert nodes[VRCHAT_PARAMETERS + "BreatherNeck"]["RANGE"] == [{"MIN": pytest.approx(-0.375), "MAX": 1}]


def test_the_tree_has_containers_down_to_each_method():
    tree = build_tree(described("vrchat", {"parameters": [entry("mouth", "M", low=-1, high=1)]}))
    assert tree["FULL_PATH"] == "/" and tree["ACCESS"] == 0
    avatar = tree["CONTENTS"]["avatar"]
    assert avatar["FULL_PATH"] == "/avatar" and avatar["CONTENTS"]["parameters"]["FULL_PATH"] == "/avatar/parameters"
    assert (find(tree, "/avatar/parameters/M") or {}).get("TYPE") == "f"
    assert find(tree, "/avatar/parameters/") is find(tree, "/avatar/parameters")
    assert find(tree, "/avatar/nothing") is None and find(tree, "avatar") is None and find(tree, "//avatar") is None


@pytest.mark.parametrize("change, complaint", [
    ({"name": "a b"}, "name"), ({"format": "midi"}, "format"), ({"oscPort": 70000}, "oscPort"),
    ({"oscPort": True}, "oscPort"), ({"rate": "fast"}, "rate"), ({"values": {"lung": {}}}, "values"),
    ({"tables": {"values": [{"from": "liver", "to": "x"}]}}, "from"),
    ({"tables": {"values": [entry("lung", "x") | {"scale": "big"}]}}, "scale"),
    ({"tables": {"bones": [bone("neck", "Neck", -1) | {"rise": [0, 1]}]}}, "rise"),
])
def test_a_bad_description_is_refused_with_what_is_wrong(change, complaint):
    data = {"name": "ada", "format": "values", "oscPort": SCLANG_PORT, "rate": 60, "values": SPECS, "tables": {}}
    with pytest.raises(DescriptionError, match=complaint):
        Description.from_data(data | change)
    with pytest.raises(DescriptionError, match="JSON"):
        Description.from_json("{nope")


# --- the server's answers ------------------------------------------------------------------

def server(format_="values", tables=None):
    d = described(format_, tables or {"values": [entry(v, v) for v in MIRROR_VALUES]})
    return OSCQueryServer(d, "127.0.0.1", 9999, advertise=False)


def frame_datagram(values, tag=1767225600.25):
    bundle = OscBundleBuilder(tag)
    for name, value in values.items():
        message = OscMessageBuilder(mirror_address("ada", name))
        message.add_arg(value, "f")
        bundle.add_content(message.build())
    return bundle.build().dgram


def test_value_is_the_latest_message_from_the_characters_sclang():
    s = server()
    assert "VALUE" not in s.answer("/breather/ada/lung")[1]
    assert s.answer("/breather/ada/lung?VALUE")[0] == http.HTTPStatus.NO_CONTENT
    s.take(frame_datagram({"lung": 0.25, "mouth": 0.5}), ("127.0.0.1", SCLANG_PORT))
    s.take(frame_datagram({"lung": 0.125}), ("127.0.0.1", SCLANG_PORT))
    assert s.answer("/breather/ada/lung?VALUE") == (http.HTTPStatus.OK, {"VALUE": [0.125]})
    assert s.answer("/breather/ada/mouth")[1]["VALUE"] == [0.5]
    assert s.answer("/")[1]["CONTENTS"]["breather"]["CONTENTS"]["ada"]["CONTENTS"]["lung"]["VALUE"] == [0.125]
    # Another process, or the wrong types, change nothing.
    s.take(frame_datagram({"lung": 0.375}), ("127.0.0.1", SCLANG_PORT + 1))
    bad = OscMessageBuilder("/breather/ada/lung")
    bad.add_arg("high", "s")
    s.take(bad.build().dgram, ("127.0.0.1", SCLANG_PORT))
    s.take(b"not osc at all", ("127.0.0.1", SCLANG_PORT))
    assert s.answer("/breather/ada/lung?VALUE")[1] == {"VALUE": [0.125]}
    assert s.complaints.count == 3


def test_unknown_paths_and_attributes_are_refused_with_a_message():
    s = server()
    status, message = s.answer("/breather/ada/liver")
    assert status == http.HTTPStatus.NOT_FOUND and "/breather/ada/liver" in message
    status, message = s.answer("/breather/ada/lung?COLOUR")
    assert status == http.HTTPStatus.BAD_REQUEST and "COLOUR" in message and "RANGE" in message
    for attribute in ATTRIBUTES:
        status, body = s.answer(f"/breather/ada/lung?{attribute}")
        assert status in (http.HTTPStatus.OK, http.HTTPStatus.NO_CONTENT)
    assert s.answer("/breather/ada/lung?RANGE")[1] == {"RANGE": [{"MIN": LUNG[0], "MAX": LUNG[1]}]}
    assert s.answer("/breather?TYPE")[0] == http.HTTPStatus.NO_CONTENT  # a container has none


def test_host_info_names_the_character_and_its_sclang():
    status, info = server().answer("/?HOST_INFO")
    assert status == http.HTTPStatus.OK
    assert info["NAME"] == "Breather ada" and info["OSC_PORT"] == SCLANG_PORT
    assert info["OSC_IP"] == "127.0.0.1" and info["OSC_TRANSPORT"] == "UDP"
    assert info["EXTENSIONS"]["VALUE"] and info["EXTENSIONS"]["LISTEN"]
    json.dumps(info, allow_nan=False)


# --- a strict client: python-oscquery ------------------------------------------------------

TABLES = {
    "breather": {},
    "values": {"values": [entry(v, v) for v in MIRROR_VALUES]},
    "vmc": {"blend": [entry("mouth", "A", low=0, high=1)], "bones": [bone("thorax", "Chest", -2, rise=(0, 0.01, 0))]},
    "vrchat": {"parameters": [entry("lung", "BreatherLung", low=-1, high=1)]},
}


def parsed(s, path="/"):
    """The answer to GET `path` as python-oscquery reads it (it raises on what it cannot read)."""
    from pythonoscquery.shared.osc_path_node import OSCPathNode

    status, body = s.answer(path)
    assert status == http.HTTPStatus.OK
    return OSCPathNode.from_json(json.loads(json.dumps(body, allow_nan=False)))


@pytest.mark.parametrize("format_", sorted(TABLES))
def test_python_oscquery_reads_the_tree_before_any_message(format_):
    s = server(format_, TABLES[format_])
    root = parsed(s)
    found = {node.full_path for node in root}
    assert set(s.methods) <= found, "every method is in the tree the library read"
    # A method that has received nothing has no value to read, and says so; its type stays.
    for path, method in s.methods.items():
        if "TYPE" in method:
            assert s.answer(path)[1]["ACCESS"] == 0 and s.answer(path)[1]["TYPE"] == method["TYPE"]


def test_python_oscquery_reads_the_latest_value_of_a_method_that_received_one():
    from pythonoscquery.shared.osc_access import OSCAccess

    s = server()
    s.take(frame_datagram({"lung": 0.25}), ("127.0.0.1", SCLANG_PORT))
    lung = parsed(s).find_subnode(mirror_address("ada", "lung"))
    assert lung is not None and lung.access is OSCAccess.READONLY_VALUE and lung.value == [0.25]
    mouth = parsed(s, mirror_address("ada", "mouth"))
    assert mouth.access is OSCAccess.NO_VALUE and mouth.value is None, "nothing received there yet"
    assert s.answer(mirror_address("ada", "lung") + "?ACCESS")[1] == {"ACCESS": 1}
