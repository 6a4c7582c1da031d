"""The OSCQuery address space of one character's mirror client: what that client receives.

sclang describes a published client (``BreatherOSCQuery.sc`` writes it as JSON): the
character's name, the client's format, its complete mapping tables (``BreatherMapping``,
every default filled in) and the range and unit of each of the seven values
(``BreatherMapping.valueSpecs``). ``Description.from_json`` checks that description and
``build_tree`` turns it into OSCQuery nodes (the Vidvox OSCQuery proposal's attributes):
containers with ``FULL_PATH``, ``CONTENTS``, ``ACCESS`` 0 and a ``DESCRIPTION``; methods with
``FULL_PATH``, ``TYPE`` (an OSC type tag string), ``ACCESS`` 1 (the value can be read, not
set: the character only sends), ``RANGE`` and ``UNIT`` (one per argument), ``DESCRIPTION``.
The addresses and type tags come from ``breather.protocol`` (the facts both sides share);
the ranges from the description: an entry's value × scale + offset over the value's range,
held within the entry's min and max, as the mirror sends it. ``VALUE`` is not part of the
tree: ``with_values`` adds the latest message received at each method, and gives a method
that has received none yet ``ACCESS`` 0 (the proposal's "no value associated") in place of 1,
keeping its ``TYPE``, ``RANGE`` and ``UNIT``: a readable method always has a ``VALUE``, which
strict clients require (python-oscquery refuses a readable node without one), and the tree
says nothing that has not been sent.

Nothing here does I/O; ``tests/python/test_oscquery_tree.py`` checks it on descriptions
made by hand, and the end-to-end test on one that sclang wrote.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

from breather.clients.mirror import NAME
from breather.protocol import (
    MIRROR_CUT,
    MIRROR_EVENTS,
    MIRROR_FORMAT_EVENTS,
    MIRROR_FORMATS,
    MIRROR_FRAME,
    MIRROR_INTERRUPTED,
    MIRROR_VALUES,
    VISEMES,
    VMC_BLEND_APPLY,
    VMC_BLEND_VAL,
    VMC_BONE_POS,
    VRCHAT_PARAMETERS,
    State,
    mirror_address,
)

# OSCQuery's ACCESS: 0 no value, 1 the value may be read (a method the character sends).
NO_VALUE, READ_ONLY = 0, 1
# Units from the OSCQuery proposal's list (units.txt): a bone's position is in metres, its
# turn a unit quaternion; the time fields are seconds.
METRES, QUATERNION, SECONDS = "distance.m", "orientation.quaternion", "time.second"
MAX_ENTRIES = 256  # entries of one table (the default tables have under ten)

Node = dict[str, Any]


class DescriptionError(ValueError):
    """A description that is not one: the message says what is wrong."""


@dataclass(frozen=True)
class Span:
    """A range of numbers; either end may be open (None)."""

    low: float | None
    high: float | None

    def as_range(self) -> dict[str, float] | None:
        """OSCQuery's RANGE of one argument; None (null) when both ends are open."""
        found = {key: value for key, value in (("MIN", self.low), ("MAX", self.high)) if value is not None}
        return found or None

    def scaled(self, scale: float, offset: float) -> Span:
        ends = [None if x is None else x * scale + offset for x in (self.low, self.high)]
        if scale < 0:
            ends.reverse()
        return Span(*ends)

    def held(self, low: float | None, high: float | None) -> Span:
        """This range held within low..high (None: open), as the mirror clips."""
        lo = self.low if low is None else low if self.low is None else max(self.low, low)
        hi = self.high if high is None else high if self.high is None else min(self.high, high)
        return Span(lo, hi)

    def plus(self, other: Span) -> Span:
        """The range of a sum of one number of each range."""
        lo = None if self.low is None or other.low is None else self.low + other.low
        hi = None if self.high is None or other.high is None else self.high + other.high
        return Span(lo, hi)

    def times(self, other: Span) -> Span:
        """The range of a product of one number of each range (closed ranges only)."""
        if None in (self.low, self.high, other.low, other.high):
            return Span(None, None)
        ends = [a * b for a in (self.low, self.high) for b in (other.low, other.high)]  # type: ignore[operator]
        return Span(min(ends), max(ends))

    def joined(self, other: Span) -> Span:
        lo = None if self.low is None or other.low is None else min(self.low, other.low)
        hi = None if self.high is None or other.high is None else max(self.high, other.high)
        return Span(lo, hi)


