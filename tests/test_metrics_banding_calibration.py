"""The banding measure against CAMBI on the committed ramp set, and the converged-mask rules."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import spearmanr

from compare.core.colour import linear_srgb_to_xyz
from compare.metrics import compare_images
from compare.metrics.banding import BandingParameters, banding_from_lab, banding_index
from compare.metrics.lab import XYZ_to_Lab_shared
from compare.metrics.ramps import ramp_set, read_scores

# Every row of a horizontal ramp is the same, so 16 rows give the figures of the 1080-row
# frames CAMBI scored (the 7x7 box is clipped at the border by repetition); only the dithered
# cases, which are random, are a 16-row sample of theirs.
W, H = 1920, 16


@pytest.fixture(scope="module")
def scored():
    """case -> (RampCase, BandingResult) for the whole set."""
    out = {}
    for case in ramp_set():
        rgb, codes, decoded = case.quantized(W, H)
        res = banding_from_lab(XYZ_to_Lab_shared(linear_srgb_to_xyz(rgb)), linear_srgb_to_xyz(decoded),
                               codes, codes=True)
        out[case.name] = (case, res)
    return out


@pytest.fixture(scope="module")
def table():
    return read_scores()


def test_table_covers_the_set(table):
    """The committed CAMBI table and the generator describe the same cases, in the same order."""
    assert list(table) == [c.name for c in ramp_set()]
    assert sum(not c.isoluminant for c in ramp_set()) == 28


def test_ranks_the_set_like_cambi(scored, table):
    """Spearman >= 0.85 between banding_score and CAMBI (max_log_contrast 5, which sees coarse
    posterisation) over the 28 luminance ramps; the old headline, the ΔE00 banded area above
    0.5, ranked them 0.57 (the set's table in docs/metrics.md §4), so the test can fail."""
    names = [n for n, (c, _) in scored.items() if not c.isoluminant]
    ours = [scored[n][1].banding_score for n in names]
    cambi = [table[n]["cambi_mlc5"] for n in names]
    assert spearmanr(ours, cambi)[0] >= 0.85
    old = [scored[n][1].banded_area[0.5] for n in names]
    assert spearmanr(old, cambi)[0] < 0.85


def test_dark_srgb8_ramp_is_flagged(scored, table):
    """8-bit sRGB on a dark grey ramp: CAMBI ~21 (strong banding), and so banded here, though
    its ΔE00 steps (0.31) are below every ΔE00 banded-area threshold but 0.3; its dithered
    version is not."""
    assert table["dark_grey/srgb8"]["cambi"] > 15
    b = scored["dark_grey/srgb8"][1]
    assert b.banded and b.visible_area > 0.9 and b.banded_area[0.5] == 0
    assert not scored["dark_grey/srgb8_dither"][1].banded


def test_separates_chromatic_steps_cambi_cannot_see(scored, table):
    """The isoluminant ramp at 8 bits: its luma is constant to within rounding, so CAMBI gives
    it the same score as the 10-bit one (0); the ΔE measure scores the 8-bit steps over 3x the
    10-bit ones, and their chromatic part outweighs the lightness part."""
    assert table["iso_magenta_green/srgb8"]["cambi_mlc5"] == table["iso_magenta_green/srgb10"]["cambi_mlc5"]
    b8, b10 = scored["iso_magenta_green/srgb8"][1], scored["iso_magenta_green/srgb10"][1]
    assert b8.banding_score > 3 * b10.banding_score
    assert b8.step_chromatic_p50 > 2 * b8.step_lightness_p50


def test_flat_noise_is_not_a_gradient(rng):
    """A flat grey with 0.3 % Gaussian noise (Monte Carlo-like): its neighbour ΔE00 (~0.1/px)
    passes the old magnitude test, but the gradient points every way (coherence ~1/7 < 0.5), so
    the mask is empty and the result says 'not measurable' instead of 'no band edges'."""
    rgb = 0.18 * (1 + 0.003 * rng.standard_normal((64, 96, 3)))
    xyz = linear_srgb_to_xyz(rgb)
    b = banding_index(xyz, xyz)
    assert b.smooth_fraction < 0.01
    assert not b.measurable and "not measurable" in b.not_measurable
    assert b.banding_score is None and b.banded_area is None
    loose = banding_index(xyz, xyz, parameters=BandingParameters(coherence=0.0))
    assert loose.smooth_fraction > 0.9                    # what the magnitude test alone accepted


def test_noisy_reference_does_not_hide_banding(rng):
    """compare_images takes the smooth gradients from the test's own float image: a converged
    dark ramp is measured, and banded, against a reference with 2 % noise per channel (median
    ~1.25 ΔE00, where the path-traced suite scenes sit); a mask taken from that reference keeps
    only the darkest columns, where the L* gradient outgrows the noise (< 5 % of the ramp)."""
    t = np.linspace(0, 0.05, 480)
    test = linear_srgb_to_xyz(np.repeat(np.repeat(t[None, :, None], 32, 0), 3, 2))
    noisy = test * (1 + 0.02 * rng.standard_normal(test.shape))
    c = compare_images(noisy, test, flip=False)
    assert c.banding.measurable and c.banding.banded and c.banding.smooth_fraction > 0.9
    assert c.parameters["banding_gradient_source"] == "test_float"
    from_ref = compare_images(noisy, test, flip=False, banding_gradient_xyz=noisy)
    assert from_ref.banding.smooth_fraction < 0.05
