"""render_heuristic: the RenderResult contract, workflows, options, bad input and the render CLI.

Tolerance 1e-6 on colours <= 1: float32 rounding (ulp 6e-8) over the dozen operations between the
input colour and the output (matrix product, sRGB curve).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from compare.core.colour import linear_srgb_to_xyz, srgb_decode, srgb_encode
from compare.core.errors import InputError, NumericalWarning
from compare.heuristic import render_heuristic
from compare.scene.model import Camera, Fog, ImageSpec, Light, LightModel, Material, Scene, SceneObject

MAT = Material(name="m", ambient=(0.2, 0.1, 0.1), diffuse=(0.6, 0.3, 0.2), specular=(0.5, 0.5, 0.5),
               shininess=16.0)


def scene(**kw) -> Scene:
    s = Scene(name="t", image=ImageSpec(48, 32), camera=Camera(eye=(0.0, 0.0, 4.0)),
              lights=(Light(kind="directional", direction=(-0.3, -0.4, -1.0)),), materials=(MAT,),
              objects=(SceneObject(shape="sphere", material="m", radius=0.8, tessellation=16),))
    return replace(s, **kw)


def test_result_contract():
    r = render_heuristic(scene())
    assert r.renderer == "heuristic"
    assert r.framebuffer.shape == (32, 48, 3) and r.framebuffer.dtype == np.float32
    assert r.xyz.shape == (32, 48, 3) and r.xyz.dtype == np.float32
    assert r.object_id.shape == (32, 48) and r.object_id.dtype == np.int32
    assert set(np.unique(r.object_id)) == {-1, 0}
    assert r.wall_s > 0
    assert r.settings == {"shading": "gouraud", "workflow": "linear", "specular": "blinn", "tessellation": None,
                              "dtype": "float32", "clamp": True}
    assert r.extras["non_finite"] == 0
    assert "fog" in r.left_out


def test_row_zero_is_the_top():
    """A sphere above the view axis shows in the upper rows (image row 0 = top)."""
    r = render_heuristic(scene(objects=(SceneObject(shape="sphere", material="m", center=(0, 0.9, 0),
                                                   radius=0.4, tessellation=12),)))
    rows = np.nonzero((r.object_id >= 0).any(axis=1))[0]
    assert rows.max() < 16


def test_linear_xyz_and_white_point():
    """Linear workflow: xyz = M·framebuffer; an emissive white object gives the D65 white, Y = 1."""
    white = Material(name="m", ambient=(0, 0, 0), diffuse=(0, 0, 0), emission=(1.0, 1.0, 1.0))
    r = render_heuristic(scene(materials=(white,), lights=()))
    inside = r.object_id >= 0
    np.testing.assert_allclose(r.xyz, linear_srgb_to_xyz(r.framebuffer), atol=1e-6)
    np.testing.assert_allclose(r.xyz[inside][:, 1], 1.0, atol=1e-6)     # float32 matrix product


def test_legacy_encodes_inputs_and_decodes_for_display():
    """Legacy: an emission-only object shows srgb_encode(Ke) in the framebuffer and Ke on the display."""
    m = Material(name="m", ambient=(0, 0, 0), diffuse=(0, 0, 0), emission=(0.2, 0.05, 0.6))
    s = scene(materials=(m,), lights=(), background=(0.1, 0.2, 0.3))
    r = render_heuristic(s, workflow="legacy")
    inside = r.object_id >= 0
    np.testing.assert_allclose(r.framebuffer[inside], np.broadcast_to(srgb_encode(np.array([0.2, 0.05, 0.6])),
                                                                       (inside.sum(), 3)), atol=1e-6)
    np.testing.assert_allclose(r.framebuffer[~inside][0], srgb_encode(np.array([0.1, 0.2, 0.3])), atol=1e-6)
    np.testing.assert_allclose(r.xyz, linear_srgb_to_xyz(srgb_decode(np.clip(r.framebuffer, 0, 1))), atol=1e-6)


def test_legacy_and_linear_differ_for_a_lit_object():
    """The equation is non-linear in the encoding: lighting encoded colours is not encoding lit colours."""
    a = render_heuristic(scene(), workflow="legacy")
    b = render_heuristic(scene(), workflow="linear")
    inside = a.object_id >= 0
    assert np.abs(a.xyz[inside] - b.xyz[inside]).max() > 0.01      # observed 0.53: far above rounding


def test_unclamped_keeps_overbright_values():
    bright = (Light(kind="directional", direction=(0, 0, -1), diffuse=(4, 4, 4)),)
    c = render_heuristic(scene(lights=bright))
    u = render_heuristic(scene(lights=bright), clamp=False)
    assert c.framebuffer.max() <= 1.0 and u.framebuffer.max() > 2.0


def test_float64_close_to_float32():
    """Same image to float32 rounding (observed ~1e-6; 1e-4 leaves room for pow near the highlight)."""
    a = render_heuristic(scene(), dtype="float32")
    b = render_heuristic(scene(), dtype="float64")
    np.testing.assert_array_equal(a.object_id, b.object_id)
    assert np.abs(a.framebuffer - b.framebuffer).max() < 1e-4


def test_two_sided_lights_the_back_of_a_plane():
    """Seen from behind, one-sided lighting uses n (facing away: ambient only); two-sided uses -n."""
    objs = (SceneObject(shape="plane", material="m", size=(2, 1, 2), rotation_deg=(-90, 0, 0), tessellation=2),)
    light = (Light(kind="point", position=(0, 0, 3)),)
    s = scene(objects=objs, lights=light, camera=Camera(eye=(0.0, 0.0, 4.0)))
    one = render_heuristic(s)
    two = render_heuristic(replace(s, light_model=LightModel(two_sided=True)))
    inside = two.object_id >= 0
    assert inside.sum() > 100
    assert (two.framebuffer[inside].sum(-1) > one.framebuffer[inside].sum(-1) + 0.1).all()


def test_flat_shading_is_constant_per_triangle():
    objs = (SceneObject(shape="plane", material="m", size=(2, 1, 2), rotation_deg=(80, 0, 0), tessellation=1),)
    s = scene(objects=objs, lights=(Light(kind="point", position=(1, 1, 2), attenuation=(1, 0.3, 0)),))
    flat = render_heuristic(s, shading="flat")
    inside = flat.object_id >= 0
    assert len(np.unique(flat.framebuffer[inside], axis=0)) <= 2        # two triangles, one colour each
    g = render_heuristic(s, shading="gouraud")
    assert len(np.unique(g.framebuffer[inside], axis=0)) > 10


def test_fog_moves_towards_fog_colour_with_distance():
    near = render_heuristic(scene(fog=Fog(mode="exp", color=(1, 0, 1), density=0.01)))
    far = render_heuristic(scene(fog=Fog(mode="exp", color=(1, 0, 1), density=2.0)))
    inside = near.object_id >= 0
    # density 2 at |z_e| ≈ 3.2..4: f = e^(-6.4) < 2e-3, so the colour is the fog colour to 2e-3
    np.testing.assert_allclose(far.framebuffer[inside], np.broadcast_to([1, 0, 1], (inside.sum(), 3)), atol=2e-3)
    assert np.abs(near.framebuffer[inside][:, 1]).max() > 0.05


def test_radial_fog_is_farther_off_axis():
    """Radial distance >= |z_e|, so radial fog is never weaker than eye-z fog (equal on the axis)."""
    f = Fog(mode="exp", color=(1, 1, 1), density=0.3)
    z = render_heuristic(scene(fog=f))
    r = render_heuristic(scene(fog=replace(f, distance="radial")))
    inside = z.object_id >= 0
    assert (r.framebuffer[inside] >= z.framebuffer[inside] - 1e-6).all()


@pytest.mark.parametrize("kw", [{"shading": "gouraud2"}, {"workflow": "srgb"}, {"specular": "cook"},
                                {"dtype": "float16"}, {"tessellation": 2}])
def test_bad_arguments_raise_input_error(kw):
    with pytest.raises(InputError) as e:
        render_heuristic(scene(), **kw)
    assert "allowed" in str(e.value)


def test_non_finite_values_are_counted_and_warned():
    """An unclamped light on the surface with k0 = 0 and ambient > 0 gives +inf: counted, not replaced."""
    objs = (SceneObject(shape="plane", material="m", size=(2, 1, 2), rotation_deg=(90, 0, 0), tessellation=2),)
    L = Light(kind="point", position=(0.0, 0.0, 0.0), ambient=(0.5, 0.5, 0.5), attenuation=(0.0, 0.0, 1.0))
    s = scene(objects=objs, lights=(L,))
    with pytest.warns(NumericalWarning):
        r = render_heuristic(s, clamp=False, shading="flat")
    assert r.extras["non_finite"] > 0
    assert np.isinf(r.framebuffer).any()
    clamped = render_heuristic(s, shading="flat")
    assert np.isfinite(clamped.framebuffer).all()


def test_render_cli_writes_exr_and_png(tmp_path, repo_root):
    from compare.cli import main
    from compare.core.imageio import read_exr
    out = tmp_path / "out"
    rc = main(["render", str(repo_root / "scenes" / "diffuse_sphere.toml"), "--renderer", "heuristic",
               "--shading", "flat", "--out", str(out)])
    assert rc == 0
    exr = out / "diffuse_sphere-heuristic-flat-linear.exr"
    ch, meta = read_exr(exr)
    assert {"R", "G", "B", "X", "Y", "Z", "object_id"} <= set(ch)
    assert meta["renderer"] == "heuristic" and '"shading": "flat"' in meta["settings"]
    assert {"scene", "compare_version", "time"} <= set(meta)
    assert (out / "diffuse_sphere-heuristic-flat-linear.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("argv", [["render", "missing.toml"],
                                  ["render", "SCENE", "--tessellation", "1"],
                                  ["render", "SCENE", "--shading", "toon"]])
def test_render_cli_bad_input_exit_2_writes_nothing(tmp_path, repo_root, argv, capsys):
    from compare.cli import main
    out = tmp_path / "out"
    argv = [a.replace("SCENE", str(repo_root / "scenes" / "diffuse_sphere.toml")) for a in argv]
    assert main(argv + ["--out", str(out)]) == 2
    assert not out.exists()


def test_render_cli_bad_scene_exit_2(tmp_path):
    from compare.cli import main
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "bad"\n[[lights]]\nkind = "spot"\nspot_cutoff_deg = 120\n')
    out = tmp_path / "out"
    assert main(["render", str(bad), "--out", str(out)]) == 2
    assert not out.exists()


_DRJIT = pytest.param("drjit", marks=pytest.mark.drjit)


@pytest.mark.parametrize("backend", ["numpy", _DRJIT])
@pytest.mark.parametrize("center", [(0.0, 0.0, 8.0), (4.5, 0.0, 0.0)], ids=["behind_camera", "off_screen"])
def test_nothing_visible_gives_the_background(backend, center):
    """All triangles culled by clipping, or inside the guard band but off screen: background only."""
    objs = (SceneObject(shape="sphere", material="m", center=center, radius=0.5, tessellation=12),)
    r = render_heuristic(scene(objects=objs, background=(0.1, 0.2, 0.3)), backend=backend)
    assert (r.object_id == -1).all()
    np.testing.assert_array_equal(r.framebuffer, np.broadcast_to(np.float32([0.1, 0.2, 0.3]), r.framebuffer.shape))
    np.testing.assert_allclose(r.xyz, linear_srgb_to_xyz(r.framebuffer), atol=1e-6)
