"""Tests of compare.scene.spectra against published values and colour-science's own integrator."""

from __future__ import annotations

import colour
import numpy as np
import pytest

from compare.core.errors import InputError
from compare.scene import spectra
from compare.scene.model import SpectrumSpec


def named(name):
    return SpectrumSpec(kind="named", name=name)


def mono(nm):
    return SpectrumSpec(kind="monochromatic", wavelength_nm=nm)


def test_d65_is_display_white():
    # The sRGB matrix is derived from D65 xy (0.3127, 0.3290), a 4-digit rounding of the
    # CIE 1931 integral of the D65 table; that rounding is worth ~3e-4 in RGB, hence 1e-3.
    rgb = spectra.emission_linear_srgb(named("D65"), luminance=2.0)
    np.testing.assert_allclose(rgb, (2.0, 2.0, 2.0), atol=2e-3)


@pytest.mark.parametrize("name", ["A", "FL2", "LED-B1", "D50"])
def test_illuminant_chromaticity_matches_colour_science(name):
    # colour-science's own sd_to_XYZ (ASTM E308 tables) is an independent implementation; the
    # two integrators differ by the quadrature rule, ~1e-4 in xy for 5 nm data.
    sd = colour.SDS_ILLUMINANTS[name]
    ref = colour.XYZ_to_xy(colour.sd_to_XYZ(sd))
    xyz = spectra.emission_xyz(named(name))
    np.testing.assert_allclose(colour.XYZ_to_xy(xyz), ref, atol=5e-4)
    assert xyz[1] == pytest.approx(1.0, abs=1e-12)


def test_illuminant_a_published_chromaticity():
    # CIE 15:2004 Table T.3: illuminant A, CIE 1931 2°: x = 0.44757, y = 0.40745.
    xy = colour.XYZ_to_xy(spectra.emission_xyz(named("A")))
    np.testing.assert_allclose(xy, (0.44757, 0.40745), atol=3e-4)


def test_colorchecker_matches_colour_science():
    # Same independent integrator as above, reflectance under D65, Y(white) = 1.
    cc = colour.SDS_COLOURCHECKERS["ColorChecker N Ohta"]
    d65 = colour.SDS_ILLUMINANTS["D65"]
    for patch in ("dark skin", "blue", "neutral 5 (.70 D)"):
        ref = colour.sd_to_XYZ(cc[patch], illuminant=d65) / 100.0
        got = spectra.reflectance_xyz(named(f"ColorChecker N Ohta:{patch}"))
        np.testing.assert_allclose(got, ref, atol=5e-4)
    rgb = spectra.reflectance_linear_srgb(named("ColorChecker N Ohta:dark skin"))
    assert rgb[0] > rgb[1] > rgb[2] > 0          # a brownish patch, in gamut


def test_perfect_white_reflectance_is_white():
    # R = 1 everywhere reflects D65 itself: same tolerance reason as test_d65_is_display_white.
    rgb = spectra.reflectance_linear_srgb(
        SpectrumSpec(kind="sampled", wavelengths_nm=(360.0, 830.0), values=(1.0, 1.0)))
    np.testing.assert_allclose(rgb, (1, 1, 1), atol=1e-3)


@pytest.mark.parametrize("nm", spectra.CIE_1931_PRIMARIES_NM)
def test_monochromatic_band_sits_on_the_spectral_locus(nm):
    # The triangular band's chromaticity must be that of the line (the CMF value at nm) to
    # within 1e-3 in xy: the documented price of the 5 nm band.
    grid, xyz_bar = spectra._cmfs()
    line = np.array([np.interp(nm, grid, xyz_bar[:, k]) for k in range(3)])
    xyz = spectra.emission_xyz(mono(nm), luminance=1.0)
    np.testing.assert_allclose(colour.XYZ_to_xy(xyz), colour.XYZ_to_xy(line), atol=1e-3)
    assert xyz[1] == pytest.approx(1.0)


def test_cie_primaries_are_out_of_srgb_gamut():
    r = spectra.emission_linear_srgb(mono(700.0))
    g = spectra.emission_linear_srgb(mono(546.1))
    b = spectra.emission_linear_srgb(mono(435.8))
    # Spectral colours lie outside the sRGB triangle: some component must be negative.
    assert r[0] > 0 and min(r[1], r[2]) < 0
    assert g[1] > 0 and min(g[0], g[2]) < 0
    assert b[2] > 0 and b[1] < 0
    # Luminance is preserved exactly through the matrix (Y row of SRGB_TO_XYZ).
    from compare.core.colour import SRGB_TO_XYZ
    for rgb in (r, g, b):
        assert (SRGB_TO_XYZ @ np.array(rgb))[1] == pytest.approx(1.0, abs=1e-9)


def test_emission_samples_normalisation():
    # Equal-energy spectrum of value 1 has Y = 1 by the stated normalisation (an identity).
    wl, v = spectra.emission_samples(
        SpectrumSpec(kind="sampled", wavelengths_nm=(360.0, 830.0), values=(3.0, 3.0)), 1.0)
    np.testing.assert_allclose(v, 1.0, rtol=1e-12)
    wl, v = spectra.emission_samples(named("D65"), 2.5)
    assert wl[0] == 360.0 and wl[-1] == 830.0 and np.all(np.diff(wl) > 0)


@pytest.mark.parametrize("spec, role, words", [
    (named("NOPE"), None, "allowed illuminants"),
    (named("ColorChecker N Ohta:nope"), None, "unknown patch"),
    (named("Nope:dark skin"), None, "unknown ColorChecker"),
    (named("D65"), "reflectance", "cannot be used as reflectance"),
    (named("ColorChecker N Ohta:blue"), "emission", "cannot be used as emission"),
    (mono(900.0), None, "[360, 830]"),
    (mono(float("nan")), None, "[360, 830]"),
    (SpectrumSpec(kind="sampled", wavelengths_nm=(400.0, 300.0), values=(1.0, 1.0)), None,
     "strictly increasing"),
    (SpectrumSpec(kind="sampled", wavelengths_nm=(400.0,), values=(1.0,)), None, ">= 2"),
    (SpectrumSpec(kind="sampled", wavelengths_nm=(400.0, 500.0), values=(-1.0, 1.0)), None, ">= 0"),
    (SpectrumSpec(kind="sampled", wavelengths_nm=(400.0, 500.0), values=(0.5, 1.5)),
     "reflectance", "[0, 1]"),
    (SpectrumSpec(kind="sampled", wavelengths_nm=(400.0, 500.0), values=(0.0, 0.0)),
     "emission", "zero luminance"),
])
def test_bad_spectra_raise_input_error(spec, role, words):
    with pytest.raises(InputError) as e:
        spectra.validate_spectrum(spec, role)
    assert words in str(e.value)


@pytest.mark.parametrize("nm", [360.0, 362.0, 828.0, 830.0])
def test_monochromatic_band_at_the_domain_edges(nm):
    # A line at (or near) the ends of 360..830 keeps its peak and stays a valid, increasing
    # sample set; the part of the band outside the domain is cut (nothing is sampled there).
    wl, v = spectra.spectrum_samples(mono(nm))
    assert wl[0] == 360.0 and wl[-1] == 830.0 and np.all(np.diff(wl) > 0)
    assert np.interp(nm, wl, v) == pytest.approx(1.0)
    assert v.min() >= 0.0 and v.max() == pytest.approx(1.0)
