"""compare_images end to end on synthetic pairs: maps, masks, noise floor, errors, JSON, FLIP."""

from __future__ import annotations

import json

import colour
import numpy as np
import pytest

from compare.core.colour import linear_srgb_to_xyz
from compare.core.errors import InputError, NumericalWarning
from compare.core.result import NoiseFloor, RenderResult
from compare.metrics import compare_images
from compare.metrics.flip import flip_ldr
from compare.metrics.lab import XYZ_to_Lab_shared, prepare_xyz

H, W = 32, 48


def _scene():
    """Gray-gradient background (-1) with a red disc (0) and a blue square (1), linear sRGB."""
    yy, xx = np.mgrid[0:H, 0:W]
    rgb = np.stack([0.1 + 0.3 * xx / W] * 3, -1)
    ids = np.full((H, W), -1, np.int32)
    disc = (xx - 12) ** 2 + (yy - 16) ** 2 < 64
    ids[disc] = 0
    rgb[disc] = [0.6, 0.1, 0.1]
    ids[8:24, 28:44] = 1
    rgb[8:24, 28:44] = [0.1, 0.2, 0.7]
    return rgb, ids


def _result(rgb, ids, renderer="heuristic", floor=None):
    xyz = linear_srgb_to_xyz(rgb).astype(np.float32)
    return RenderResult(framebuffer=rgb.astype(np.float32), object_id=ids, xyz=xyz, wall_s=0.0,
                        settings={}, renderer=renderer, noise_floor=floor)


def test_identical_images_give_zero_everywhere():
    rgb, ids = _scene()
    r = _result(rgb, ids, "reference")
    c = compare_images(r, _result(rgb, ids))
    for name in ("delta_e", "dL", "dC", "dH", "flip"):
        assert np.all(c.maps[name] == 0), name
    assert c.flip_mean == 0 and c.stats["all"]["max"] == 0 and c.stats["all"]["n"] == H * W


def test_map_equals_colour_science_and_split_reads_lightness():
    """A 5 % brighter test: the ΔE00 map equals colour-science's on the same Lab (1e-4: the map is
    computed in float32, the renderers' precision), and the error is lightness, not colour."""
    rgb, ids = _scene()
    c = compare_images(_result(rgb, ids, "reference"), _result(rgb * 1.05, ids), flip=False)
    Lab_r = XYZ_to_Lab_shared(prepare_xyz(linear_srgb_to_xyz(rgb).astype(np.float32))[0])
    Lab_t = XYZ_to_Lab_shared(prepare_xyz(linear_srgb_to_xyz(rgb * 1.05).astype(np.float32))[0])
    np.testing.assert_allclose(c.maps["delta_e"], colour.delta_E(Lab_r, Lab_t, method="CIE 2000"), atol=1e-4)
    s = c.stats["all"]
    assert np.all(c.maps["dL"] > 0)                   # test lighter everywhere
    assert s["mean_abs_dL"] > 10 * max(s["mean_abs_dC"], s["mean_abs_dH"])


def test_masks_and_per_object_stats():
    """Only object 1 (the blue square) differs: its stats carry the error, the others are 0."""
    rgb, ids = _scene()
    test = rgb.copy()
    test[ids == 1] = [0.1, 0.25, 0.6]
    c = compare_images(_result(rgb, ids, "reference"), _result(test, ids), flip=False)
    assert set(c.stats) == {"all", "background", "interior", "silhouette", "object_0", "object_1"}
    assert c.stats["object_1"]["median"] > 1
    assert c.stats["object_0"]["max"] == 0 and c.stats["background"]["max"] == 0
    assert c.stats["object_1"]["frac_above_1"] == 1.0
    assert c.stats["interior"]["n"] == c.stats["object_0"]["n"] + c.stats["object_1"]["n"]


def test_raw_arrays_with_object_ids_and_method():
    rgb, ids = _scene()
    x_r, x_t = linear_srgb_to_xyz(rgb), linear_srgb_to_xyz(rgb * [1.0, 0.9, 1.0])
    c = compare_images(x_r, x_t, reference_object_id=ids, test_object_id=ids, method="cie1994",
                       flip=False, banding=False)
    c_swapped = compare_images(x_t, x_r, reference_object_id=ids, test_object_id=ids,
                               method="CIE 1994", flip=False, banding=False)
    assert c.method == "CIE 1994" and "object_1" in c.stats
    # CIE 1994 is not symmetric: reference first matters
    assert abs(c.stats["all"]["mean"] - c_swapped.stats["all"]["mean"]) > 1e-3
    assert "banding" not in c.maps and c.banding is None and c.flip_mean is None
    # without ids only the whole image is pooled
    assert set(compare_images(x_r, x_t, flip=False, banding=False).stats) == {"all"}


