"""ΔE: published CIEDE2000 pairs, colour-science as an independent oracle, identities."""

from __future__ import annotations

from pathlib import Path

import colour
import numpy as np
import pytest
from colour.difference.delta_e import intermediate_attributes_CIE2000

from compare.core.errors import InputError
from compare.metrics.delta_e import (
    DELTA_E_METHODS,
    delta_E_CIE2000,
    delta_E_CIE2000_split,
    delta_E_map,
    validate_method,
)

SHARMA = Path(__file__).parent / "data" / "ciede2000_sharma.csv"


def _sharma():
    d = np.loadtxt(SHARMA, delimiter=",", comments="#", skiprows=2)
    return d[:, 0].astype(int), d[:, 1:4], d[:, 4:7], d[:, 7]


def _random_pairs(rng, n=20000, spread=5.0):
    """Lab pairs over the whole CIELAB range, with differences from tiny to large."""
    Lab_1 = rng.uniform([0, -120, -120], [100, 120, 120], (n, 3))
    Lab_2 = Lab_1 + rng.normal(0, spread, (n, 3)) * rng.choice([1e-3, 1, 10], (n, 1))
    return Lab_1, Lab_2


def test_delta_E_CIE2000_Sharma2005():
    """Sharma, Wu & Dalal (2005) Table 1, all 34 pairs, both argument orders.

    atol=1e-4: the table gives ΔE00 to 4 decimals (half a unit of the last place is 5e-5;
    colour-science itself reaches 4.95e-5 at pair 23, docs/metrics.md §2).
    """
    pair, Lab_1, Lab_2, expected = _sharma()
    # NOTE: pair 14, (50, -0.001, 2.49) vs (50, 0.001, -2.49), lies on CIEDE2000's hue
    # discontinuity (hue difference 180°). Since numpy 1.24 ``arctan2`` differs by ~1e-14
    # between Linux and macOS/Windows, which flips the mean-hue branch: 4.8045 here (Linux),
    # 4.7461 there (colour-science's test suite drops the pair for that reason). It is kept,
    # with either published-branch value accepted, so the test stays meaningful everywhere.
    ok14 = pair == 14
    for a, b in ((Lab_1, Lab_2), (Lab_2, Lab_1)):
        got = delta_E_CIE2000(a, b)
        np.testing.assert_allclose(got[~ok14], expected[~ok14], atol=1e-4)
        assert min(abs(got[ok14][0] - 4.8045), abs(got[ok14][0] - 4.7461)) < 1e-4


def test_delta_E_CIE2000_matches_colour_science(rng):
    """Same ΔE00 as ``colour.delta_E(..., "CIE 2000")`` to 1e-6 on random pairs.

    Both evaluate the same formula in float64 with the same branch rules; 1e-6 leaves room only
    for rounding (observed ~1e-14) and would catch any branch or constant mistake.
    """
    Lab_1, Lab_2 = _random_pairs(rng)
    np.testing.assert_allclose(delta_E_CIE2000(Lab_1, Lab_2),
                               colour.delta_E(Lab_1, Lab_2, method="CIE 2000"), atol=1e-6, rtol=0)


def test_delta_E_CIE2000_split_matches_colour_terms(rng):
    """ΔL'/S_L, ΔC'/S_C, ΔH'/S_H equal colour-science's intermediate attributes (1e-9: rounding)."""
    Lab_1, Lab_2 = _random_pairs(rng)
    s = delta_E_CIE2000_split(Lab_1, Lab_2)
    x = intermediate_attributes_CIE2000(Lab_1, Lab_2)
    np.testing.assert_allclose(s.dL, x.delta_L_p / x.S_L, atol=1e-9)
    np.testing.assert_allclose(s.dC, x.delta_C_p / x.S_C, atol=1e-9)
    np.testing.assert_allclose(s.dH, x.delta_H_p / x.S_H, atol=1e-9)


def test_delta_E_CIE2000_split_lightness_only():
    """Two neutral greys differ in lightness only: dC = dH = 0 and ΔE00 = |ΔL*| / S_L (Sharma eq. 18)."""
    s = delta_E_CIE2000_split(np.array([40.0, 0, 0]), np.array([42.0, 0, 0]))
    L_bar = 41.0
    S_L = 1 + 0.015 * (L_bar - 50) ** 2 / np.sqrt(20 + (L_bar - 50) ** 2)
    assert s.dC == 0 and s.dH == 0
    assert s.dL == pytest.approx(2.0 / S_L, abs=1e-12)
    assert s.delta_E == pytest.approx(2.0 / S_L, abs=1e-12)


