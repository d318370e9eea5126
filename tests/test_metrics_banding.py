"""Banding on synthetic ramps with known answers (an independent prototype's table, gray-step identities)."""

from __future__ import annotations

import numpy as np
import pytest

from compare.core.colour import linear_srgb_to_xyz, srgb_decode
from compare.core.errors import InputError
from compare.metrics.banding import BandingParameters, banding_index
from compare.metrics.encoding import ENCODINGS, encoding_study

# An independent prototype of the measure (a per-row Python loop) used 960x270 ramps. Every row of a horizontal ramp is the same, so
# 16 rows give the same figures (the 7x7 smoothness box is clipped at the border by
# repetition) at 1/17 of the cost; only the dithered ramp, which is random, differs.
W, H = 960, 16


def ramp(hi, colour=(1.0, 1.0, 1.0)):
    """(H, W, 3) linear sRGB ramp from 0 to ``hi`` times ``colour``, left to right."""
    t = np.linspace(0.0, hi, W)
    return np.repeat((t[:, None] * np.asarray(colour))[None], H, axis=0)


@pytest.fixture(scope="module")
def dark():
    return encoding_study(ramp(0.05), ["srgb8", "srgb8_dither", "linear8", "srgb10"], seed=7)


@pytest.fixture(scope="module")
def full():
    return encoding_study(ramp(1.0), ["srgb8", "linear8", "srgb10"])


# (study, encoding): step p50, p95, max, band width px, banded area at 0.3, 0.5, 1.0, from the
# prototype's table (docs/metrics.md §4 shows both). Steps are printed there to 2 decimals: tolerance 0.01 (rounding 0.005 plus
# the prototype's unknown ramp end points, which move a step by a few 1e-3). Areas: 0.02
# absolute (one band of 14 px is 1.5 % of a 960 px row). Band widths: 10 % (the median run
# length moves with where the ramp's end codes fall).
TABLE = {
    ("dark", "srgb8"): (0.31, 0.33, 0.33, 14, 0.85, 0.0, 0.0),
    ("dark", "linear8"): (1.19, 2.13, 2.13, 75, 1.0, 1.0, 0.75),
    ("dark", "srgb10"): (0.08, 0.08, 0.08, 5, 0.0, 0.0, 0.0),
    ("full", "srgb8"): (0.27, 0.40, 0.40, 5, 0.24, 0.0, 0.0),
    ("full", "linear8"): (0.17, 0.76, 1.69, 4, 0.29, 0.15, 0.03),
}


@pytest.mark.parametrize("key", list(TABLE))
def test_banding_matches_research_table(key, dark, full):
    b = {"dark": dark, "full": full}[key[0]][key[1]].banding
    p50, p95, mx, width, a03, a05, a10 = TABLE[key]
    assert b.step_p50 == pytest.approx(p50, abs=0.01)
    assert b.step_p95 == pytest.approx(p95, abs=0.01)
    assert b.step_max == pytest.approx(mx, abs=0.01)
    assert b.band_width_px == pytest.approx(width, rel=0.10)
    for t, expected in zip((0.3, 0.5, 1.0), (a03, a05, a10)):
        assert b.banded_area[t] == pytest.approx(expected, abs=0.02)


def test_float_ramp_has_no_banding():
    """The float reference against itself: every pixel differs from its neighbours, no plateau."""
    xyz = linear_srgb_to_xyz(ramp(0.05))
    b = banding_index(xyz, xyz)
    assert b.smooth_fraction == 1.0           # the whole ramp is a smooth gradient
    assert b.n_edges == 0 and b.step_max is None and b.band_width_px is None
    assert all(v == 0 for v in b.banded_area.values()) and not b.map.any()


def test_banding_orders_encodings(dark):
    """8-bit linear bands more than 8-bit sRGB, which bands more than 10-bit sRGB (the
    largest one-code gray steps are 2.13, 0.40, 0.10 ΔE00 for gray levels)."""
    s8, l8, s10 = dark["srgb8"].banding, dark["linear8"].banding, dark["srgb10"].banding
    assert l8.step_max > s8.step_max > s10.step_max
    assert l8.banded_area[0.3] > s8.banded_area[0.3] > s10.banded_area[0.3]
    assert l8.band_width_px > s8.band_width_px > s10.band_width_px
    # and the per-pixel error against the float image follows the same order
    assert dark["linear8"].delta_e["mean"] > dark["srgb8"].delta_e["mean"] > dark["srgb10"].delta_e["mean"]


def test_dither_removes_plateaus(dark):
    """TPDF dither breaks the plateaus: banded area at 0.3 falls from 0.85 to ~0.005 (the
    prototype: 0.006); 0.03 leaves room for the random draw on a 16-row image."""
    d = dark["srgb8_dither"].banding
    assert d.banded_area[0.3] < 0.03
    assert dark["srgb8"].banding.banded_area[0.3] > 0.8
    assert d.band_width_px == 3                # what little survives is the shortest plateau
    # dither trades banding for noise: its per-pixel ΔE against the float image is larger
    assert dark["srgb8_dither"].delta_e["mean"] > dark["srgb8"].delta_e["mean"]


def test_coloured_ramp_gives_chromatic_steps(full):
    """Gray ramps step all channels together (neutral steps); an orange ramp's channels step at
    different places, so its steps carry chroma/hue (coloured gradients give larger
    and chromatic steps). 1e-6: neutral Lab has a* = b* = 0 up to rounding."""
    orange = encoding_study(ramp(1.0, (1.0, 0.45, 0.1)), ["srgb8"])["srgb8"].banding
    assert full["srgb8"].banding.step_chromatic_p50 < 1e-6
    assert orange.step_chromatic_p50 > 0.1
    assert orange.step_max > full["srgb8"].banding.step_max


