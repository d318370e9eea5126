"""The colour seam of the metrics: XYZ -> Lab with the one shared white, display/scene preparation."""

from __future__ import annotations

import numpy as np
import pytest

from compare.core.colour import D65_XYZ, linear_srgb_to_xyz
from compare.core.errors import InputError
from compare.metrics.lab import XYZ_to_Lab_shared, prepare_xyz


def test_D65_white_is_L100():
    """The display white maps to L* = 100, a* = b* = 0 (CIE 15:2004 §8.2.1: X = X_n etc.).

    1e-10: the white's xy is derived from the same numbers, only float rounding remains.
    """
    np.testing.assert_allclose(XYZ_to_Lab_shared(D65_XYZ), [100, 0, 0], atol=1e-10)
    # and so does linear sRGB (1, 1, 1): the seam's matrix is derived, not the 4-decimal one
    np.testing.assert_allclose(XYZ_to_Lab_shared(linear_srgb_to_xyz(np.ones(3))), [100, 0, 0], atol=1e-10)


def test_XYZ_to_Lab_published_example():
    """colour-science 0.4.7 ``XYZ_to_Lab`` docstring example (D65, Y_n = 1):
    XYZ (0.20654008, 0.12197225, 0.05136952) -> Lab (41.5278752, 52.6385830, 26.9231792).
    atol 1e-6: the example is printed to 7 decimals."""
    Lab = XYZ_to_Lab_shared(np.array([0.20654008, 0.12197225, 0.05136952]))
    np.testing.assert_allclose(Lab, [41.5278752, 52.6385830, 26.9231792], atol=1e-6)


def test_lightness_analytic():
    """L* = 116 (Y/Y_n)^(1/3) - 16 above (6/29)^3, and (29/3)^3 Y/Y_n below (CIE 15:2004 eq. 8.3)."""
    cases = ((0.18, 116 * 0.18 ** (1 / 3) - 16), (0.001, (29 / 3) ** 3 * 0.001),
             (2.0, 116 * 2 ** (1 / 3) - 16))
    for Y, L in cases:
        assert XYZ_to_Lab_shared(D65_XYZ * Y)[0] == pytest.approx(L, abs=1e-9)


def test_prepare_display_clips_and_counts():
    rgb = np.array([[[0.5, 0.5, 0.5], [1.5, 0.2, 0.2], [-0.1, 0.5, 0.5], [np.nan, 0, 0]]])
    xyz, counts = prepare_xyz(linear_srgb_to_xyz(rgb), "display")
    assert (counts.n_finite, counts.over_range, counts.out_of_gamut) == (3, 1, 1)
    np.testing.assert_allclose(xyz[0, 1], linear_srgb_to_xyz(np.array([1.0, 0.2, 0.2])), atol=1e-12)
    np.testing.assert_allclose(xyz[0, 2], linear_srgb_to_xyz(np.array([0.0, 0.5, 0.5])), atol=1e-12)
    assert np.isnan(xyz[0, 3]).all()                 # not repaired: the caller counts it
    assert counts.as_dict()["over_range_fraction"] == pytest.approx(1 / 3)


def test_prepare_scene_keeps_values_and_counts_L_over_100():
    xyz_in = np.stack([D65_XYZ * 0.5, D65_XYZ * 2.0])[None]
    xyz, counts = prepare_xyz(xyz_in, "scene")
    np.testing.assert_array_equal(xyz, xyz_in)
    assert counts.l_star_over_100 == 1 and counts.over_range == 1
    assert XYZ_to_Lab_shared(xyz)[0, 1, 0] > 100


def test_prepare_rejects_unknown_referred():
    with pytest.raises(InputError, match="display"):
        prepare_xyz(np.zeros((1, 1, 3)), "relative")