def test_delta_E_CIE2000_split_hue_only_sign():
    """Mirror images about the b* axis have the same L* and C' (C' scales a* only, Sharma
    eq. 3-6): dL = dC = 0, and dH > 0 for the counter-clockwise rotation (hue 76° -> 104°)."""
    Lab = np.array([[60.0, 5.0, 20.0], [60.0, -5.0, 20.0]])
    s = delta_E_CIE2000_split(Lab[0], Lab[1])
    assert abs(s.dL) < 1e-12 and abs(s.dC) < 1e-12 and s.dH > 0
    assert delta_E_CIE2000_split(Lab[1], Lab[0]).dH == pytest.approx(-s.dH, abs=1e-12)


@pytest.mark.parametrize("method", list(DELTA_E_METHODS))
def test_delta_E_identity(method, rng):
    """ΔE(x, x) = 0 exactly, for every method and dtype."""
    Lab = rng.uniform([0, -100, -100], [100, 100, 100], (8, 8, 3))
    for dt in (np.float32, np.float64):
        assert np.all(delta_E_map(Lab.astype(dt), Lab.astype(dt), method) == 0)


def test_delta_E_symmetry(rng):
    """CIE 1976 and CIE 2000 are symmetric; CIE 1994 is not (reference chroma weights it)."""
    Lab_1, Lab_2 = _random_pairs(rng, 2000)
    for m in ("CIE 1976", "CIE 2000"):
        np.testing.assert_allclose(delta_E_map(Lab_1, Lab_2, m), delta_E_map(Lab_2, Lab_1, m),
                                   rtol=1e-6)     # float32 output: relative rounding 6e-8
    d94 = delta_E_map(Lab_1, Lab_2, "CIE 1994")
    assert np.max(np.abs(d94 - delta_E_map(Lab_2, Lab_1, "CIE 1994"))) > 0.1
    np.testing.assert_allclose(d94, colour.delta_E(Lab_1, Lab_2, method="CIE 1994"), rtol=1e-6)


def test_delta_E_CIE2000_float32_close_to_float64(rng):
    """The float32 path stays within 1e-4 of float64: float32 Lab rounding is ~8e-6 at L* = 100,
    amplified by at most a few units through the formula's divisions (observed 4e-5)."""
    Lab_1, Lab_2 = _random_pairs(rng)
    d32 = delta_E_CIE2000(Lab_1.astype(np.float32), Lab_2.astype(np.float32))
    assert d32.dtype == np.float32
    np.testing.assert_allclose(d32, delta_E_CIE2000(Lab_1, Lab_2), atol=1e-4, rtol=1e-5)


def test_delta_E_n_dimensional():
    """One pair tiled to (6, 3) and (2, 3, 3) gives the same answer everywhere (colour's idiom)."""
    _, Lab_1, Lab_2, expected = _sharma()
    for shape in ((6, 3), (2, 3, 3)):
        got = delta_E_CIE2000(np.broadcast_to(Lab_1[0], shape), np.broadcast_to(Lab_2[0], shape))
        np.testing.assert_allclose(got, expected[0], atol=1e-4)


def test_validate_method():
    assert validate_method("cie2000") == "CIE 2000"
    assert validate_method("CIE_1994") == "CIE 1994"
    with pytest.raises(InputError, match="CIE 2000"):
        validate_method("CMC")


def test_delta_E_map_shape_errors():
    with pytest.raises(InputError, match=r"\(4, 4, 3\).*\(4, 5, 3\)"):
        delta_E_map(np.zeros((4, 4, 3)), np.zeros((4, 5, 3)))
    with pytest.raises(InputError):
        delta_E_map(np.zeros((4, 4, 4)), np.zeros((4, 4, 4)))


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_delta_E_CIE2000_finite_far_beyond_the_cielab_range(dtype):
    """Scene-referred highlights reach C* ~ 1e6 and more, where C'^7 overflows float32 (above
    C ≈ 3.2e5) and float64 (above ~1e44). The overflow-free forms give colour-science's float64
    value wherever that is itself finite, and 0 on identical colours everywhere."""
    big = np.array([[50.0, 1e6, -2e5], [3e5, 4e5, 1e5], [1e15, 1e15, 1e15], [1e40, -1e40, 1e39]])
    if dtype is np.float32:
        big = big[:3]                     # 1e40 is not a float32
    other = big * np.array([1.01, 0.98, 1.02])
    Lab_1, Lab_2 = big.astype(dtype), other.astype(dtype)
    same = delta_E_CIE2000(Lab_1, Lab_1)
    assert (same == 0).all()
    got = delta_E_CIE2000(Lab_1, Lab_2)
    assert np.isfinite(got).all()
    with np.errstate(over="ignore", invalid="ignore"):
        want = colour.delta_E(big[:2], other[:2], method="CIE 2000")
    # float32 keeps ~7 digits of each input; ΔE00's terms are ratios of them (relative 1e-5).
    np.testing.assert_allclose(got[:2], want, rtol=1e-5 if dtype is np.float32 else 1e-12)
