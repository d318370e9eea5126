"""Mitsuba XML export: the file loads in Mitsuba and renders what the reference renders."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.ndimage import binary_erosion

from compare.scene.model import Fog, ImageSpec, Light, LightModel, Material, Scene, SceneObject, SpectrumSpec

pytestmark = pytest.mark.reference


def scene_with_everything():
    mats = (Material(name="red", ambient=(0.2, 0.1, 0.1), diffuse=(0.6, 0.1, 0.1),
                     specular=(0.3, 0.3, 0.3), shininess=32),
            Material(name="glow", ambient=(0, 0, 0), diffuse=(0, 0, 0), emission=(0.5, 0.5, 0.2)),
            Material(name="floor", diffuse=(0.5, 0.5, 0.5),
                     reflectance_spectrum=SpectrumSpec("named", name="ColorChecker N Ohta:blue")))
    objs = (SceneObject("sphere", material="red", radius=0.7),
            SceneObject("torus", material="glow", center=(1.3, 0, 0), tessellation=16),
            SceneObject("plane", material="floor", center=(0, -1, 0), size=(6, 1, 6)))
    lights = (Light(kind="spot", position=(0, 3, 2), spot_direction=(0, -3, -2), spot_exponent=8,
                    spot_cutoff_deg=30, attenuation=(1, 0.1, 0.02)),
              Light(kind="point", position=(2, 2, 2), attenuation=(0, 0, 1),
                    spectrum=SpectrumSpec("named", name="A"), luminance=2.0),
              Light(kind="directional", direction=(0, -1, 0), diffuse=(0.2, 0.2, 0.2), specular=(0, 0, 0)))
    return Scene(name="everything", image=ImageSpec(32, 24), lights=lights, materials=mats,
                 objects=objs, fog=Fog(mode="exp", density=0.1))


def test_export_loads_in_mitsuba(tmp_path):
    import mitsuba as mi

    from compare.reference import VariantSelector
    from compare.reference.export import export_mitsuba_xml
    from compare.reference.spot import register_glspot
    mi.set_variant(VariantSelector().choice().variant)
    for exact in (False, True):
        path = export_mitsuba_xml(scene_with_everything(), tmp_path / str(exact), spp=16, exact_spot=exact)
        assert (path.parent / "meshes" / "object_1.ply").exists()
        if exact:
            register_glspot(mi)
        sc = mi.load_file(str(path))
        assert len(sc.shapes()) == 4 and len(sc.emitters()) >= 3   # 3 objects + fog box
        img = np.array(mi.render(sc, spp=16))
        assert img.shape == (24, 32, 4) and np.isfinite(img).all() and img[..., 1].mean() > 0


def test_comments_stay_well_formed_xml(tmp_path):
    """A scene name with ``--`` (allowed by the loader) must not break the file's comments."""
    import xml.etree.ElementTree as ET
    from dataclasses import replace

    from compare.reference.export import comment_text, export_mitsuba_xml
    for text in ("a--b", "a---b", "ends-", "--"):
        body = comment_text(text)
        assert "--" not in body and not body.endswith("-")
        ET.fromstring(f"<x><!-- {body} --></x>")              # well-formed
    path = export_mitsuba_xml(replace(scene_with_everything(), name="my--scene-"), tmp_path / "x", spp=4)
    ET.parse(path)                                              # raises on a malformed comment
    assert "my- -scene-" in path.read_text()


def test_export_renders_like_the_reference(tmp_path):
    # Same translation, so the exported file rendered by Mitsuba must agree with the reference
    # statistically: the mean difference over interior pixels must be within the noise of the
    # two renders (each at 64 spp, measured noise floor reported by the reference).
    import mitsuba as mi

    from compare.reference import render_reference
    from compare.reference.export import export_mitsuba_xml
    mat = Material(name="m", ambient=(0, 0, 0), diffuse=(0.6, 0.5, 0.3), specular=(0.2, 0.2, 0.2),
                   shininess=20)
    scene = Scene(name="e", image=ImageSpec(32, 32), light_model=LightModel(ambient=(0, 0, 0)),
                  lights=(Light(kind="point", position=(1.5, 2.0, 2.5), attenuation=(0, 0, 0.1)),),
                  materials=(mat,), objects=(SceneObject("sphere", material="m"),
                                             SceneObject("box", material="m", center=(0, -1.5, 0),
                                                         size=(3, 0.5, 3))))
    ref = render_reference(scene, spp=128, cache=False, progress=False)
    mi.set_variant(ref.variant)
    sc = mi.load_file(str(export_mitsuba_xml(scene, tmp_path, spp=64)))
    img = np.array(mi.render(sc, spp=64, seed=99))[..., :3]
    m = binary_erosion(ref.object_id >= 0, iterations=1)
    diff = img[m] - ref.xyz[m]
    halves = ref.extras["half_a_xyz"][m] - ref.extras["half_b_xyz"][m]
    # The two half renders differ only by noise: their spread sets the scale of "equal".
    sd = halves.std(axis=0, ddof=1)
    assert np.all(np.abs(diff.mean(axis=0)) < 4 * sd / np.sqrt(len(halves)) + 1e-3)
    assert np.all(diff.std(axis=0) < 2 * sd + 1e-3)


def test_export_cli(tmp_path, repo_root):
    from compare.cli import main
    out = tmp_path / "x"
    assert main(["export", str(repo_root / "scenes" / "diffuse_sphere.toml"), "--format",
                 "mitsuba-xml", "--out", str(out)]) == 0
    assert (out / "scene.xml").read_text().startswith("<scene")
    assert main(["export", str(tmp_path / "missing.toml")]) == 2
