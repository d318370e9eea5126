"""The scene schema is the one source: of the documentation's tables, the model's defaults, the loader's ranges."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest
import tomli_w

from compare.core.errors import SceneError
from compare.scene import model
from compare.scene import schema as S
from compare.scene.load import loads_scene

DOC = Path(__file__).resolve().parents[1] / "docs" / "scene-reference.md"

# section -> (the model class its rows fill, what a file needs around one key of it)
HOSTS = {
    "image": model.ImageSpec, "camera": model.Camera, "light_model": model.LightModel, "lights": model.Light,
    "materials": model.Material, "objects": model.SceneObject, "fog": model.Fog, "sweep": model.Sweep,
    "reference": model.ReferenceSettings,
}


def test_the_committed_tables_are_the_generated_ones():
    text = DOC.read_text(encoding="utf-8")
    assert text.count("<!-- schema:") == 11            # every section has its generated table
    assert S.render_doc(text) == text, "regenerate: python -m compare.scene.schema docs/scene-reference.md"


def test_render_doc_replaces_a_stale_table():
    stale = "intro\n<!-- schema:image -->\n| key |\n|---|\n| `width` | old |\n<!-- /schema -->\nafter\n"
    new = S.render_doc(stale)
    assert new.startswith("intro\n<!-- schema:image -->\n") and new.endswith("<!-- /schema -->\nafter\n")
    assert "| `width` | integer | 320 | [1, 8192] |" in new and "old" not in new


@pytest.mark.parametrize("section", sorted(HOSTS))
def test_the_model_defaults_are_the_schema_defaults(section):
    """A default edited in model.py instead of the schema would make the docs lie: caught here."""
    cls = HOSTS[section]
    defaults = {f.name: f.default for f in dataclasses.fields(cls) if f.default is not dataclasses.MISSING}
    for f in S.SECTIONS[section]:
        if f.default is S.REQUIRED or f.key not in defaults or f.key in ("name", "size"):
            continue
        assert defaults[f.key] == f.default, f"{section}.{f.key}"


def _scene_with(section: str, key: str, value, applies: str | None) -> dict:
    """A minimal scene document whose ``section`` sets ``key = value``."""
    doc: dict = {"name": "t", "lights": [{}], "objects": [{"shape": "sphere"}]}
    if section == "":
        doc[key] = value
    elif section == "lights":
        doc["lights"] = [{"kind": applies or "directional", key: value}]
        if key == "luminance":
            doc["lights"][0]["spectrum"] = "D65"
    elif section == "materials":
        doc["materials"] = [{"name": "m", key: value}]
    elif section in ("objects", "shapes"):
        doc["objects"] = [{"shape": applies or "sphere", key: value}]
    elif section == "fog":
        doc["fog"] = {"mode": "linear", key: value}
    else:
        doc[section] = {key: value}
    return doc


def _ranged_rows():
    for section, rows in S.SECTIONS.items():
        for f in rows:
            if f.kind in ("number", "integer") and f.lo is not None and f.hi is not None:
                for applies in (f.applies or (None,)):
                    yield pytest.param(section, f, applies, id=f"{section or 'top'}.{f.key}.{applies or 'all'}")


@pytest.mark.parametrize("section,f,applies", list(_ranged_rows()))
def test_each_bound_of_the_table_is_the_loaders_bound(section, f, applies):
    """At a closed bound the value loads; one step beyond it fails naming the key and the range."""
    key_path = {"": f.key, "lights": f"lights[0].{f.key}", "materials": f"materials[0].{f.key}",
                "objects": f"objects[0].{f.key}", "shapes": f"objects[0].{f.key}"}.get(section, f"{section}.{f.key}")
    cross_field = {("camera", "far"), ("camera", "near"), ("fog", "start"), ("fog", "end"),
                   ("shapes", "minor_radius"), ("shapes", "major_radius")}
    for bound, is_open, direction in ((f.lo, f.lo_open, -1), (f.hi, f.hi_open, +1)):
        if f.kind == "integer":
            inside, outside = int(bound) - (direction if is_open else 0), int(bound) + (0 if is_open else direction)
        else:
            inside = math.nextafter(bound, -direction * math.inf) if is_open else bound
            outside = bound if is_open else math.nextafter(bound, direction * math.inf)
        if (section, f.key) not in cross_field and not (f.kind == "integer" and section == "shapes"
                                                         and f.key == "tessellation" and direction > 0):
            loads_scene(tomli_w.dumps(_scene_with(section, f.key, inside, applies)))
        if (section, f.key) in cross_field:
            continue
        with pytest.raises(SceneError) as info:
            loads_scene(tomli_w.dumps(_scene_with(section, f.key, outside, applies)))
        assert info.value.key == key_path, (bound, outside)


def test_the_tessellation_bound_is_given_once():
    """The loader's per-shape range, the swept range and the heuristic's check all read the schema."""
    from compare.core.errors import InputError
    from compare.heuristic import render_heuristic

    assert S.TESSELLATION_RANGE == {"sphere": (3, 4096), "plane": (1, 4096), "box": (1, 4096),
                                    "cylinder": (3, 4096), "torus": (3, 4096)}
    assert S.tessellation_range(["plane", "box"]) == (1, 4096)
    assert S.tessellation_range(["plane", "torus", "mesh"]) == (3, 4096)
    scene = loads_scene('name = "t"\n[image]\nwidth = 4\nheight = 3\n[[lights]]\n[[objects]]\nshape = "sphere"\n')
    with pytest.raises(InputError, match=r"\[3, 4096\]"):
        render_heuristic(scene, tessellation=2)
    with pytest.raises(SceneError, match=r"\[3, 4096\]"):
        loads_scene('name = "t"\n[[objects]]\nshape = "sphere"\n[sweep]\ntessellation = [2]\n')
