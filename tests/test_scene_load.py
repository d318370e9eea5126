"""Scene loading and validation (compare.scene.load): defaults, decoding, and one clear error per bad input."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from compare.core.errors import SceneError
from compare.scene.load import load_scene, loads_scene
from compare.scene.model import Light, LightModel, Material

BASE = """
name = "t"
[camera]
eye = [0, 0, 4]
[[lights]]
kind = "point"
position = [1, 2, 3]
[[materials]]
name = "m"
diffuse = [0.5, 0.4, 0.3]
[[objects]]
shape = "sphere"
material = "m"
"""


def test_defaults_are_opengl_defaults():
    """docs/opengl.md §2: GL_LIGHT0, the default material and the light model defaults."""
    s = loads_scene('name = "x"\n[[lights]]\n[[objects]]\nshape = "sphere"\n')
    li = s.lights[0]
    assert (li.ambient, li.diffuse, li.specular) == ((0, 0, 0), (1, 1, 1), (1, 1, 1))
    assert li.attenuation == (1, 0, 0) and li.spot_cutoff_deg == 180 and li.spot_exponent == 0
    m = s.object_material(0)
    assert (m.ambient, m.diffuse, m.specular, m.emission, m.shininess) == \
        ((0.2, 0.2, 0.2), (0.8, 0.8, 0.8), (0, 0, 0), (0, 0, 0), 0)
    assert s.light_model.ambient == (0.2, 0.2, 0.2)
    assert not s.light_model.local_viewer and not s.light_model.two_sided
    assert s.fog.mode == "none"
    assert s.objects[0].name == "sphere0"
    assert Light() == li and Material() == m and LightModel() == s.light_model


def test_base_scene_loads():
    s = loads_scene(BASE)
    assert s.lights[0].position == (1, 2, 3)
    assert s.object_material(0).diffuse == (0.5, 0.4, 0.3)


def test_srgb_file_is_decoded_with_the_srgb_eotf():
    """An independent implementation: colour-science's sRGB EOTF (IEC 61966-2-1)."""
    import colour
    text = BASE.replace('name = "t"', 'name = "t"\ncolors = "srgb"\nbackground = [0.2, 0.5, 0.04]')
    text = text.replace("[camera]", "[light_model]\nambient = [0.1, 0.1, 0.1]\n[camera]")
    s = loads_scene(text)
    dec = lambda v: colour.cctf_decoding(np.asarray(v), function="sRGB")
    # 1e-12: both are the same closed-form curve in float64; only rounding differs.
    np.testing.assert_allclose(s.object_material(0).diffuse, dec([0.5, 0.4, 0.3]), rtol=1e-12)
    np.testing.assert_allclose(s.background, dec([0.2, 0.5, 0.04]), rtol=1e-12)
    np.testing.assert_allclose(s.light_model.ambient, dec([0.1] * 3), rtol=1e-12)
    assert s.lights[0].diffuse == (1.0, 1.0, 1.0)       # 1 decodes to exactly 1
    assert s.colors == "srgb"


def test_srgb_negative_light_decodes_sign_symmetrically():
    s = loads_scene('name = "x"\ncolors = "srgb"\n[[lights]]\ndiffuse = [-0.5, 0.5, 0]\n')
    assert s.lights[0].diffuse[0] == pytest.approx(-s.lights[0].diffuse[1], rel=1e-15)


def test_colour_material_sets_ambient_and_diffuse():
    s = loads_scene(BASE.replace('material = "m"', 'material = "m"\ncolor = [0.1, 0.7, 0.2]'))
    m = s.object_material(0)
    assert m.ambient == m.diffuse == (0.1, 0.7, 0.2)


def test_plane_size_is_stored_as_xz():
    s = loads_scene('name = "x"\n[[objects]]\nshape = "plane"\nsize = [3, 5]\n')
    assert s.objects[0].size == (3.0, 0.0, 5.0)


def test_spectrum_light_takes_its_colour_from_compare_spectra():
    from compare.scene import spectra
    s = loads_scene('name = "x"\n[[lights]]\nspectrum = "mono:546.1"\nluminance = 0.5\n')
    li = s.lights[0]
    want = spectra.emission_linear_srgb(li.spectrum, 0.5)
    np.testing.assert_allclose(li.diffuse, want, rtol=0, atol=0)
    assert li.spectrum.kind == "monochromatic" and li.spectrum.wavelength_nm == 546.1
    # A 546.1 nm line lies outside the sRGB gamut: its linear sRGB has a negative component.
    assert min(li.diffuse) < 0


def test_reflectance_spectrum_sets_ambient_and_diffuse():
    from compare.scene import spectra
    s = loads_scene('name = "x"\n[[materials]]\nname = "p"\n'
                    'reflectance_spectrum = "ColorChecker N Ohta:dark skin"\n')
    m = s.material("p")
    assert m.ambient == m.diffuse == tuple(spectra.reflectance_linear_srgb(m.reflectance_spectrum))


