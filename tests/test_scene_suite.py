"""The scene suite (scenes/*.toml): every file loads, is visible, conserves energy and the suite
covers every phenomenon it is meant to show (docs/scene-reference.md, "The scene suite")."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from compare.scene.features import scene_features, sweep_axes
from compare.scene.load import load_scene

SCENES = sorted((Path(__file__).resolve().parents[1] / "scenes").glob("*.toml"))


@pytest.fixture(scope="module")
def suite():
    return {p.stem: load_scene(p) for p in SCENES}


def test_there_is_a_suite():
    assert len(SCENES) >= 15


@pytest.mark.parametrize("path", SCENES, ids=[p.stem for p in SCENES])
def test_scene_loads_and_is_described(path: Path):
    s = load_scene(path)
    assert s.name == path.stem
    assert len(s.description) > 150          # says what it shows and which heuristic it exposes
    # Large enough to see a highlight in the report (>= 256 px wide), small enough that the
    # cold main job keeps its bound (<= 256 x 256: docs/report.md); CI runs --quick (64 px).
    assert s.image.width >= 256 and s.image.width * s.image.height <= 256 * 256
    assert s.objects and (s.lights or any(s.object_material(i).has_emission for i in range(len(s.objects))))
    axes = sweep_axes(s)
    assert axes["shading"] and axes["workflow"]


@pytest.mark.parametrize("path", SCENES, ids=[p.stem for p in SCENES])
def test_materials_conserve_energy(path: Path):
    """max(Kd) + max(Ks) <= 1: the reference's blendbsdf weights need it (docs/mitsuba.md §2)."""
    s = load_scene(path)
    for i in range(len(s.objects)):
        m = s.object_material(i)
        assert max(m.diffuse) + max(m.specular) <= 1.0 + 1e-12, (s.objects[i].name, m)


def _project(scene, p):
    """gluLookAt + gluPerspective by hand: pixel coordinates and eye depth of world point p."""
    cam = scene.camera
    eye, target, up = (np.asarray(v, dtype=float) for v in (cam.eye, cam.target, cam.up))
    f = (target - eye) / np.linalg.norm(target - eye)
    s = np.cross(f, up)
    s /= np.linalg.norm(s)
    u = np.cross(s, f)
    d = np.asarray(p, dtype=float) - eye
    x, y, z = d @ s, d @ u, d @ f
    t = math.tan(math.radians(cam.fov_y_deg) / 2)
    aspect = scene.image.width / scene.image.height
    px = (x / (z * t * aspect) + 1) / 2 * scene.image.width
    py = (1 - y / (z * t)) / 2 * scene.image.height
    return px, py, z


@pytest.mark.parametrize("path", SCENES, ids=[p.stem for p in SCENES])
def test_every_object_centre_is_in_view(path: Path):
    s = load_scene(path)
    for obj in s.objects:
        px, py, z = _project(s, obj.center)
        assert s.camera.near < z < s.camera.far, obj.name
        assert 0 <= px <= s.image.width and 0 <= py <= s.image.height, (obj.name, px, py)


def _all_mats(s):
    return [s.object_material(i) for i in range(len(s.objects))]


def test_suite_covers_every_phenomenon(suite):
    feats = {k: scene_features(s) for k, s in suite.items()}
    shininess = {m.shininess for s in suite.values() for m in _all_mats(s)}
    assert min(shininess - {0.0}) == 1.0 and max(shininess) == 1000.0         # the seed's ladder
    assert any(sw for s in suite.values() for sw in [sweep_axes(s).get("specular", ())] if len(sw) == 2)
    assert {"flat", "gouraud", "phong"} <= {x for s in suite.values() for x in sweep_axes(s)["shading"]}
    lights = [li for s in suite.values() for li in s.lights]
    assert any(li.kind == "point" and li.attenuation[:2] != (0.0, 0.0) for li in lights)   # polynomial
    assert any(f.has_spot for f in feats.values())
    assert any(f.has_emission for f in feats.values())
    assert {s.fog.mode for s in suite.values()} >= {"linear", "exp", "exp2"}
    mono = {li.spectrum.wavelength_nm for li in lights if li.spectrum and li.spectrum.kind == "monochromatic"}
    assert mono >= {700.0, 546.1, 435.8}
    named = {li.spectrum.name for li in lights if li.spectrum and li.spectrum.kind == "named"}
    assert "A" in named and any(n.startswith("FL") for n in named)
    patches = {m.reflectance_spectrum.name for s in suite.values() for m in _all_mats(s) if m.reflectance_spectrum}
    assert len(patches) == 24
    assert any(o.color is not None for s in suite.values() for o in s.objects)          # colour material
    assert any(o.shape == "mesh" and o.file.suffix == ".ply" for s in suite.values() for o in s.objects)
    assert feats["cornell_box"].needs_interreflection
    assert not feats["diffuse_sphere"].needs_interreflection                           # the direct baseline
    assert suite["ambient_occlusion"].light_model.ambient[0] > max(suite["ambient_occlusion"].lights[0].diffuse)
    assert "legacy" in sweep_axes(suite["banding_gradient"])["workflow"]


def test_wright_guild_luminance_ratio(suite):
    """CIE 1931 RGB: unit amounts of the primaries have luminances 1 : 4.5907 : 0.0601 (Wyszecki & Stiles)."""
    lum = [li.luminance for li in suite["wright_guild_primaries"].lights]
    # 1e-3: the file rounds the luminances to 4-5 significant digits.
    assert lum[1] / lum[0] == pytest.approx(4.5907, rel=1e-3)
    assert lum[2] / lum[0] == pytest.approx(0.0601, rel=1e-3)


@pytest.mark.parametrize("path", SCENES, ids=[p.stem for p in SCENES])
def test_every_object_is_seen_by_the_heuristic_renderer(path: Path):
    """Framing: each object covers at least one pixel centre, and no pixel is NaN/Inf."""
    from compare.heuristic import render_heuristic
    s = load_scene(path)
    r = render_heuristic(s, shading="gouraud", workflow="linear")
    assert np.isfinite(r.xyz).all()
    seen = set(np.unique(r.object_id).tolist()) - {-1}
    assert seen == set(range(len(s.objects))), [s.objects[i].name for i in set(range(len(s.objects))) - seen]
