"""The shading kernels' power x^y on both array backends: finite, non-negative, and np.power's value.

np.power (the C library's pow in float64) is the independent implementation. The inputs put
y·log2 x across float64's underflow edge, where Dr.Jit 1.5's LLVM float64 exp2 returns −inf for
exponents in (−1024, −1023.5] (docs/stability.md): a (n·h)^q or spot term there took the whole
light to −inf before the kernel flushed such results to 0.
"""

from __future__ import annotations

import numpy as np
import pytest

from compare.heuristic.arrays import EXP2_UNDERFLOW, DrJitOps, ops_for


def _inputs():
    # exponents t = y·log2 x from −1100 to 0 in steps of 1/8 (the defect's interval is 1/2 wide),
    # for y = 1000 (a shininess) and y = 1e4 (the largest spot exponent), plus the 0^y rules.
    t = np.arange(-1100.0, 0.0, 0.125)
    y = np.concatenate([np.full(t.size, 1e3), np.full(t.size, 1e4), [0.0, 5.0, 0.0]])
    x = np.concatenate([np.exp2(t / 1e3), np.exp2(t / 1e4), [0.0, 0.0, 0.5]])
    return x, y


@pytest.mark.drjit
@pytest.mark.parametrize("dtype", ["float64", "float32"])
def test_drjit_power_never_underflows_to_minus_inf(dtype):
    import drjit as dr
    from drjit.llvm import Float32, Float64

    x, y = _inputs()
    x, y = x.astype(dtype), y.astype(dtype)
    Float = Float64 if dtype == "float64" else Float32
    got = np.asarray(DrJitOps().power(Float(x), Float(y)), dtype=np.float64)
    dr.sync_thread()
    want = np.power(x.astype(np.float64), y.astype(np.float64))
    assert np.isfinite(got).all() and (got >= 0).all()
    # The flushed results are below 2^-1022: exactly 0 here, below 2.3e-308 in np.power.
    flushed = y * np.log2(np.where(x > 0, x, 1.0)) < EXP2_UNDERFLOW
    assert (got[flushed & (x > 0)] == 0).all()
    # Elsewhere a relative error of a few ulps of the *inputs* times the exponent's size: the
    # float32 inputs are rounded (6e-8 relative) and |t| <= 1100 amplifies by ln 2·|t| ≈ 760 in the
    # worst case; float64's rounding (1.1e-16) through the same factor is ~1e-13.
    keep = ~flushed & (want > np.finfo(dtype).tiny)
    rtol = 1e-12 if dtype == "float64" else 3e-4
    np.testing.assert_allclose(got[keep], want[keep], rtol=rtol)
    assert list(got[-3:]) == [1.0, 0.0, want[-1]]   # 0^0 = 1 (GL), 0^5 = 0, 0.5^0 = 1


def test_numpy_power_matches_the_rules():
    x, y = _inputs()
    got = ops_for(x).power(x, y)
    assert np.isfinite(got).all() and (got >= 0).all()
    assert list(got[-3:]) == [1.0, 0.0, 1.0]