def test_mesh_path_is_relative_to_the_scene_file(tmp_path: Path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "tri.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    f = tmp_path / "s.toml"
    f.write_text('[[objects]]\nshape = "mesh"\nfile = "sub/tri.obj"\n')
    s = load_scene(f)
    assert s.objects[0].file == tmp_path / "sub" / "tri.obj"
    assert s.name == "s" and s.source == f


# ------------------------------------------------------------------------------------------------
# Bad input: one SceneError naming the key path (and the value / range)

def _mut(old: str, new: str) -> str:
    assert old in BASE
    return BASE.replace(old, new, 1)


BAD = [
    ("malformed", "name = \n[camera", None, "malformed TOML"),
    ("wrong type", _mut("eye = [0, 0, 4]", 'eye = "up"'), "camera.eye", "list of 3"),
    ("nan", _mut("eye = [0, 0, 4]", "eye = [0, nan, 4]"), "camera.eye[1]", "finite"),
    ("inf", _mut("position = [1, 2, 3]", "position = [inf, 2, 3]"), "lights[0].position[0]", "finite"),
    ("negative shininess", _mut('name = "m"', 'name = "m"\nshininess = -1'), "materials[0].shininess",
     "[0, 1e+06]"),
    ("cutoff 120", _mut('kind = "point"', 'kind = "spot"\nspot_cutoff_deg = 120'),
     "lights[0].spot_cutoff_deg", "[0, 90] or exactly 180"),
    ("zero direction", _mut('kind = "point"\nposition = [1, 2, 3]', 'kind = "directional"\ndirection = [0, 0, 0]'),
     "lights[0].direction", "non-zero length"),
    ("zero spot direction", _mut('kind = "point"', 'kind = "spot"\nspot_direction = [0, 0, 0]'),
     "lights[0].spot_direction", "non-zero length"),
    ("huge image", _mut("[camera]", "[image]\nwidth = 100000\nheight = 100000\n[camera]"), "image.width",
     "[1, 8192]"),
    ("too many pixels", _mut("[camera]", "[image]\nwidth = 8192\nheight = 8192\n[camera]"), "image",
     "width*height"),
    ("unknown key", _mut("[camera]", "[camera]\nfov = 30"), "camera.fov", "unknown key"),
    ("unknown top key", _mut('name = "t"', 'name = "t"\nlight = 1'), "light", "unknown key"),
    ("radius on a box", _mut('shape = "sphere"', 'shape = "box"\nradius = 1'), "objects[0].radius",
     "not a parameter of a box"),
    ("position on a directional light", _mut('kind = "point"', 'kind = "directional"'), "lights[0].position",
     "not used by a directional light"),
    ("bad shape", _mut('shape = "sphere"', 'shape = "cone"'), "objects[0].shape", "sphere"),
    ("undefined material", _mut('material = "m"', 'material = "gold"'), "objects[0].material", "defined"),
    ("negative reflectance", _mut("diffuse = [0.5, 0.4, 0.3]", "diffuse = [-0.5, 0.4, 0.3]"),
     "materials[0].diffuse[0]", "cannot be negative"),
    ("zero attenuation", _mut("position = [1, 2, 3]", "position = [1, 2, 3]\nattenuation = [0, 0, 0]"),
     "lights[0].attenuation", "not all zero"),
    ("negative attenuation", _mut("position = [1, 2, 3]", "position = [1, 2, 3]\nattenuation = [1, -1, 0]"),
     "lights[0].attenuation[1]", "[0, 1e+15]"),
    ("fov 180", _mut("[camera]", "[camera]\nfov_y_deg = 180"), "camera.fov_y_deg", "[1e-06, 180)"),
    # 1e-320 degrees was accepted and made an empty image with overflow warnings
    ("fov denormal", _mut("[camera]", "[camera]\nfov_y_deg = 1e-320"), "camera.fov_y_deg", "[1e-06, 180)"),
    ("far/near beyond float32 depth", _mut("[camera]", "[camera]\nnear = 1e-3\nfar = 1e5"), "camera.far",
     "2^24 * near"),
    # integers beyond float64 (310 digits): float() raises OverflowError; each is an out-of-range value
    ("310-digit background", _mut('name = "t"', 'name = "t"\nbackground = [1' + "0" * 309 + ", 0, 0]"),
     "background[0]", "[0, 1e+06]"),
    ("310-digit fov", _mut("[camera]", "[camera]\nfov_y_deg = 1" + "0" * 309), "camera.fov_y_deg", "180)"),
    ("310-digit cutoff", _mut('kind = "point"', 'kind = "spot"\nspot_cutoff_deg = 1' + "0" * 309),
     "lights[0].spot_cutoff_deg", "exactly 180"),
    ("4301-digit width", _mut("[camera]", "[image]\nwidth = 1" + "0" * 4300 + "\n[camera]"), None,
     "line 4: a number literal of 4301 digits, expected at most 4300"),
    ("500 nested arrays", _mut('name = "t"', 'name = "t"\nbackground = ' + "[" * 500 + "]" * 500), None,
     "nested too deeply"),
    ("inline tables 340 deep", _mut('name = "t"', 'name = "t"\nbackground = ' + "{a=" * 340 + "1" + "}" * 340),
     None, "nested too deeply"),
    ("arrays 50 deep", _mut('name = "t"', 'name = "t"\nbackground = ' + "[" * 50 + "]" * 50), "background"
     + "[0]" * 5, "nested more than 6 levels"),
    ("mesh name too long", _mut('shape = "sphere"', 'shape = "mesh"\nfile = "' + "a" * 300 + '.ply"'),
     "objects[0].file", "at most 255 bytes"),
    ("mesh path too long", _mut('shape = "sphere"', 'shape = "mesh"\nfile = "' + ("a" * 200 + "/") * 21 + 'x.ply"'),
     "objects[0].file", "at most 4095 bytes"),
    ("mesh path with NUL", _mut('shape = "sphere"', 'shape = "mesh"\nfile = "a\\u0000.ply"'),
     "objects[0].file", "NUL byte"),
    ("mesh is a directory", _mut('shape = "sphere"', 'shape = "mesh"\nfile = "dir.ply"'), "objects[0].file",
     "is a directory"),
    ("far < near", _mut("[camera]", "[camera]\nnear = 2\nfar = 1"), "camera.far", "> near"),
    ("eye = target", _mut("eye = [0, 0, 4]", "eye = [0, 0, 0]"), "camera.target", "different"),
    ("up parallel", _mut("eye = [0, 0, 4]", "eye = [0, 5, 0]"), "camera.up", "not parallel"),
    ("bad name", _mut('name = "t"', 'name = "Big Scene"'), "name", "[a-z0-9_-]+"),
    ("tessellation 2", _mut('shape = "sphere"', 'shape = "sphere"\ntessellation = 2'),
     "objects[0].tessellation", "[3, 4096]"),
    ("tessellation float", _mut('shape = "sphere"', 'shape = "sphere"\ntessellation = 8.5'),
     "objects[0].tessellation", "integer"),
    ("bool as number", _mut('shape = "sphere"', 'shape = "sphere"\nradius = true'), "objects[0].radius",
     "finite number"),
    ("zero radius", _mut('shape = "sphere"', 'shape = "sphere"\nradius = 0'), "objects[0].radius", "(0, 1e+15]"),
    ("torus minor >= major", _mut('shape = "sphere"', 'shape = "torus"\nmajor_radius = 1\nminor_radius = 1'),
     "objects[0].minor_radius", "ring torus"),
    ("fog density", _mut("[camera]", '[fog]\nmode = "exp"\ndensity = -0.1\n[camera]'), "fog.density", "[0,"),
    ("fog end < start", _mut("[camera]", '[fog]\nmode = "linear"\nstart = 5\nend = 1\n[camera]'), "fog.end",
     ">= start"),
    ("fog without mode", _mut("[camera]", "[fog]\ndensity = 1\n[camera]"), "fog.mode", "missing"),
    ("nine lights", BASE + '[[lights]]\n' * 8, "lights", "GL_MAX_LIGHTS"),
    ("duplicate material", BASE + '[[materials]]\nname = "m"\n', "materials[1].name", "not used by another"),
    ("duplicate object name", BASE + '[[objects]]\nshape = "sphere"\nname = "sphere0"\n', "objects[1].name",
     "not used by another"),
    ("spectrum and diffuse", _mut("position = [1, 2, 3]", 'position = [1, 2, 3]\nspectrum = "D65"\n'
                                  "diffuse = [1, 1, 1]"), "lights[0].diffuse", "derived from the spectrum"),
    ("unknown spectrum", _mut("position = [1, 2, 3]", 'position = [1, 2, 3]\nspectrum = "D99"'),
     "lights[0].spectrum", "D99"),
    ("mono out of range", _mut("position = [1, 2, 3]", 'position = [1, 2, 3]\nspectrum = "mono:900"'),
     "lights[0].spectrum", "[360, 830]"),
    ("luminance without spectrum", _mut("position = [1, 2, 3]", "position = [1, 2, 3]\nluminance = 2"),
     "lights[0].luminance", "without a spectrum"),
    ("sweep value", BASE + '[sweep]\nshading = ["gouraud", "toon"]\n', "sweep.shading[1]", "'flat'"),
    ("sweep empty", BASE + "[sweep]\nworkflow = []\n", "sweep.workflow", "non-empty"),
    ("mirror scale", _mut('shape = "sphere"', 'shape = "sphere"\nscale = [1, -1, 1]'), "objects[0].scale[1]",
     "(0, 1e+15]"),
    ("too many triangles", _mut('shape = "sphere"', 'shape = "box"\ntessellation = 4096'),
     "objects[0].tessellation", "triangles"),
    # One sphere at 4096 is 16 769 024 triangles, just under 2^24; a second one goes over.
    ("sweep too many triangles", BASE + '[[objects]]\nshape = "sphere"\n[sweep]\ntessellation = [8, 4096]\n',
     "sweep.tessellation", "triangles"),
    ("missing mesh", _mut('shape = "sphere"', 'shape = "mesh"\nfile = "nope.ply"'), "objects[0].file",
     "not found"),
    ("mesh extension", _mut('shape = "sphere"', 'shape = "mesh"\nfile = "x.stl"'), "objects[0].file", ".ply"),
]


@pytest.mark.parametrize("case,text,key,fragment", BAD, ids=[b[0] for b in BAD])
def test_bad_input_gives_one_scene_error_naming_the_key(case, text, key, fragment, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "dir.ply").mkdir()
    with pytest.raises(SceneError) as info:
        loads_scene(text, "bad.toml")
    msg = str(info.value)
    assert msg.startswith("bad.toml: ")
    if key is not None:
        assert info.value.key == key and f": {key}: " in msg
    assert fragment in msg
    assert "\n" not in msg.strip() or case == "malformed"
    assert len(msg) <= 800          # bounded, whatever the file holds (SceneError shortens each part)


def test_value_and_range_are_in_the_message():
    with pytest.raises(SceneError) as info:
        loads_scene(_mut('kind = "point"', 'kind = "spot"\nspot_cutoff_deg = 120'), "scenes/x.toml")
    assert str(info.value) == ("scenes/x.toml: lights[0].spot_cutoff_deg: got 120, "
                               "expected a number in [0, 90] or exactly 180")


def test_corrupt_mesh_file(tmp_path: Path):
    (tmp_path / "bad.ply").write_bytes(b"ply\nformat binary_little_endian 1.0\nelement vertex 10\n"
                                       b"property float x\nend_header\n\x00\x01")
    f = tmp_path / "s.toml"
    f.write_text('[[objects]]\nshape = "mesh"\nfile = "bad.ply"\n')
    with pytest.raises(SceneError) as info:
        load_scene(f)
    assert info.value.key == "objects[0].file" and "corrupt" in str(info.value)


def test_missing_and_undecodable_files(tmp_path: Path):
    with pytest.raises(SceneError, match="not found"):
        load_scene(tmp_path / "nope.toml")
    (tmp_path / "bin.toml").write_bytes(b"name = \"\xff\"\n")
    with pytest.raises(SceneError, match="not UTF-8"):
        load_scene(tmp_path / "bin.toml")


def test_shininess_above_128_is_the_documented_extension():
    s = loads_scene(_mut('name = "m"', 'name = "m"\nshininess = 1000'))
    assert s.material("m").shininess == 1000.0
    assert math.isfinite(s.material("m").shininess)


@pytest.mark.parametrize("scale", [1e-300, 1e-310, 1e12])
def test_directions_are_rescaled_exactly_by_a_power_of_two(scale):
    """A direction of length 1e-300 is non-zero in float64 but 0 in float32 and has a zero
    squared norm: the loader scales it by a power of two (exact) so that its largest component is
    in [1, 2); the direction itself is unchanged to the last bit."""
    d = (-1.0 * scale, -2.0 * scale, 0.5 * scale)
    text = BASE.replace('kind = "point"\nposition = [1, 2, 3]',
                        f'kind = "spot"\nposition = [1, 2, 3]\nspot_direction = [{d[0]!r}, {d[1]!r}, {d[2]!r}]')
    text += f'[[lights]]\nkind = "directional"\ndirection = [{d[0]!r}, {d[1]!r}, {d[2]!r}]\n'
    s = loads_scene(text)
    for got in (s.lights[0].spot_direction, s.lights[1].direction):
        assert 1.0 <= max(abs(x) for x in got) < 2.0
        # same mantissas, one common shift of the exponents: a power-of-two scale, no rounding
        parts = [(math.frexp(g), math.frexp(x)) for g, x in zip(got, d)]
        assert all(pg[0] == px[0] for pg, px in parts)
        assert len({pg[1] - px[1] for pg, px in parts}) == 1
        assert np.isfinite(np.asarray(got, np.float32)).all() and np.linalg.norm(np.float32(got)) > 1


def test_unit_sized_directions_are_kept_as_written():
    s = loads_scene(BASE + '[[lights]]\nkind = "directional"\ndirection = [-1, -1, -1]\n')
    assert s.lights[1].direction == (-1.0, -1.0, -1.0)
