"""Key a Blender character's breathing from the keys of `breather keys --format json`.

    breather record --osc-port 9000 --out take.jsonl          # while the character speaks; Ctrl-C ends
    breather keys take.jsonl --fps 24 --format json --out take-keys.json
    blender rig.blend --python examples/blender_import_breath.py -- take-keys.json \\
        [--character ada] [--mesh Body] [--armature Armature] [--bone Neck] [--names default|arkit] [--start-frame 1] \\
        [--viseme-names visemes.json]

(`breather keys out/demo-frames.csv ...` works the same on a take of `breather render` or `make demo`.)
Or open this file in Blender's Text Editor, set ARGS below, and press Run Script.

What it keys, on the character's frames (one key per frame of the keys, linear):
- shape keys of the mesh (`--names default`): `Breath` <- lung / LUNG_TOP (0..1 over the lung's
  range), `Chest` <- thorax, `Belly` <- abdomen, `MouthOpen` <- mouth, `Nostrils` <- nostril;
  `--names arkit` keys ARKit's `jawOpen` <- mouth, `noseSneerLeft` and `noseSneerRight` <- nostril
  (and `Breath`), for ARKit- or MetaHuman-style faces. Make the shape keys your rig lacks
  (a `Breath` key: the chest and shoulders raised as at a full breath), or change MAPPINGS.
  Missing shape keys are skipped with a line; a key above 1 raises the slider's maximum.
- when the take carries the mouth (its keys have `jaw` and the visemes): `JawOpen` <- jaw (`--names arkit`:
  `jawOpen` <- the larger of mouth and jaw), and a shape key per Oculus viseme the take uses, by
  VISEME_SHAPE_KEYS (`viseme_sil`, `viseme_PP`, `viseme_FF`, `viseme_TH`, `viseme_DD`, `viseme_kk`,
  `viseme_CH`, `viseme_SS`, `viseme_nn`, `viseme_RR`, `viseme_aa`, `viseme_E`, `viseme_ih`, `viseme_oh`,
  `viseme_ou`: `viseme_` and the viseme's name): the key's viseme at 1 - visemeBlend, the one it blends into
  at visemeBlend, the others at 0. `--viseme-names FILE.json` (a JSON object of viseme names and shape key
  names, e.g. `{"aa": "vrc.v_aa"}`) renames some or all of them.
- the pose bone `--bone` (default `Neck`): its rotation about its own X axis <- the neck pitch,
  in radians (NECK_SIGN turns it the other way for a rig whose X points the other way);
- a timeline marker at each breath group, named by its first words.
The scene's frame rate and range are set to the keys'.

The conversion is `plan()`, a pure function with no Blender in it:
tests/python/test_blender_example.py checks it without Blender. Only `apply()` needs bpy.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass, field
from typing import Any

try:
    import bpy  # type: ignore[import-not-found]  # only inside Blender
except ImportError:
    bpy = None

ARGS: list[str] = []  # for the Text Editor: e.g. ["/path/to/take-keys.json", "--mesh", "Body"]
# The lung's value at the largest breath (share of vital capacity above rest): BreathPlanner.volumeRange[1],
# the top of the viewer's bar (tests/python/test_protocol_sc.py holds the three together).
LUNG_TOP = 0.4
NECK_SIGN = 1.0
# shape key -> (value of the keys, scale)
MAPPINGS: dict[str, dict[str, tuple[str, float]]] = {
    "default": {"Breath": ("lung", 1 / LUNG_TOP), "Chest": ("thorax", 1.0), "Belly": ("abdomen", 1.0),
                "MouthOpen": ("mouth", 1.0), "Nostrils": ("nostril", 1.0), "JawOpen": ("jaw", 1.0)},
    "arkit": {"Breath": ("lung", 1 / LUNG_TOP), "jawOpen": ("opening", 1.0), "noseSneerLeft": ("nostril", 1.0),
              "noseSneerRight": ("nostril", 1.0)},
}
# A mapping's value that the keys do not carry (jaw: a take from before the mouth) is not keyed;
# "opening" is the larger of the breath's mouth and the jaw (the mouth alone without a jaw).
OPENING = "opening"
# Oculus viseme (the keys' "visemes" list names them) -> shape key; --viseme-names overrides entries.
VISEME_SHAPE_KEYS: dict[str, str] = {name: f"viseme_{name}" for name in (
    "sil", "PP", "FF", "TH", "DD", "kk", "CH", "SS", "nn", "RR", "aa", "E", "ih", "oh", "ou")}


@dataclass
class Plan:
    """What to key: (frame, value) pairs per shape key, (frame, radians) for the neck bone,
    (frame, name) markers, and the scene's frame rate and range."""

    fps: float
    first: int
    last: int
    shape_keys: dict[str, list[tuple[int, float]]] = field(default_factory=dict)
    neck: list[tuple[int, float]] = field(default_factory=list)
    markers: list[tuple[int, str]] = field(default_factory=list)


