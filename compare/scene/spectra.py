"""Spectra named in a scene: lookup, validation, and their linear sRGB for the heuristic side.

A :class:`compare.scene.model.SpectrumSpec` is resolved here, once, into samples
``(wavelengths_nm, values)`` on the visible range 360..830 nm. Both renderers use those same
samples: the reference hands them to Mitsuba's ``spectrum`` plugin (an irregular, linearly
interpolated spectrum), and the heuristic side receives their linear sRGB, computed by
integrating the same linearly interpolated curve against the CIE 1931 2° colour-matching
functions (colour-science's bundled table, 1 nm steps).

Rules (each documented in ``docs/reference.md``):

-   **Domain.** Samples are restricted to 360..830 nm (the range of the CIE 1931 table and of
    Mitsuba's spectral sampling). A spectrum given on a narrower range is extended by its end
    values (constant extrapolation, colour-science's default ``Extrapolator``).
-   **Named spectra** come only from colour-science's datasets, nothing is downloaded:
    illuminants (``colour.SDS_ILLUMINANTS``: ``A``, ``D65``, ``FL1``..``FL12``, ``LED-B1`` ...),
    light sources (``colour.SDS_LIGHT_SOURCES``) and ColorChecker patches written
    ``"<checker>:<patch>"``, e.g. ``"ColorChecker N Ohta:dark skin"``
    (``colour.SDS_COLOURCHECKERS``). Illuminants and light sources are emission spectra;
    ColorChecker patches are reflectances.
-   **Monochromatic lines** become a narrow triangular band centred on the line, support
    ``±MONOCHROMATIC_HALF_WIDTH_NM`` (so its FWHM equals the half-width, 5 nm). A true Dirac
    line has no value a renderer can sample by wavelength; 5 nm keeps the band's chromaticity
    within 0.001 of the line's (measured in ``tests/test_spectra.py``) while leaving a spectral
    renderer enough wavelength samples inside the band.
-   **Emission** is scaled so that its CIE luminance Y equals the light's ``luminance``
    (display white has Y = 1, docs/design.md §6). **Reflectance** is taken as is (0..1) and its colour
    is the colour of the light it reflects under D65 with Y(D65) = 1.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from compare.core.colour import XYZ_TO_SRGB
from compare.core.errors import InputError
from compare.scene.model import SpectrumSpec

LAMBDA_MIN_NM = 360.0
LAMBDA_MAX_NM = 830.0
MONOCHROMATIC_HALF_WIDTH_NM = 5.0
CMFS_NAME = "CIE 1931 2 Degree Standard Observer"
#: The CIE 1931 primaries of the Wright–Guild experiments (nm): R, G, B.
CIE_1931_PRIMARIES_NM = (700.0, 546.1, 435.8)
ROLES = ("emission", "reflectance")


def cmf_sum(wavelengths_nm: np.ndarray) -> np.ndarray:
    """x̄ + ȳ + z̄ of the CIE 1931 2° observer at ``wavelengths_nm`` (linear between the 1 nm
    table's entries, 0 outside 360–830 nm): how much a wavelength can add to a colour."""
    wl, xyz = _cmfs()
    return np.interp(np.asarray(wavelengths_nm, np.float64), wl, xyz.sum(axis=1), left=0.0, right=0.0)


# --------------------------------------------------------------------------------------------
# Tables (colour-science is imported lazily: it is slow to import and only this module needs it)

@lru_cache(maxsize=1)
def _cmfs() -> tuple[np.ndarray, np.ndarray]:
    """CIE 1931 2° CMFs on 360..830 nm, 1 nm: (wavelengths (471,), xyz_bar (471, 3))."""
    import colour
    cmfs = colour.MSDS_CMFS[CMFS_NAME]
    wl = np.asarray(cmfs.wavelengths, dtype=np.float64)
    keep = (wl >= LAMBDA_MIN_NM) & (wl <= LAMBDA_MAX_NM)
    return wl[keep], np.asarray(cmfs.values, dtype=np.float64)[keep]


def _illuminant_tables() -> dict:
    import colour
    out = dict(colour.SDS_LIGHT_SOURCES)
    out.update(colour.SDS_ILLUMINANTS)          # illuminants win on a (hypothetical) clash
    return out


def _checker_tables() -> dict:
    import colour
    return colour.SDS_COLOURCHECKERS


def named_spectrum_role(name: str) -> str:
    """Return ``"reflectance"`` for a ColorChecker patch, ``"emission"`` for an illuminant.

    Raises
    ------
    InputError
        If ``name`` is not in colour-science's datasets; the message lists what is allowed.
    """
    if ":" in name:
        checker, _, patch = name.partition(":")
        tables = _checker_tables()
        if checker not in tables:
            raise InputError(
                f"spectrum {name!r}: unknown ColorChecker {checker!r}; allowed: "
                f"{', '.join(sorted(tables))} (write '<checker>:<patch>')")
        if patch not in tables[checker]:
            raise InputError(
                f"spectrum {name!r}: unknown patch {patch!r} of {checker!r}; allowed: "
                f"{', '.join(tables[checker])}")
        return "reflectance"
    if name in _illuminant_tables():
        return "emission"
    illum = sorted(_illuminant_tables())
    raise InputError(
        f"spectrum {name!r} is not a colour-science illuminant or light source; allowed "
        f"illuminants include {', '.join(illum[:40])}, ... ({len(illum)} names, "
        "colour.SDS_ILLUMINANTS / colour.SDS_LIGHT_SOURCES), or a ColorChecker patch "
        "'ColorChecker N Ohta:dark skin'")


# --------------------------------------------------------------------------------------------
# Validation

def _validate_named(spec: SpectrumSpec, role: str | None) -> None:
    if not spec.name:
        raise InputError("named spectrum: 'name' is missing")
    got = named_spectrum_role(spec.name)
    if role is not None and got != role:
        raise InputError(
            f"spectrum {spec.name!r} is an {got} spectrum and cannot be used as {role}: "
            "lights take illuminants / light sources, materials take ColorChecker patches "
            "or sampled values")


def _validate_monochromatic(spec: SpectrumSpec, role: str | None) -> None:
    w = spec.wavelength_nm
    if w is None or not np.isfinite(w) or not (LAMBDA_MIN_NM <= w <= LAMBDA_MAX_NM):
        raise InputError(
            f"monochromatic spectrum: wavelength_nm = {w!r} must be in "
            f"[{LAMBDA_MIN_NM:g}, {LAMBDA_MAX_NM:g}] nm")
    if role == "reflectance":
        raise InputError("a monochromatic line is an emission spectrum, not a reflectance")


def _validate_sampled(spec: SpectrumSpec, role: str | None) -> None:
    wl = np.asarray(spec.wavelengths_nm, dtype=np.float64)
    v = np.asarray(spec.values, dtype=np.float64)
    if wl.ndim != 1 or wl.size < 2 or wl.shape != v.shape:
        raise InputError(
            "sampled spectrum: wavelengths_nm and values must be two lists of equal length "
            f">= 2 (got {wl.size} and {v.size})")
    if not (np.all(np.isfinite(wl)) and np.all(np.isfinite(v))):
        raise InputError("sampled spectrum: wavelengths_nm and values must be finite")
    if wl[0] < LAMBDA_MIN_NM or wl[-1] > LAMBDA_MAX_NM or np.any(np.diff(wl) <= 0):
        raise InputError(
            "sampled spectrum: wavelengths_nm must be strictly increasing within "
            f"[{LAMBDA_MIN_NM:g}, {LAMBDA_MAX_NM:g}] nm (got {wl[0]:g}..{wl[-1]:g})")
    if np.any(v < 0):
        raise InputError(f"sampled spectrum: values must be >= 0 (min {v.min():g})")
    if role == "reflectance" and np.any(v > 1):
        raise InputError(
            f"sampled reflectance: values must be in [0, 1] (max {v.max():g})")


def validate_spectrum(spec: SpectrumSpec, role: str | None = None) -> None:
    """Check a spectrum specification; raise :class:`InputError` naming the allowed range.

    Parameters
    ----------
    spec
        The specification (``kind`` "named", "monochromatic" or "sampled").
    role
        ``"emission"``, ``"reflectance"`` or None (either). A named illuminant is not a
        reflectance and a ColorChecker patch is not an emitter; reflectance values must lie in
        [0, 1] (energy conservation); an emission spectrum must have a positive luminance.
    """
    if role is not None and role not in ROLES:
        raise InputError(f"spectrum role {role!r}: allowed {ROLES}")
    if not isinstance(spec, SpectrumSpec):
        raise InputError(f"expected a SpectrumSpec, got {type(spec).__name__}")
    checks = {"named": _validate_named, "monochromatic": _validate_monochromatic, "sampled": _validate_sampled}
    if spec.kind not in checks:
        raise InputError(
            f"spectrum kind {spec.kind!r}: allowed 'named', 'monochromatic', 'sampled'")
    checks[spec.kind](spec, role)
    if role == "emission" and _y_integral(*spectrum_samples(spec)) <= 0:
        raise InputError("emission spectrum has zero luminance in 360..830 nm")


# --------------------------------------------------------------------------------------------
# Samples and integrals

def _restrict(wl: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Restrict samples to [360, 830] nm; extend by the end values where they stop short."""
    lo, hi = LAMBDA_MIN_NM, LAMBDA_MAX_NM
    inside = (wl > lo) & (wl < hi)
    grid = np.concatenate(([lo], wl[inside], [hi]))
    return grid, np.interp(grid, wl, v)          # np.interp extrapolates with the end values


def spectrum_samples(spec: SpectrumSpec) -> tuple[np.ndarray, np.ndarray]:
    """Resolve a spectrum into samples for Mitsuba's irregular ``spectrum`` plugin.

    Returns
    -------
    wavelengths_nm : (N,) float64, strictly increasing, first 360, last 830 (nm).
    values : (N,) float64 >= 0, unscaled (relative SPD for emission, 0..1 for reflectance).
        The spectrum is the linear interpolation of these samples.
    """
    if spec.kind == "named":
        role = named_spectrum_role(spec.name or "")
        if role == "reflectance":
            checker, _, patch = spec.name.partition(":")
            sd = _checker_tables()[checker][patch]
        else:
            sd = _illuminant_tables()[spec.name]
        wl = np.asarray(sd.wavelengths, dtype=np.float64)
        v = np.asarray(sd.values, dtype=np.float64)
    elif spec.kind == "monochromatic":
        c, h = float(spec.wavelength_nm), MONOCHROMATIC_HALF_WIDTH_NM
        tri_wl, tri_v = np.array([c - h, c, c + h]), np.array([0.0, 1.0, 0.0])
        inside = tri_wl[(tri_wl > LAMBDA_MIN_NM) & (tri_wl < LAMBDA_MAX_NM)]
        grid = np.concatenate(([LAMBDA_MIN_NM], inside, [LAMBDA_MAX_NM]))
        # Zero outside the band (not end-value extension): a line emits nothing elsewhere.
        return grid, np.interp(grid, tri_wl, tri_v, left=0.0, right=0.0)
    elif spec.kind == "sampled":
        wl = np.asarray(spec.wavelengths_nm, dtype=np.float64)
        v = np.asarray(spec.values, dtype=np.float64)
    else:
        raise InputError(f"spectrum kind {spec.kind!r}: allowed 'named', 'monochromatic', 'sampled'")
    return _restrict(wl, v)


def _on_cmf_grid(wl: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The linear interpolant of (wl, v) at the CMF grid (1 nm), (471,) float64."""
    grid, _ = _cmfs()
    return np.interp(grid, wl, v)


def _xyz_integral(wl: np.ndarray, v: np.ndarray) -> np.ndarray:
    """∫ v(λ) (x̄, ȳ, z̄)(λ) dλ by the trapezoid rule on 1 nm steps, (3,) float64."""
    grid, xyz_bar = _cmfs()
    return np.trapezoid(_on_cmf_grid(wl, v)[:, None] * xyz_bar, grid, axis=0)


def _y_integral(wl: np.ndarray, v: np.ndarray) -> float:
    return float(_xyz_integral(wl, v)[1])


def emission_samples(spec: SpectrumSpec, luminance: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Emission samples scaled so that ``∫ v ȳ dλ / ∫ ȳ dλ = luminance``.

    That normalisation makes the equal-energy spectrum of value 1 have Y = 1, which is how a
    spectral renderer's XYZ film normalises (Mitsuba divides by its CIE ȳ integral), so the
    returned values give luminance ``luminance`` in the film's units.

    Returns
    -------
    wavelengths_nm : (N,) float64 (nm); values : (N,) float64 >= 0 (relative radiometric units).
    """
    validate_spectrum(spec, "emission")
    wl, v = spectrum_samples(spec)
    grid, xyz_bar = _cmfs()
    y_bar_integral = np.trapezoid(xyz_bar[:, 1], grid)
    return wl, v * (float(luminance) * y_bar_integral / _y_integral(wl, v))


def emission_xyz(spec: SpectrumSpec, luminance: float = 1.0) -> np.ndarray:
    """CIE 1931 XYZ (3,) float64 of an emission spectrum scaled to luminance Y = ``luminance``."""
    validate_spectrum(spec, "emission")
    xyz = _xyz_integral(*spectrum_samples(spec))
    return xyz * (float(luminance) / xyz[1])


def emission_linear_srgb(spec: SpectrumSpec, luminance: float = 1.0) -> tuple[float, float, float]:
    """Linear sRGB (r, g, b) of an emission spectrum scaled to luminance Y = ``luminance``.

    The XYZ of the spectrum (CIE 1931 2°, 360..830 nm) is scaled to Y = ``luminance`` and
    converted with the project's one matrix (:data:`compare.core.colour.XYZ_TO_SRGB`). D65 gives
    (1, 1, 1)·luminance to about 1e-3; saturated spectra (monochromatic lines) give negative
    components: they are out of the sRGB gamut, and that is reported, not clipped.
    """
    return tuple(float(c) for c in XYZ_TO_SRGB @ emission_xyz(spec, luminance))  # type: ignore[return-value]


def reflectance_xyz(spec: SpectrumSpec) -> np.ndarray:
    """CIE XYZ (3,) of a reflectance under D65, normalised so a perfect white has Y = 1.

    ``XYZ = ∫ R S_D65 (x̄, ȳ, z̄) dλ / ∫ S_D65 ȳ dλ`` (CIE 15:2004 §7.1, object colours).
    """
    validate_spectrum(spec, "reflectance")
    wl, r = spectrum_samples(spec)
    d65_wl, d65 = spectrum_samples(SpectrumSpec(kind="named", name="D65"))
    grid, xyz_bar = _cmfs()
    s = np.interp(grid, d65_wl, d65)
    rr = _on_cmf_grid(wl, r)
    num = np.trapezoid((rr * s)[:, None] * xyz_bar, grid, axis=0)
    return num / np.trapezoid(s * xyz_bar[:, 1], grid)


def reflectance_linear_srgb(spec: SpectrumSpec) -> tuple[float, float, float]:
    """Linear sRGB (r, g, b), nominally 0..1, of a reflectance seen under D65 (white Y = 1).

    This is what the heuristic side uses as Ka/Kd for a material with a measured reflectance.
    """
    return tuple(float(c) for c in XYZ_TO_SRGB @ reflectance_xyz(spec))  # type: ignore[return-value]
