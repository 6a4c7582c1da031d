"""examples/blender_import_breath.py without Blender: its pure conversion, from real keys."""

from __future__ import annotations

import importlib.util
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest
from test_keys import HEADER, frame_line

from breather.clients import keys

EXAMPLE = Path(__file__).parents[2] / "examples" / "blender_import_breath.py"


def load_example():
    spec = importlib.util.spec_from_file_location("blender_import_breath", EXAMPLE)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def example():
    return load_example()


@pytest.fixture
def document(tmp_path):
    lines = [HEADER] + [frame_line("ada", n, 100 + (n - 1) / 60, 0.004 * (n - 1), neck=0.5 * (n - 1) / 6,
                                   mouth=0.01 * (n - 1)) for n in range(1, 61)]
    lines.append(json.dumps({"kind": "group", "name": "ada", "tag": 100.5, "arrived": 100.3, "textId": "t",
                             "start": 0, "end": 40, "spoken": "The lighthouse keeper woke before dawn, as always.",
                             "time": 0.5, "duration": 2.0, "syllables": 12}))
    path = tmp_path / "take.jsonl"
    path.write_text("\n".join(lines) + "\n")
    return keys.keyframes(keys.read_take(path), fps=24)


def test_it_needs_no_blender(example):
    assert example.bpy is None


def test_the_plan_keys_shape_keys_and_the_neck_from_blender_frame_1(example, document):
    plan = example.plan(document)
    ada = document["characters"]["ada"]["keys"]
    assert (plan.fps, plan.first, plan.last) == (24.0, 1, 1 + ada[-1]["frame"])
    assert set(plan.shape_keys) == {"Breath", "Chest", "Belly", "MouthOpen", "Nostrils"}
    for shape in plan.shape_keys.values():
        assert [f for f, _ in shape] == [k["frame"] + 1 for k in ada]
    for (_, breath), (_, mouth), (_, angle), key in zip(plan.shape_keys["Breath"], plan.shape_keys["MouthOpen"],
                                                             plan.neck, ada, strict=True):
        assert breath == pytest.approx(key["lung"] / example.LUNG_TOP, abs=1e-5)
        assert mouth == pytest.approx(key["mouth"], abs=1e-6)
        assert angle == pytest.approx(math.radians(key["neck"]), abs=1e-6)
    assert plan.markers == [(1 + 12, "The lighthouse keeper woke before dawn,")]


def test_arkit_names_and_a_later_start(example, document):
    plan = example.plan(document, "ada", names="arkit", start_frame=101)
    assert set(plan.shape_keys) == {"Breath", "jawOpen", "noseSneerLeft", "noseSneerRight"}
    assert plan.first == 101 and plan.neck[0][0] == 101


@pytest.mark.parametrize("change, message", [
    (lambda d: d.update(format="other"), "not the output"),
    (lambda d: d["characters"].update(bob=d["characters"]["ada"]), "name one with --character"),
])
def test_it_refuses_what_it_cannot_key(example, document, change, message):
    change(document)
    with pytest.raises(ValueError, match=message):
        example.plan(document)


def test_an_unknown_character_is_named(example, document):
    with pytest.raises(ValueError, match="no character 'eve'"):
        example.plan(document, "eve")


def test_outside_blender_it_says_what_it_would_key(document, tmp_path):
    path = tmp_path / "keys.json"
    path.write_text(keys.to_json(document))
    result = subprocess.run([sys.executable, str(EXAMPLE), str(path)], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    assert "24 keys from frame 1 at 24 fps, 1 markers" in result.stdout


@pytest.fixture
def mouth_document(tmp_path):
    from test_keys_mouth import mouth_line

    # aa blending into E over the first half second, then E held.
    lines = [HEADER] + [mouth_line("ada", n, 100 + n / 60, 0.01 * n, 10, 11, min(1.0, n / 30), mouth=0.1)
                        for n in range(0, 31)]
    lines += [mouth_line("ada", n, 100 + n / 60, 0.3, 11, 11, 0.0, mouth=0.1) for n in range(31, 61)]
    path = tmp_path / "take.jsonl"
    path.write_text("\n".join(lines) + "\n")
    return keys.keyframes(keys.read_take(path), fps=24)


def test_the_mouth_keys_the_jaw_and_a_shape_key_per_viseme(example, mouth_document):
    plan = example.plan(mouth_document)
    ada = mouth_document["characters"]["ada"]["keys"]
    assert {"JawOpen", "viseme_aa", "viseme_E"} <= set(plan.shape_keys)
    assert not any(name.startswith("viseme_") for name in set(plan.shape_keys) - {"viseme_aa", "viseme_E"})
    for (_, aa), (_, e), (_, jaw), key in zip(plan.shape_keys["viseme_aa"], plan.shape_keys["viseme_E"],
                                             plan.shape_keys["JawOpen"], ada, strict=True):
        assert aa + e == pytest.approx(1.0) and jaw == pytest.approx(key["jaw"])
        assert e == pytest.approx(key["visemeBlend"] if key["viseme"] == 10 else 1.0)
    arkit = example.plan(mouth_document, names="arkit")
    assert [v for _, v in arkit.shape_keys["jawOpen"]] == pytest.approx([max(k["mouth"], k["jaw"]) for k in ada])


def test_viseme_names_rename_the_shape_keys(example, mouth_document):
    plan = example.plan(mouth_document, viseme_names={"aa": "vrc.v_aa"})
    assert "vrc.v_aa" in plan.shape_keys and "viseme_aa" not in plan.shape_keys and "viseme_E" in plan.shape_keys
    with pytest.raises(ValueError, match="no viseme 'AA'"):
        example.plan(mouth_document, viseme_names={"AA": "x"})
    assert set(example.VISEME_SHAPE_KEYS) == set(mouth_document["visemes"])
