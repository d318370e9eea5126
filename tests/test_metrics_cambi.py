"""CAMBI through the bundled ffmpeg's libvmaf: the frame we hand it, its scores, its failures."""

from __future__ import annotations

import numpy as np
import pytest

import compare.metrics.cambi as cambi_mod
from compare.core.errors import InputError
from compare.metrics.cambi import cambi, display_luma10, libvmaf_missing
from compare.metrics.ramps import CAMBI_SIZE, ramp_set, read_scores


def dark_ramp(width=1920, height=1080, hi=0.05):
    t = np.linspace(0.0, hi, width)
    return np.repeat(np.repeat(t[None, :, None], height, 0), 3, 2)


def test_luma_of_the_display_encoding():
    """Black and white land on BT.709's 10-bit limited-range ends (64, 940); a grey's luma is
    its sRGB code (weights sum to 1); pure green's is 0.7152 of the way (BT.709 item 3.2)."""
    rgb = np.array([[[0, 0, 0], [1, 1, 1], [0.18, 0.18, 0.18], [0, 1, 0]]], dtype=float)
    y = display_luma10(rgb)[0]
    assert y[0] == 64 and y[1] == 940
    assert y[2] == np.rint(64 + 876 * (1.055 * 0.18 ** (1 / 2.4) - 0.055))
    assert y[3] == np.rint(64 + 876 * 0.7152)


def test_continuous_dark_ramp_matches_a_source_build():
    """The unquantized dark ramp (linear 0-0.05, 1920x1080, 10-bit container) scored 5.73 with
    libvmaf 3.2.0 built from the Netflix sources, printed to 2 decimals: the bundled binary and
    our frame agree with that independent build to 0.01."""
    r = cambi(dark_ramp(), enc_bitdepth=10)
    assert r.unavailable is None
    assert r.score == pytest.approx(5.73, abs=0.01)


@pytest.mark.parametrize("name", ["dark_grey/srgb8", "dark_grey/srgb8_dither", "mid_grey/srgb6"])
def test_committed_table_is_reproduced(name):
    """Three cases of the committed table recomputed (the full set is the slow test below):
    CAMBI is deterministic, the table holds 4 decimals, so 1e-3."""
    case = {c.name: c for c in ramp_set()}[name]
    _, _, decoded = case.quantized(*CAMBI_SIZE)
    row = read_scores()[name]
    assert cambi(decoded, enc_bitdepth=case.encoding.bits).score == pytest.approx(row["cambi"], abs=1e-3)
    assert cambi(decoded, enc_bitdepth=case.encoding.bits, max_log_contrast=5).score == pytest.approx(
        row["cambi_mlc5"], abs=1e-3)


@pytest.mark.slow
def test_whole_table_is_reproduced():
    from compare.metrics.ramps import cambi_scores
    table = read_scores()
    for name, row in cambi_scores().items():
        for col, v in row.items():
            assert v == pytest.approx(table[name][col], abs=1e-3), (name, col)


def test_small_image_is_upscaled():
    """192x144 is below CAMBI's 216 px minimum: shown twice as large (nearest), it runs; the
    8-bit dark ramp bands (CAMBI well above its ~5 'slightly annoying'), its dither does not."""
    from compare.metrics.encoding import get_encoding
    rgb = dark_ramp(192, 144)
    _, dec = get_encoding("srgb8").quantize(rgb)
    _, dith = get_encoding("srgb8_dither").quantize(rgb, np.random.default_rng(0))
    r = cambi(dec)
    assert r.settings["upscale"] == 2 and r.settings["frame_px"] == [384, 288]
    assert r.score > 5 > cambi(dith).score


def test_missing_filter_is_reported_not_raised(monkeypatch, tmp_path):
    """An ffmpeg without libvmaf (here a program that lists no filters) or no ffmpeg at all:
    a result with no score and the reason, never an exception."""
    assert "without libvmaf" in libvmaf_missing("/bin/true")
    monkeypatch.setattr(cambi_mod, "ffmpeg_exe", lambda: ("/bin/true", None))
    r = cambi(dark_ramp(256, 32))
    assert r.score is None and "without libvmaf" in r.unavailable
    monkeypatch.setattr(cambi_mod, "ffmpeg_exe", lambda: (None, "imageio-ffmpeg is not installed"))
    assert cambi(dark_ramp(256, 32)).unavailable == "imageio-ffmpeg is not installed"
    assert "could not list" in libvmaf_missing(str(tmp_path / "no-such-ffmpeg"))


def test_timeout_is_reported():
    r = cambi(dark_ramp(), timeout_s=1e-3)
    assert r.score is None and "longer than 0.001 s" in r.unavailable


def test_cambi_input_errors():
    with pytest.raises(InputError, match="exactly one"):
        cambi()
    with pytest.raises(InputError, match="max_log_contrast"):
        cambi(dark_ramp(256, 32), max_log_contrast=6)
    with pytest.raises(InputError, match="non-finite"):
        cambi(np.full((32, 256, 3), np.nan))
    with pytest.raises(InputError, match="10-bit"):
        cambi(luma10=np.full((32, 256), 2000, dtype=np.uint16))
    with pytest.raises(InputError, match="limit"):
        cambi(luma10=np.zeros((4400, 7700), dtype=np.uint16))