@dataclass(frozen=True)
class ValueSpec:
    """The range and unit of one of the seven values."""

    span: Span
    unit: str  # "" when it has none


@dataclass(frozen=True)
class Description:
    """What sclang says of one published client."""

    name: str
    format: str
    osc_port: int  # where the character's sclang listens (HOST_INFO's OSC_PORT)
    rate: float
    values: dict[str, ValueSpec]
    tables: dict[str, list[dict[str, Any]]]

    @classmethod
    def from_json(cls, text: str) -> Description:
        try:
            data = json.loads(text)
        except json.JSONDecodeError as error:
            raise DescriptionError(f"the description is not JSON: {error}") from None
        return cls.from_data(data)

    @classmethod
    def from_data(cls, data: Any) -> Description:
        if not isinstance(data, dict):
            raise DescriptionError("the description is a JSON object")
        name = _string(data, "name")
        if not NAME.fullmatch(name):
            raise DescriptionError(f"name {name[:70]!r} is not a character's name")
        format_ = _string(data, "format")
        if format_ not in MIRROR_FORMATS:
            raise DescriptionError(f"format {format_[:40]!r} is not one of {', '.join(MIRROR_FORMATS)}")
        port = data.get("oscPort")
        if isinstance(port, bool) or not isinstance(port, int) or not 0 < port < 65536:
            raise DescriptionError(f"oscPort must be a port, 1..65535, not {port!r:.40}")
        rate = _number(data, "rate", "the description")
        values = data.get("values")
        if not isinstance(values, dict) or sorted(values) != sorted(MIRROR_VALUES):
            raise DescriptionError(f"values must give the range of each of {', '.join(MIRROR_VALUES)}")
        specs = {key: _spec(values[key], key) for key in MIRROR_VALUES}
        tables = data.get("tables")
        if not isinstance(tables, dict):
            raise DescriptionError("tables must be an object of tables")
        checked = {}
        for table, entries in tables.items():
            if not isinstance(entries, list) or len(entries) > MAX_ENTRIES:
                raise DescriptionError(f"table {str(table)[:40]!r} is a list of at most {MAX_ENTRIES} entries")
            checked[str(table)] = [_entry(entry, f"entry {i} of table {str(table)[:40]!r}")
                                   for i, entry in enumerate(entries)]
        return cls(name, format_, port, rate, specs, checked)


def _string(data: dict[str, Any], key: str) -> str:
    value = data.get(key)
    if not isinstance(value, str) or not value:
        raise DescriptionError(f"{key} must be a string")
    return value


def _number(data: dict[str, Any], key: str, where: str, open_end: bool = False) -> float:
    value = data.get(key)
    if value is None and open_end:
        return math.nan  # an open end (JSON has no infinity)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise DescriptionError(f"{where}: {key} must be a finite number, not {value!r:.40}")
    return float(value)


def _end(data: dict[str, Any], key: str, where: str) -> float | None:
    value = _number(data, key, where, open_end=True)
    return None if math.isnan(value) else value


def _spec(data: Any, key: str) -> ValueSpec:
    if not isinstance(data, dict):
        raise DescriptionError(f"the range of {key} is an object of min, max and unit")
    unit = data.get("unit", "")
    if not isinstance(unit, str):
        raise DescriptionError(f"the unit of {key} is a string")
    return ValueSpec(Span(_end(data, "min", key), _end(data, "max", key)), unit)


def _entry(data: Any, where: str) -> dict[str, Any]:
    if not isinstance(data, dict):
        raise DescriptionError(f"{where} is an object")
    source, target, weights = data.get("from"), data.get("to"), data.get("weights")
    if source not in MIRROR_VALUES and not (source is None and weights is not None):
        raise DescriptionError(f"{where}: from must be one of {', '.join(MIRROR_VALUES)}")
    if not isinstance(target, str) or not target or len(target) > 256:
        raise DescriptionError(f"{where}: to must be a name")
    entry: dict[str, Any] = {"from": source, "to": target}
    if weights is not None:  # a mouth shape, weighted from the visemes (BreatherMapping)
        if not isinstance(weights, list) or len(weights) != len(VISEMES):
            raise DescriptionError(f"{where}: weights are {len(VISEMES)} numbers, one a viseme")
        entry["weights"] = [_number({"weight": w}, "weight", where) for w in weights]
    if "degrees" in data:  # a bone
        entry["degrees"] = _number(data, "degrees", where)
        for key in ("axis", "rest", "rise"):
            vector = data.get(key)
            if not isinstance(vector, list) or len(vector) != 3:
                raise DescriptionError(f"{where}: {key} is three numbers")
            entry[key] = [_number({key: x}, key, where) for x in vector]
    else:
        entry["scale"] = _number(data, "scale", where)
        entry["offset"] = _number(data, "offset", where)
        entry["min"] = _end(data, "min", where)
        entry["max"] = _end(data, "max", where)
    return entry


