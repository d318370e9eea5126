"""The fused float32 CIEDE2000 kernel: published pairs, and the numpy float64 reference on
random pairs (an independent evaluation of the same equations, with other transcendentals)."""

from __future__ import annotations

import numpy as np
import pytest
from test_metrics_delta_e import _random_pairs, _sharma

from compare.metrics.ciede2000_jit import delta_E_CIE2000_split_fast
from compare.metrics.delta_e import delta_E_CIE2000_split

pytestmark = pytest.mark.drjit


def test_sharma2005_pairs_float32():
    """Sharma, Wu & Dalal (2005) Table 1 in float32, both orders. atol=1e-4 as for float64: the
    table's 4 decimals (5e-5) plus float32 rounding of L* ~ 100 (8e-6) through the formula;
    pair 14 sits on the 180° hue discontinuity and may take either published branch."""
    pair, Lab_1, Lab_2, expected = _sharma()
    ok14 = pair == 14
    for a, b in ((Lab_1, Lab_2), (Lab_2, Lab_1)):
        got = delta_E_CIE2000_split_fast(a.astype(np.float32), b.astype(np.float32)).delta_E
        assert got.dtype == np.float32
        np.testing.assert_allclose(got[~ok14], expected[~ok14], atol=1e-4)
        assert min(abs(got[ok14][0] - 4.8045), abs(got[ok14][0] - 4.7461)) < 1e-4


def test_split_close_to_float64_reference(rng):
    """ΔE00 and its three terms within 1e-4 of the float64 numpy reference, the bound the numpy
    float32 path is held to (float32 Lab rounding ~8e-6 at L* = 100, amplified a few times by
    the formula's divisions; Dr.Jit's sin/cos/atan2/exp add a few ulp). Pairs within 1e-3° of
    the 180° hue discontinuity are left out: there one float32 rounding may flip the branch."""
    Lab_1, Lab_2 = _random_pairs(rng)
    ref = delta_E_CIE2000_split(Lab_1, Lab_2)
    got = delta_E_CIE2000_split_fast(Lab_1.astype(np.float32), Lab_2.astype(np.float32))
    h1 = np.degrees(np.arctan2(Lab_1[:, 2], Lab_1[:, 1]))
    h2 = np.degrees(np.arctan2(Lab_2[:, 2], Lab_2[:, 1]))
    keep = np.abs(np.abs(h1 - h2) - 180) > 1e-3
    for k in ("delta_E", "dL", "dC", "dH"):
        np.testing.assert_allclose(getattr(got, k)[keep], getattr(ref, k)[keep], atol=1e-4, rtol=1e-5)


def test_nan_where_the_reference_has_nan():
    """A NaN channel gives NaN exactly where the numpy reference gives it (L* reaches ΔE and
    ΔL' only; a* or b* every output), at that pixel only; (H, W, 3) in, (H, W) out."""
    Lab = np.full((2, 3, 3), 50.0, np.float32)
    Lab[..., 1] = 10.0
    other = Lab + np.float32(1.0)
    other[1, 2, 0] = np.nan
    other[0, 1, 2] = np.nan
    s = delta_E_CIE2000_split_fast(Lab, other)
    r = delta_E_CIE2000_split(Lab.astype(np.float64), other.astype(np.float64))
    assert s.delta_E.shape == (2, 3)
    for k in ("delta_E", "dL", "dC", "dH"):
        assert np.array_equal(np.isnan(getattr(s, k)), np.isnan(getattr(r, k)))
        assert np.isnan(getattr(s, k)).sum() in (1, 2)


def test_float64_input_runs_the_reference():
    """float64 input is the numpy reference itself, bit for bit."""
    rng = np.random.default_rng(3)
    Lab_1, Lab_2 = _random_pairs(rng, n=100)
    a, b = delta_E_CIE2000_split_fast(Lab_1, Lab_2), delta_E_CIE2000_split(Lab_1, Lab_2)
    assert all(np.array_equal(getattr(a, k), getattr(b, k)) for k in ("delta_E", "dL", "dC", "dH"))


def test_the_fused_kernel_does_not_overflow_where_the_numpy_reference_does_not():
    """Scene-referred highlights reach C* ~ 1e6: C'⁷ overflows float32 above 3.2e5, so the kernel
    writes the ratio as the numpy reference does; both agree there (and stay finite)."""
    from compare.metrics.ciede2000_jit import delta_E_CIE2000_split_fast
    from compare.metrics.delta_e import delta_E_CIE2000_split
    Lab_1 = np.array([[[60.0, 4.0e5, -2.0e5], [50.0, 1.0e6, 3.0e5]]], np.float32)
    Lab_2 = np.array([[[61.0, 4.1e5, -2.1e5], [52.0, 1.1e6, 3.0e5]]], np.float32)
    fast = delta_E_CIE2000_split_fast(Lab_1, Lab_2).delta_E
    ref = delta_E_CIE2000_split(Lab_1, Lab_2).delta_E
    assert np.isfinite(fast).all() and np.isfinite(ref).all()
    np.testing.assert_allclose(fast, ref, rtol=1e-4)        # float32 transcendental differences
