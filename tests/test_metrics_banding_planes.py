"""The banding measure's plane-by-plane and fused steps give the values of their direct
formulations bit for bit (the direct ones written out here as the independent reference)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from compare.metrics.banding import _norm_last, gradient_coherence
from compare.metrics.ciede2000_jit import delta_E_CIE2000_split_fast, neighbour_delta_E_CIE2000_fast


def _coherence_direct(Lab, window):
    """‖box mean of J‖ / box mean of ‖J‖ on the (H, W, 6) Jacobian, as first written."""
    Lab64 = np.asarray(Lab, dtype=np.float64)
    dy, dx = np.gradient(Lab64, axis=(0, 1))
    jac = np.concatenate([dy, dx], axis=-1)
    mean_vec = ndimage.uniform_filter(jac, size=(window, window, 1), mode="nearest")
    mean_norm = ndimage.uniform_filter(np.linalg.norm(jac, axis=-1), size=window, mode="nearest")
    with np.errstate(invalid="ignore", divide="ignore"):
        return (np.linalg.norm(mean_vec, axis=-1) / mean_norm).astype(np.float32)


def _lab_image(rng, shape=(40, 57)):
    yy, xx = np.mgrid[0:shape[0], 0:shape[1]]
    Lab = np.stack([20 + 0.8 * xx, 10 - 0.3 * yy, 5 + 0.2 * xx * yy / shape[1]], -1)
    return (Lab + rng.normal(0, 0.4, Lab.shape)).astype(np.float32)


@pytest.mark.parametrize("n", [3, 6])
def test_norm_last_is_numpys_norm(rng, n):
    channels = [rng.normal(size=(50, 30)) for _ in range(n)]
    assert np.array_equal(_norm_last(channels), np.linalg.norm(np.stack(channels, -1), axis=-1))


@pytest.mark.parametrize("window", [1, 3, 7])
def test_coherence_is_the_direct_formula(rng, window):
    Lab = _lab_image(rng)
    Lab[5, 9, 1] = np.nan                      # NaN spreads over its box in both
    with np.errstate(invalid="ignore"):
        got, want = gradient_coherence(Lab, window), _coherence_direct(Lab, window)
    assert np.array_equal(got, want, equal_nan=True)


@pytest.mark.drjit
def test_neighbour_delta_e_is_the_split_of_the_slices(rng):
    Lab = _lab_image(rng, (23, 31))
    gh, gv = neighbour_delta_E_CIE2000_fast(Lab)
    assert np.array_equal(gh, delta_E_CIE2000_split_fast(Lab[:, :-1], Lab[:, 1:]).delta_E)
    assert np.array_equal(gv, delta_E_CIE2000_split_fast(Lab[:-1], Lab[1:]).delta_E)
