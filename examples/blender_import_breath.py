"""Key a Blender character's breathing from the keys of `breather keys --format json`.

    breather record --osc-port 9000 --out take.jsonl          # while the character speaks; Ctrl-C ends
    breather keys take.jsonl --fps 24 --format json --out take-keys.json
    blender rig.blend --python examples/blender_import_breath.py -- take-keys.json \\
        [--character ada] [--mesh Body] [--armature Armature] [--bone Neck] [--names default|arkit] [--start-frame 1]

(`breather keys out/demo-frames.csv ...` works the same on a take of `breather render` or `make demo`.)
Or open this file in Blender's Text Editor, set ARGS below, and press Run Script.

What it keys, on the character's frames (one key per frame of the keys, linear):
- shape keys of the mesh (`--names default`): `Breath` <- lung / LUNG_TOP (0..1 over the lung's
  range), `Chest` <- thorax, `Belly` <- abdomen, `MouthOpen` <- mouth, `Nostrils` <- nostril;
  `--names arkit` keys ARKit's `jawOpen` <- mouth, `noseSneerLeft` and `noseSneerRight` <- nostril
  (and `Breath`), for ARKit- or MetaHuman-style faces. Make the shape keys your rig lacks
  (a `Breath` key: the chest and shoulders raised as at a full breath), or change MAPPINGS.
  Missing shape keys are skipped with a line; a key above 1 raises the slider's maximum.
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
                "MouthOpen": ("mouth", 1.0), "Nostrils": ("nostril", 1.0)},
    "arkit": {"Breath": ("lung", 1 / LUNG_TOP), "jawOpen": ("mouth", 1.0), "noseSneerLeft": ("nostril", 1.0),
              "noseSneerRight": ("nostril", 1.0)},
}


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


def plan(document: dict[str, Any], character: str | None = None, names: str = "default",
         start_frame: int = 1) -> Plan:
    """The keys of one character (the only one, or `character`), as Blender frames from `start_frame`."""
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
        result.shape_keys[shape] = [(key["frame"] + offset, round(key[value] * scale, 6)) for key in keys]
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
    args = parser.parse_args(argv)
    with open(args.keys, encoding="utf-8") as handle:
        document = json.load(handle)
    todo = plan(document, args.character, args.names, args.start_frame)
    if bpy is None:
        print(f"{args.keys}: {len(todo.neck)} keys from frame {todo.first} at {todo.fps:g} fps, "
              f"{len(todo.markers)} markers (run this inside Blender to key a rig)")
        return
    apply(todo, args.mesh, args.armature, args.bone)


if __name__ == "__main__":
    # Blender passes the script's own arguments after "--".
    main(ARGS or (sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]))