def value_of(key: dict[str, Any], value: str) -> float | None:
    """A key's value for a mapping (OPENING: the larger of mouth and jaw), or None when it has none."""
    if value == OPENING:
        return max(float(key["mouth"]), float(key.get("jaw", 0.0)))
    return float(key[value]) if value in key else None


def viseme_weights(keys: list[dict[str, Any]], visemes: list[str]) -> dict[str, list[float]]:
    """The weight of each viseme the keys use, key by key: 1 - visemeBlend for the key's viseme,
    visemeBlend for the one it blends into (1 when the two are one), 0 for the others."""
    used = sorted({key[field] for key in keys for field in ("viseme", "visemeNext")})
    weights: dict[str, list[float]] = {visemes[index]: [] for index in used}
    for key in keys:
        for index in used:
            weight = (1 - key["visemeBlend"]) * (key["viseme"] == index) + key["visemeBlend"] * (
                key["visemeNext"] == index)
            weights[visemes[index]].append(round(weight, 6))
    return weights


def plan(document: dict[str, Any], character: str | None = None, names: str = "default",
         start_frame: int = 1, viseme_names: dict[str, str] | None = None) -> Plan:
    """The keys of one character (the only one, or `character`), as Blender frames from `start_frame`;
    the visemes' shape keys named by VISEME_SHAPE_KEYS with `viseme_names` over it."""
    if document.get("format") != "breather-keys":
        raise ValueError("not the output of `breather keys --format json`")
    characters = document.get("characters") or {}
    if character is None:
        if len(characters) != 1:
            raise ValueError(f"the keys hold {len(characters)} characters ({', '.join(characters)}): "
                             "name one with --character")
        character = next(iter(characters))
    if character not in characters:
        raise ValueError(f"no character {character!r} in the keys; there are {', '.join(characters)}")
    if names not in MAPPINGS:
        raise ValueError(f"unknown names {names!r}; use one of {', '.join(MAPPINGS)}")
    keys = characters[character]["keys"]
    if not keys:
        raise ValueError(f"{character} has no keys")
    offset = start_frame - keys[0]["frame"]
    result = Plan(float(document["fps"]), keys[0]["frame"] + offset, keys[-1]["frame"] + offset)
    for shape, (value, scale) in MAPPINGS[names].items():
        values = [value_of(key, value) for key in keys]
        if None not in values:
            result.shape_keys[shape] = [(key["frame"] + offset, round(float(v or 0) * scale, 6))
                                        for key, v in zip(keys, values, strict=True)]
    unknown = sorted(set(viseme_names or {}) - set(VISEME_SHAPE_KEYS))
    if unknown:
        raise ValueError(f"no viseme {unknown[0]!r}; the visemes are {' '.join(VISEME_SHAPE_KEYS)}")
    if "visemes" in document and "viseme" in keys[0]:
        table = {**VISEME_SHAPE_KEYS, **(viseme_names or {})}
        for viseme, weights in viseme_weights(keys, document["visemes"]).items():
            result.shape_keys[table[viseme]] = [(key["frame"] + offset, w)
                                                for key, w in zip(keys, weights, strict=True)]
    result.neck = [(key["frame"] + offset, round(NECK_SIGN * math.radians(key["neck"]), 6)) for key in keys]
    for group in characters[character].get("groups", []):
        words = " ".join(group["spoken"].split()[:6])
        result.markers.append((group["frame"] + offset, words[:60]))
    return result