def test_noise_floor_marks_unresolved():
    """A test within the reference's noise: every ΔE statistic is below its floor."""
    rgb, ids = _scene()
    floor = NoiseFloor(mean=1.0, p95=2.0, map=np.full((H, W), 2.0, np.float32))
    c = compare_images(_result(rgb, ids, "reference", floor), _result(rgb * 1.005, ids), flip=False)
    s = c.stats["all"]
    assert s["noise_floor"]["mean"] == pytest.approx(1.0)          # map / 2
    assert s["resolved"]["mean"] is False and s["resolved"]["max"] is False
    # an explicit scalar overrides the reference's floor
    c2 = compare_images(_result(rgb, ids, "reference", floor), _result(rgb * 1.5, ids), flip=False,
                        noise_floor=0.01)
    assert c2.stats["all"]["floor_source"] == "scalar" and c2.stats["all"]["resolved"]["p95"] is True


def test_nan_pixels_counted_excluded_not_replaced():
    rgb, ids = _scene()
    test = linear_srgb_to_xyz(rgb).astype(np.float32)
    test[0, 0] = np.nan
    test[5, 5, 1] = np.inf
    with pytest.warns(NumericalWarning, match="2 in the test"):
        c = compare_images(_result(rgb, ids, "reference"), test, test_object_id=ids)
    assert c.non_finite == {"reference": 0, "test": 2, "metric": 0, "excluded": 2}
    assert np.isnan(c.maps["delta_e"][0, 0]) and np.isnan(c.maps["delta_e"][5, 5])
    assert np.isfinite(np.delete(c.maps["delta_e"].ravel(), [0, 5 * W + 5])).all()
    assert c.stats["all"]["n"] == H * W - 2 and np.isfinite(c.stats["all"]["mean"])
    assert c.flip_mean is None and any("FLIP skipped" in n for n in c.notes)


def test_shape_errors_name_the_argument():
    z = np.zeros((4, 4, 3))
    with pytest.raises(InputError, match=r"test has shape \(4, 5, 3\).*\(4, 4, 3\)"):
        compare_images(z, np.zeros((4, 5, 3)))
    with pytest.raises(InputError, match="reference must be an"):
        compare_images(np.zeros((4, 4)), z)
    with pytest.raises(InputError, match="test_object_id"):
        compare_images(z, z, test_object_id=np.zeros((3, 4), np.int32), flip=False)
    with pytest.raises(InputError, match="noise_floor map"):
        compare_images(z, z, noise_floor=np.zeros((2, 2)), flip=False)
    with pytest.raises(InputError, match="referred"):
        compare_images(z, z, referred="relative")
    with pytest.raises(InputError, match="method"):
        compare_images(z, z, method="CMC")


def test_scene_referred_counts_and_notes():
    rgb, ids = _scene()
    bright = rgb.copy()
    bright[ids == 0] = [2.0, 1.5, 1.5]                 # a highlight above the display white
    c_disp = compare_images(_result(bright, ids, "reference"), _result(rgb, ids), flip=False)
    c_scene = compare_images(_result(bright, ids, "reference"), _result(rgb, ids), referred="scene",
                             flip=False)
    n0 = int((ids == 0).sum())
    assert c_disp.gamut["reference"]["over_range"] == n0
    assert c_scene.gamut["reference"]["l_star_over_100"] == n0
    assert any("L* > 100" in n for n in c_scene.notes)
    # clipping hides part of the highlight error: display-referred ΔE is smaller there
    assert c_disp.stats["object_0"]["mean"] < c_scene.stats["object_0"]["mean"]


def test_as_dict_is_json():
    rgb, ids = _scene()
    c = compare_images(_result(rgb, ids, "reference", NoiseFloor(0.2, 0.5)), _result(rgb * 0.97, ids))
    d = json.loads(json.dumps(c.as_dict(), allow_nan=False))
    assert d["stats"]["interior"]["resolved"]["mean"] is True
    assert set(d["maps"]) == {"delta_e", "dL", "dC", "dH", "flip", "banding"}
    assert d["banding"]["parameters"]["w_min"] == 3 and 0 < d["flip_mean"] < 1