# --- the tree ----------------------------------------------------------------------------

def _method(path: str, types: str, ranges: list[dict[str, Any] | None], units: list[str | None], text: str) -> Node:
    node: Node = {"FULL_PATH": path, "ACCESS": READ_ONLY, "DESCRIPTION": text}
    if types:
        node["TYPE"] = types
        node["RANGE"] = ranges
        node["UNIT"] = units
    else:
        node["ACCESS"] = NO_VALUE
    return node


def _insert(root: Node, leaf: Node) -> None:
    """Put a method into the tree, making the containers on its way."""
    parts = leaf["FULL_PATH"].strip("/").split("/")
    node = root
    for depth, part in enumerate(parts[:-1]):
        node = node.setdefault("CONTENTS", {}).setdefault(part, {
            "FULL_PATH": "/" + "/".join(parts[:depth + 1]), "ACCESS": NO_VALUE, "CONTENTS": {}})
    node.setdefault("CONTENTS", {})[parts[-1]] = leaf


def _entry_span(entry: dict[str, Any], values: dict[str, ValueSpec]) -> Span:
    """What an entry sends: its value × scale + offset over the value's range, held in min..max;
    a mouth shape's value is its blended weight (within its weights' range), times the value
    it is `from` if any."""
    span = values[entry["from"]].span if entry["from"] is not None else Span(1.0, 1.0)
    if "weights" in entry:
        span = span.times(Span(min(0.0, *entry["weights"]), max(0.0, *entry["weights"])))
    return span.scaled(entry["scale"], entry["offset"]).held(entry["min"], entry["max"])


def _unit(spec: ValueSpec) -> str | None:
    return spec.unit or None


def _entry_unit(entry: dict[str, Any], values: dict[str, ValueSpec]) -> str | None:
    """The value's unit when the entry sends it as it is; none (null) once scaled."""
    plain = entry["scale"] == 1 and entry["offset"] == 0 and "weights" not in entry and entry["from"] is not None
    return _unit(values[entry["from"]]) if plain else None


def _field_range(name: str, kind: str, values: dict[str, ValueSpec]) -> tuple[dict[str, Any] | None, str | None]:
    """RANGE and UNIT of one field of a breather-format message of this kind (null: none)."""
    if kind == "frame" and name in values:
        if name == "state":  # its code
            return {"VALS": [state.value for state in State]}, _unit(values[name])
        return values[name].span.as_range(), _unit(values[name])
    if name == "state":  # the state event: its label
        return {"VALS": [state.label for state in State]}, None
    if name in ("time", "duration"):
        return None, SECONDS
    if name == "counter":
        return {"MIN": 1}, None
    return None, None


def _fields_method(path: str, kind: str, fields: tuple[tuple[str, str], ...], values: dict[str, ValueSpec],
                   text: str) -> Node:
    ranges, units = zip(*(_field_range(name, kind, values) for name, _ in fields), strict=True)
    names = " ".join(name for name, _ in fields)
    return _method(path, "".join(t for _, t in fields), list(ranges), list(units), f"{text} ({names})")


def _events(d: Description) -> list[Node]:
    fields = {**MIRROR_EVENTS, "interrupted": MIRROR_INTERRUPTED, "cut": MIRROR_CUT}
    texts = {"state": "the breathing state, at its time", "group": "a breath group's subtitle, when its speech starts",
             "status": "the character's status", "interrupted": "what `interrupt` left unspoken of a text",
             "cut": "what a lost server cut of a text, spoken again after the boot"}
    return [_fields_method(mirror_address(d.name, kind), kind, fields[kind], d.values, texts[kind])
            for kind in MIRROR_FORMAT_EVENTS[d.format]]


def _breather(d: Description) -> list[Node]:
    frame = _fields_method(mirror_address(d.name, "frame"), "frame", MIRROR_FRAME, d.values,
                           f"a frame, {d.rate:g} a second, at the time its values are heard")
    return [frame, *_events(d)]