def test_banding_index_on_xyz_equals_codes():
    """Runs found from decoded XYZ (within 1e-6) equal runs found from the integer codes."""
    rgb = ramp(0.05)
    codes, decoded = ENCODINGS["srgb8"].quantize(rgb)
    ref, test = linear_srgb_to_xyz(rgb), linear_srgb_to_xyz(decoded).astype(np.float32)
    a = banding_index(ref, test)
    b = banding_index(ref, test, test_codes=codes)
    assert a.n_edges == b.n_edges > 0
    assert a.banded_area == b.banded_area and a.band_width_px == b.band_width_px


def test_smooth_mask_excludes_edges():
    """A hard step (ΔE00 >> g_edge) in the middle of a ramp: pixels within half a 7 px window of
    it are not a smooth gradient; the rest of the ramp is."""
    rgb = ramp(0.2)
    rgb[:, W // 2:] += 0.3
    xyz = linear_srgb_to_xyz(rgb)
    b = banding_index(xyz, xyz)
    cols = b.smooth_mask.all(axis=0)
    assert not cols[W // 2 - 4:W // 2 + 4].any()
    assert cols[:W // 2 - 5].all() and cols[W // 2 + 5:].all()


def test_vertical_ramp_is_measured_along_columns(dark):
    """Transposed ramp, transposed answer: the column pass mirrors the row pass."""
    rgb = ramp(0.05)
    codes, decoded = ENCODINGS["srgb8"].quantize(rgb)
    t = lambda a: np.ascontiguousarray(a.swapaxes(0, 1))
    b = banding_index(linear_srgb_to_xyz(t(rgb)), linear_srgb_to_xyz(t(decoded)), test_codes=t(codes))
    ref = dark["srgb8"].banding
    assert b.n_edges == ref.n_edges and b.banded_area == pytest.approx(ref.banded_area)


def test_banding_nan_pixels_are_left_out():
    xyz = linear_srgb_to_xyz(ramp(0.05))
    test = linear_srgb_to_xyz(ENCODINGS["srgb8"].quantize(ramp(0.05))[1])
    test[3, 100] = np.nan
    b = banding_index(xyz, test)
    assert not b.smooth_mask[3, 100] and np.isfinite(b.map).all()


def test_banding_input_errors():
    z = np.zeros((4, 4, 3))
    with pytest.raises(InputError, match="test_xyz_quantized"):
        banding_index(z, np.zeros((4, 5, 3)))
    with pytest.raises(InputError, match="reference_xyz"):
        banding_index(np.zeros((4, 4)), z)
    with pytest.raises(InputError, match="test_codes"):
        banding_index(z, z, test_codes=np.zeros((4, 4, 3)))
    with pytest.raises(InputError, match="window"):
        BandingParameters(window=4)
    with pytest.raises(InputError, match="encoding"):
        encoding_study(ramp(0.1), ["srgb9"])
    with pytest.raises(InputError, match="non-finite"):
        encoding_study(np.full((4, 4, 3), np.nan))


@pytest.mark.parametrize("name", ["srgb8", "linear8", "srgb10", "lstar8", "srgb6", "srgb5"])
def test_quantizer_round_trips_every_code(name):
    """Decoding code k and quantizing it again gives k back, for every code (exact identity)."""
    enc = ENCODINGS[name]
    table = enc.decode_table()
    codes, decoded = enc.quantize(np.repeat(table[:, None], 3, 1))
    np.testing.assert_array_equal(codes[:, 0], np.arange(2 ** enc.bits))
    np.testing.assert_array_equal(decoded[:, 0], table)


def test_tpdf_dither_is_unbiased(rng):
    """TPDF dither makes the mean code equal the un-rounded value (Lipshitz & Vanderkooy 1992).
    20,000 draws of a value 0.3 code above an integer: the code's standard deviation is
    sqrt(1/12 + 1/6) = 0.5 (rounding plus dither variance), so the mean's is 0.0035; 0.02 is
    over 5 of them."""
    enc = ENCODINGS["srgb8_dither"]
    v = (100.3 / 255) * np.ones((20000, 1, 3))
    codes, _ = enc.quantize(srgb_decode(v), rng)
    assert codes.mean() == pytest.approx(100.3, abs=0.02)
    with pytest.raises(InputError, match="rng"):
        enc.quantize(v)


def test_itp_steps_show_dark_banding(dark):
    """In ΔE_ITP on a 100 cd/m² display the dark 8-bit sRGB steps are 1.7-2.7 JND (BT.2124;
    computed gray step by gray step: 2.7 at k = 10, 1.75 at k = 50), although they are only ~0.31 in
    ΔE00 relative to white; 10-bit divides them by about 4. (The maximum is the step off
    black, code 0 -> 1, which that gray-step table leaves out: PQ's log-like curve makes it huge.)"""
    b8, b10 = dark["srgb8"].banding, dark["srgb10"].banding
    assert 1.5 < b8.step_itp_p50 < 3.0 and b8.step_itp_max > 9.7
    assert b10.step_itp_p50 < b8.step_itp_p50 / 3


def test_lstar_curve_is_cie_lightness():
    """The ``lstar`` curve is CIE L*/100 (CIE 15:2004): 18 % grey is L* 49.496, the toe meets the
    cube root at Y = 216/24389 (L* = 8 exactly), and decoding inverts encoding."""
    from compare.metrics.encoding import lstar_decode, lstar_encode
    assert lstar_encode(0.18) * 100 == pytest.approx(49.496, abs=1e-3)
    assert lstar_encode(216 / 24389) == pytest.approx(0.08, abs=1e-12)
    y = np.linspace(0, 1, 1001)
    np.testing.assert_allclose(lstar_decode(lstar_encode(y)), y, atol=1e-12)