def test_flip_second_opinion_and_validation():
    """FLIP is 0 for identical images and grows with the difference (FLIP paper §5)."""
    rgb, _ = _scene()
    small = flip_ldr(rgb, rgb * 1.02)[1]
    large = flip_ldr(rgb, rgb * 1.5)[1]
    assert flip_ldr(rgb, rgb)[1] == 0 and 0 < small < large <= 1
    # flip_evaluator would sys.exit() on these; the wrapper raises a clear error instead
    with pytest.raises(InputError, match="3 channels"):
        flip_ldr(np.zeros((4, 4, 4)), np.zeros((4, 4, 4)))
    with pytest.raises(InputError, match="float"):
        flip_ldr(np.zeros((4, 4, 3), np.uint8), np.zeros((4, 4, 3), np.uint8))
    with pytest.raises(InputError, match="non-finite"):
        flip_ldr(np.full((4, 4, 3), np.nan), np.zeros((4, 4, 3)))
    with pytest.raises(InputError, match="ppd"):
        flip_ldr(rgb, rgb, ppd=0.0)
    with pytest.raises(InputError, match="reference has"):
        flip_ldr(rgb, rgb[:, :-1])


def test_banding_of_the_test_encoding():
    """A smooth dark ramp compared with itself: the 8-bit sRGB display encoding of the test bands
    (steps ~0.3 ΔE00, docs/metrics.md §4), 10-bit bands less, an already-quantized test
    (banding_encoding=None) is measured as given: a float test has no plateaus."""
    rgb = np.repeat(np.linspace(0, 0.05, 480)[None, :, None], 12, 0).repeat(3, 2)
    x = linear_srgb_to_xyz(rgb)
    c8 = compare_images(x, x, flip=False)
    c10 = compare_images(x, x, flip=False, banding_encoding="srgb10")
    cf = compare_images(x, x, flip=False, banding_encoding=None)
    # 0.31: §4.4's dark-ramp median step; 0.02 because this 480-px ramp meets the codes at
    # other points than the 960-px one (the steps differ by ~0.01 from code to code)
    assert c8.banding.step_p50 == pytest.approx(0.31, abs=0.02)
    assert c10.banding.step_max < c8.banding.step_max / 3
    assert cf.banding.n_edges == 0
    assert c8.parameters["banding_encoding"] == "srgb8"
    with pytest.raises(InputError, match="encoding"):
        compare_images(x, x, banding_encoding="srgb9")


def test_render_result_with_extra_object_id_is_an_error():
    rgb, ids = _scene()
    with pytest.raises(InputError, match="reference_object_id"):
        compare_images(_result(rgb, ids), _result(rgb, ids), reference_object_id=ids)


def test_scene_referred_bright_red_is_finite():
    """A red point light of k2 = 1e-15 makes linear sRGB ~1e15 near it: scene-referred C* ~ 1e7,
    where C'^7 overflows float32. Every statistic stays finite and nothing is excluded."""
    rgb, ids = _scene()
    hot = rgb.copy()
    hot[ids == 0] = [1e15, 1e9, 1e9]
    ref = _result(hot, ids, "reference")
    c = compare_images(ref, _result(hot * 1.02, ids), referred="scene", flip=False, banding=False)
    assert c.non_finite == {"reference": 0, "test": 0, "metric": 0, "excluded": 0}
    assert np.isfinite(c.maps["delta_e"]).all()
    assert all(np.isfinite(c.stats[m]["max"]) for m in c.stats if c.stats[m]["n"])


def test_non_finite_colour_differences_are_counted(monkeypatch):
    """Were the metric to return NaN at a pixel whose inputs are finite, the pixel is counted in
    non_finite["metric"], excluded from the statistics and NaN in the maps."""
    import compare.metrics.comparison as cmp_mod
    from compare.metrics.ciede2000_jit import lab_delta_E_CIE2000_fast as real

    def poisoned(a, b):
        Lab_1, Lab_2, s = real(a, b)
        delta_e = np.array(s.delta_E)            # the kernel's map may be a read-only view
        delta_e[3, 4] = np.nan
        return Lab_1, Lab_2, type(s)(**{**vars(s), "delta_E": delta_e})

    monkeypatch.setattr(cmp_mod, "lab_delta_E_CIE2000_fast", poisoned)
    rgb, ids = _scene()
    with pytest.warns(NumericalWarning, match="non-finite colour difference"):
        c = compare_images(_result(rgb, ids, "reference"), _result(rgb * 1.05, ids), flip=False)
    assert c.non_finite == {"reference": 0, "test": 0, "metric": 1, "excluded": 1}
    assert c.stats["all"]["n"] == H * W - 1 and np.isfinite(c.stats["all"]["max"])
    assert np.isnan(c.maps["delta_e"][3, 4])