def apply(todo: Plan, mesh: str, armature: str, bone: str) -> None:
    """Key the scene in Blender (needs bpy)."""
    if bpy is None:
        raise RuntimeError("apply() runs inside Blender only")
    scene = bpy.context.scene
    scene.render.fps = max(1, round(todo.fps))
    scene.render.fps_base = scene.render.fps / todo.fps
    scene.frame_start, scene.frame_end = todo.first, todo.last
    body = bpy.data.objects.get(mesh)
    blocks = body.data.shape_keys.key_blocks if body is not None and body.data.shape_keys else None
    if blocks is None:
        print(f"breath: no mesh {mesh!r} with shape keys: no shape keys keyed")
    for name, pairs in todo.shape_keys.items():
        block = blocks.get(name) if blocks is not None else None
        if block is None:
            if blocks is not None:
                print(f"breath: {mesh} has no shape key {name!r}: skipped")
            continue
        block.slider_max = max(1.0, max(v for _, v in pairs))
        for frame, value in pairs:
            block.value = value
            block.keyframe_insert("value", frame=frame)
    rig = bpy.data.objects.get(armature)
    if rig is None or rig.pose is None or bone not in rig.pose.bones:
        print(f"breath: no bone {bone!r} in an armature {armature!r}: the neck is not keyed")
    else:
        pose_bone = rig.pose.bones[bone]
        pose_bone.rotation_mode = "XYZ"
        for frame, angle in todo.neck:
            pose_bone.rotation_euler[0] = angle
            pose_bone.keyframe_insert("rotation_euler", index=0, frame=frame)
    for frame, name in todo.markers:
        scene.timeline_markers.new(name, frame=frame)
    print(f"breath: keyed frames {todo.first}..{todo.last} at {todo.fps:g} fps")


def main(argv: list[str]) -> None:
    parser = argparse.ArgumentParser(prog="blender_import_breath.py")
    parser.add_argument("keys", help="the JSON of `breather keys --format json`")
    parser.add_argument("--character", default=None, help="the character (default: the only one)")
    parser.add_argument("--mesh", default="Body", help="the mesh with the shape keys (default Body)")
    parser.add_argument("--armature", default="Armature", help="the armature (default Armature)")
    parser.add_argument("--bone", default="Neck", help="the neck's pose bone (default Neck)")
    parser.add_argument("--names", default="default", choices=list(MAPPINGS), help="shape key names")
    parser.add_argument("--start-frame", type=int, default=1, help="the Blender frame of the first key (default 1)")
    parser.add_argument("--viseme-names", default=None, metavar="FILE",
                        help="a JSON object of viseme names and shape key names over VISEME_SHAPE_KEYS (viseme_aa...)")
    args = parser.parse_args(argv)
    with open(args.keys, encoding="utf-8") as handle:
        document = json.load(handle)
    viseme_names = None
    if args.viseme_names:
        with open(args.viseme_names, encoding="utf-8") as handle:
            viseme_names = json.load(handle)
        if not isinstance(viseme_names, dict) or not all(isinstance(v, str) for v in viseme_names.values()):
            raise ValueError(f"{args.viseme_names}: not a JSON object of viseme names and shape key names")
    todo = plan(document, args.character, args.names, args.start_frame, viseme_names)
    if bpy is None:
        print(f"{args.keys}: {len(todo.neck)} keys from frame {todo.first} at {todo.fps:g} fps, "
              f"{len(todo.markers)} markers (run this inside Blender to key a rig)")
        return
    apply(todo, args.mesh, args.armature, args.bone)


if __name__ == "__main__":
    # Blender passes the script's own arguments after "--".
    main(ARGS or (sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]))
