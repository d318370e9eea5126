"""Property tests: any finite input gives finite, non-negative ΔE and consistent pooling."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from compare.metrics import compare_images
from compare.metrics.delta_e import delta_E_CIE2000_split

# XYZ from far out of gamut (negative) to 4x over the display white: renderers produce both.
_xyz = arrays(np.float64, st.tuples(st.integers(2, 6), st.integers(2, 6), st.just(3)),
              elements=st.floats(-0.5, 4.0, allow_nan=False, width=32))


@settings(max_examples=25, deadline=None)
@given(_xyz, st.data(), st.sampled_from(["display", "scene"]))
def test_compare_images_finite_for_finite_input(ref, data, referred):
    test = data.draw(arrays(np.float64, ref.shape, elements=st.floats(-0.5, 4.0, allow_nan=False,
                                                                      width=32)))
    ids = data.draw(arrays(np.int32, ref.shape[:2], elements=st.integers(-1, 2)))
    c = compare_images(ref, test, referred=referred, reference_object_id=ids, test_object_id=ids,
                       flip=False)
    for k in ("delta_e", "dL", "dC", "dH", "banding"):
        assert np.isfinite(c.maps[k]).all(), k
    assert (c.maps["delta_e"] >= 0).all()
    s = c.stats["all"]
    assert s["n"] == ref.shape[0] * ref.shape[1]
    assert s["median"] <= s["p95"] <= s["p99"] <= s["max"]
    n_masked = sum(c.stats[m]["n"] for m in ("background", "interior", "silhouette"))
    assert n_masked <= s["n"]                     # disjoint; mismatched coverage is in "all" only


@settings(max_examples=200, deadline=None)
@given(arrays(np.float64, (2, 3), elements=st.floats(-150, 150, allow_nan=False)))
def test_CIE2000_symmetric_and_non_negative(pair):
    pair[:, 0] = np.abs(pair[:, 0]) % 100          # L* in [0, 100)
    a = delta_E_CIE2000_split(pair[0], pair[1])
    b = delta_E_CIE2000_split(pair[1], pair[0])
    assert a.delta_E >= 0 and np.isfinite(a.delta_E)
    # Swapping negates ΔL', ΔC', Δh' and leaves the means and weights unchanged, even on the 180°
    # hue branch (Δh' = 180 becomes -180, sin(±90°) = ±1): equal up to rounding (1e-12).
    assert abs(a.delta_E - b.delta_E) <= 1e-12 * max(1.0, a.delta_E)
