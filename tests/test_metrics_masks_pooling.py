"""Region masks from object ids, and pooled statistics with the noise floor."""

from __future__ import annotations

import numpy as np
import pytest

from compare.core.errors import InputError
from compare.metrics.masks import boundary_band, region_masks
from compare.metrics.pooling import pool


def _two_objects(shift=0):
    """12x16 image: object 0 in columns 2..6, object 1 in columns 9..13 (shifted by ``shift``)."""
    ids = np.full((12, 16), -1, dtype=np.int32)
    ids[2:10, 2 + shift:7 + shift] = 0
    ids[2:10, 9:14] = 1
    return ids


def test_boundary_band_marks_both_sides_in_8_neighbourhood():
    ids = np.full((5, 5), -1)
    ids[2, 2] = 0
    band = boundary_band(ids)
    # A single covered pixel: it and all 8 neighbours are within one pixel of the boundary.
    assert band.sum() == 9 and band[1:4, 1:4].all()


def test_region_masks_two_objects():
    ids = _two_objects()
    valid = np.ones(ids.shape, bool)
    m = region_masks(ids, ids, valid)
    assert list(m) == ["all", "background", "interior", "silhouette", "object_0", "object_1"]
    # background, interior and silhouette partition the image when both images agree
    total = m["background"].astype(int) + m["interior"] + m["silhouette"]
    assert (total == 1).all()
    # object k's interior: its 8x5 box minus the one-pixel rim = 6x3
    assert m["object_0"].sum() == 18 and m["object_1"].sum() == 18
    assert (m["object_0"] | m["object_1"]).sum() == m["interior"].sum()
    # silhouette: each box's rim (8x5 - 6x3 = 22) and the ring just outside (10x7 - 8x5 = 30)
    assert m["silhouette"].sum() == 2 * (22 + 30)


def test_region_masks_union_of_both_images_boundaries():
    """An object shifted by one column in the test: the silhouette is the union of both bands,
    and the object's interior is where both images agree, away from either boundary."""
    ref, test = _two_objects(), _two_objects(shift=1)
    m = region_masks(ref, test, np.ones(ref.shape, bool))
    assert (m["silhouette"] == (boundary_band(ref) | boundary_band(test))).all()
    assert m["object_0"].sum() == 6 * 2            # columns 4..5 of rows 3..8
    assert not (m["object_0"] & m["silhouette"]).any()


def test_region_masks_exclude_invalid_and_check_shapes():
    ids = _two_objects()
    valid = np.ones(ids.shape, bool)
    valid[5, 4] = False                             # inside object 0
    m = region_masks(ids, ids, valid)
    assert not any(mask[5, 4] for mask in m.values())
    assert region_masks(None, None, valid).keys() == {"all"}
    with pytest.raises(InputError, match="test_object_id"):
        region_masks(ids, ids[:, :-1], valid)
    with pytest.raises(InputError, match="reference_object_id"):
        region_masks(ids.astype(float), ids, valid)


def test_pool_textbook_percentiles():
    """1..100: mean 50.5, median 50.5; numpy linear (Hyndman & Fan type 7) p95 = 95.05,
    p99 = 99.01; 98 of 100 values above 2 and 99 above 1."""
    v = np.arange(1, 101, dtype=float).reshape(10, 10)
    s = pool(v, np.ones(v.shape, bool))
    assert s["mean"] == 50.5 and s["median"] == 50.5 and s["max"] == 100
    assert s["p95"] == pytest.approx(95.05) and s["p99"] == pytest.approx(99.01)
    assert s["frac_above_1"] == 0.99 and s["frac_above_2"] == 0.98
    assert s.floor == {} and all(r is None for r in s.resolved.values())


def test_pool_noise_floor_is_half_the_half_vs_half_map():
    """Half-vs-half ΔE is ~2x the full reference's error (pooling module docstring): the floor
    of each statistic is that statistic of map / 2, and resolved means 'above the floor'."""
    v = np.full((4, 4), 0.3)
    v[0, 0] = 3.0
    floor = np.full((4, 4), 1.0)                      # half-vs-half 1.0 -> floor 0.5
    s = pool(v, np.ones(v.shape, bool), floor_map=floor)
    assert s.floor["mean"] == 0.5 and s.floor["max"] == 0.5
    assert s.resolved["median"] is False and s.resolved["max"] is True
    d = s.as_dict()
    assert d["noise_floor"]["p95"] == 0.5 and d["floor_source"] == "map"
    sc = pool(v, np.ones(v.shape, bool), floor_scalar=(0.2, 1.0))
    assert sc.floor["mean"] == 0.1 and sc.floor["p99"] == 0.5 and sc.resolved["frac_above_1"] is None


def test_pool_empty_mask():
    s = pool(np.ones((2, 2)), np.zeros((2, 2), bool))
    assert s.n == 0 and s["mean"] is None and s.resolved["mean"] is None


def test_jnd_fractions_follow_the_formula():
    """ΔE00 maps are pooled above 1 and 2 (one and two ΔE00 JNDs); 2.3, the ΔE*ab JND, is a
    threshold only of a CIE 1976 comparison. Two uniform patches 1.5 ΔE*ab apart: 0 above 2.3."""
    from compare.core.colour import linear_srgb_to_xyz
    from compare.metrics import compare_images
    ref = linear_srgb_to_xyz(np.full((8, 8, 3), 0.2))
    test = ref * 1.1
    c00 = compare_images(ref, test, flip=False, banding=False)
    c76 = compare_images(ref, test, flip=False, banding=False, method="CIE 1976")
    assert {"frac_above_1", "frac_above_2"} <= set(c00.stats["all"]) and "frac_above_2_3" not in c00.stats["all"]
    assert "frac_above_2_3" in c76.stats["all"]
    d76 = float(c76.maps["delta_e"][0, 0])
    assert c76.stats["all"]["frac_above_2_3"] == (1.0 if d76 > 2.3 else 0.0)