def _scalars(d: Description, table: str, address: Any, text: str) -> list[Node]:
    return [_method(address(e["to"]), "f", [_entry_span(e, d.values).as_range()], [_entry_unit(e, d.values)],
                    f"{text}: {e['from']}" + (f" × {e['scale']:g}" if e["scale"] != 1 else "")
                    + (f" + {e['offset']:g}" if e["offset"] else ""))
            for e in d.tables.get(table, [])]


def _vmc(d: Description) -> list[Node]:
    blend = d.tables.get("blend", [])
    nodes = []
    if blend:
        span = _entry_span(blend[0], d.values)
        for entry in blend[1:]:
            span = span.joined(_entry_span(entry, d.values))
        names = list(dict.fromkeys(e["to"] for e in blend))
        nodes.append(_method(VMC_BLEND_VAL, "sf", [{"VALS": names}, span.as_range()], [None, None],
                             "one blendshape of each frame: " + ", ".join(
                                 f"{e['to']} from {e['from']}" for e in blend)))
    nodes.append(_method(VMC_BLEND_APPLY, "", [], [], "after the blendshapes of each frame"))
    bones = _bones(d)
    if bones:
        positions = list(bones.values())
        spans = positions[0]
        for position in positions[1:]:
            spans = [a.joined(b) for a, b in zip(spans, position, strict=True)]
        nodes.append(_method(VMC_BONE_POS, "s" + "f" * 7,
                             [{"VALS": list(bones)}, *(s.as_range() for s in spans), *[{"MIN": -1, "MAX": 1}] * 4],
                             [None, *[METRES] * 3, *[QUATERNION] * 4],
                             "a bone of each frame (Unity's HumanBodyBones), its position and a unit quaternion"))
    return nodes


def _bones(d: Description) -> dict[str, list[Span]]:
    """Each bone's position range per axis: rest + Σ value × rise over its entries."""
    found: dict[str, list[Span]] = {}
    for e in d.tables.get("bones", []):
        value = d.values[e["from"]].span
        position = found.setdefault(e["to"], [Span(r, r) for r in e["rest"]])
        for k, rise in enumerate(e["rise"]):
            position[k] = position[k].plus(value.scaled(rise, 0))
    return found


def methods(d: Description) -> list[Node]:
    """The methods a client of this description receives, in the order they come."""
    if d.format == "breather":
        return _breather(d)
    if d.format == "values":
        return _scalars(d, "values", lambda to: mirror_address(d.name, to), "a value of each frame") + _events(d)
    if d.format == "vmc":
        return _vmc(d)
    return _scalars(d, "parameters", lambda to: VRCHAT_PARAMETERS + to, "an avatar parameter of each frame")


def event_paths(d: Description) -> frozenset[str]:
    """The methods whose every message counts (events); each message of the others supersedes the last."""
    return frozenset(mirror_address(d.name, kind) for kind in MIRROR_FORMAT_EVENTS[d.format])


def build_tree(d: Description) -> Node:
    """The whole address space, from its root container."""
    root: Node = {"FULL_PATH": "/", "ACCESS": NO_VALUE, "CONTENTS": {},
                  "DESCRIPTION": f"Breather {d.name}: what a client in the {d.format} format receives"}
    for leaf in methods(d):
        _insert(root, leaf)
    return root


def with_values(node: Node, latest: dict[str, list[Any]]) -> Node:
    """A copy of a node and those under it, each method with the latest arguments received at its
    address (``latest``) as its VALUE, or ACCESS 0 while it has received none."""
    copy = {key: value for key, value in node.items() if key != "CONTENTS"}
    if "TYPE" in node:
        value = latest.get(node["FULL_PATH"])
        if value is None:
            copy["ACCESS"] = NO_VALUE
        else:
            copy["VALUE"] = value
    if "CONTENTS" in node:
        copy["CONTENTS"] = {name: with_values(child, latest) for name, child in node["CONTENTS"].items()}
    return copy


def find(root: Node, path: str) -> Node | None:
    """The node at an address (``/`` is the root; a trailing ``/`` is allowed), or None."""
    if not path.startswith("/"):
        return None
    parts = path[1:].removesuffix("/").split("/") if path != "/" else []
    node = root
    for part in parts:
        node = node.get("CONTENTS", {}).get(part)
        if node is None:
            return None
    return node


__all__ = ["Description", "DescriptionError", "Node", "Span", "ValueSpec", "build_tree", "event_paths", "find",
           "methods", "with_values"]
