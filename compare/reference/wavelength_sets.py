"""Wavelength sets: a path evaluated at 4K wavelengths instead of its camera ray's four.

Mitsuba's spectral variants carry four wavelengths per ray (``sample_rgb_spectrum`` of one
sample shifted by 1/4 per lane). The project's integrators (``ladder_direct``, ``ladder_path``,
``fog_path``) can evaluate each path at K such sets, the geometry shared and only spectral
values (BSDF, emitter, medium) evaluated per set, and hand the film the sets' colour: most of
the half-vs-half ΔE00 of the suite's images is colour noise from the wavelengths, and a path
that carries a large share of a pixel's light gives the pixel the colour of its four
(docs/reference.md §5 has the measurements).

Properties read by :func:`wavelength_props`: ``wavelength_sets`` (int ≥ 1, default 1) and
``wavelength_emission`` ("λ v λ v ...", nm and any density scale: the scene's emission, for
line and fluorescent spectra; :func:`wavelength_mixture`).
"""

from __future__ import annotations

import numpy as np


def wavelength_mixture(mi, nodes_nm, density):
    """Half the sensor's wavelength density and half the scene's emission density
    (``nodes_nm``/``density``, piecewise linear, any scale), tabulated on a 1 nm grid plus the
    emission's nodes, as a ``mi.IrregularContinuousDistribution``.

    Lines of a few nanometres get half of the samples (the sensor's density alone finds a 10 nm
    line about once in fifty); a smooth illuminant's mixture is close to the sensor's own. The
    weights are 1/pdf of this tabulation itself, so its resolution changes the noise, never the
    mean.
    """
    lo, hi = float(mi.MI_CIE_MIN), float(mi.MI_CIE_MAX)
    nodes = np.asarray(nodes_nm, np.float64)
    grid = np.unique(np.concatenate([np.arange(lo, hi + 0.5, 1.0), np.clip(nodes, lo, hi)]))
    sensor = np.array(mi.pdf_rgb_spectrum(mi.Float(grid)), dtype=np.float64)
    emit = np.interp(grid, nodes, np.asarray(density, np.float64), left=0.0, right=0.0)
    mix = 0.5 * sensor / np.trapezoid(sensor, grid)
    if np.trapezoid(emit, grid) > 0:
        mix += 0.5 * emit / np.trapezoid(emit, grid)
    return mi.IrregularContinuousDistribution(grid.tolist(), mix.tolist())


def wavelength_props(mi, props) -> tuple[int, object]:
    """(K, mixture or None) from an integrator's properties."""
    sets = max(int(props.get("wavelength_sets", 1)), 1)
    # "λ v λ v ...": a Properties value cannot be a list of any length
    flat = [float(c) for c in str(props.get("wavelength_emission", "")).split()]
    mix = wavelength_mixture(mi, flat[0::2], flat[1::2]) if len(flat) >= 4 else None
    return sets, mix


def sample_wavelength_sets(mi, sampler, wavelengths, active, sets: int, mixture):
    """The wavelength sets a path is evaluated at, with their weights 1/pdf.

    One set and no mixture: the camera ray's own ``wavelengths`` (weights None: the film applies
    them). Otherwise ``sets`` = K sets of four wavelengths, 4K wavelengths stratified in one
    distribution: set k's lane i from (u + (k + iK)/4K) mod 1, u one sample. The distribution is
    the sensor's (Mitsuba's ``sample_rgb_spectrum``, the default sensor's, which every plan of
    the project uses) or ``mixture``. One stratified set in one density keeps the stratification
    that two sets combined by multiple importance would lose (colorchecker under illuminant A,
    64 spp: p95 0.34 against 0.81).

    Returns
    -------
    (list of Spectrum-typed wavelengths in nm, list of Spectrum weights 1/pdf or None)
    """
    import drjit as dr
    if sets == 1 and mixture is None:
        return [wavelengths], None
    u = sampler.next_1d(active)
    lams, weights = [], []
    for k in range(sets):
        lam, pdf = mi.Spectrum(0.0), mi.Spectrum(0.0)
        for i in range(4):
            ui = u + (k + i * sets) / (4.0 * sets)
            ui = ui - dr.floor(ui)
            if mixture is None:
                lam[i] = mi.sample_rgb_spectrum(ui)[0]
            else:
                lam[i], pdf[i] = mixture.sample_pdf(ui)
        if mixture is None:
            pdf = mi.pdf_rgb_spectrum(lam)
        lams.append(lam)
        weights.append(dr.select(pdf > 0, dr.rcp(pdf), 0.0))
    return lams, weights


def film_spectrum(mi, L, lams, weights, wavelengths):
    """The spectrum at the camera ray's ``wavelengths`` that the film turns into the mean of the
    sets' XYZ.

    The film is linear: it adds ``mi.spectrum_to_xyz(w₀·s, λ₀)`` = A·(w₀·s), A the 3×4 matrix of
    the colour matching functions at the ray's four wavelengths (a mean over them), w₀ their
    weights 1/pdf. The sets' estimate is t = mean_k spectrum_to_xyz(w_k·L_k, λ_k); the
    least-norm solution u = Aᵀ(AAᵀ)⁻¹t of A·u = t gives s = u/w₀, which the film turns into t
    exactly, so the image is the sets' unbiased estimate with the film, its alpha and its pixel
    filter unchanged. AAᵀ is invertible whenever the four stratified wavelengths see three
    independent matching-function values (each quarter of the sensor's distribution is sampled
    once; a singular one would give a non-finite pixel, which the passes count).

    Parameters
    ----------
    L
        K spectra, the path's radiance at each set.
    lams, weights
        The sets (:func:`sample_wavelength_sets`).
    wavelengths
        The camera ray's four wavelengths (nm).
    """
    import drjit as dr
    t = mi.Color3f(0.0)
    for Lk, lam, w in zip(L, lams, weights):
        t += mi.spectrum_to_xyz(Lk * w, lam)
    t *= 1.0 / len(L)
    cols = []
    for i in range(4):
        e = mi.Spectrum(0.0)
        e[i] = 1.0
        cols.append(mi.spectrum_to_xyz(e, wavelengths))
    M = mi.Matrix3f(0.0)
    for r in range(3):
        for c in range(3):
            M[r, c] = cols[0][r] * cols[0][c] + cols[1][r] * cols[1][c] \
                + cols[2][r] * cols[2][c] + cols[3][r] * cols[3][c]
    v = dr.rcp(M) @ t
    w0 = 1.0 / mi.pdf_rgb_spectrum(wavelengths)
    out = mi.Spectrum(0.0)
    for i in range(4):
        out[i] = dr.dot(cols[i], v) / w0[i]
    return out


def at_wavelengths(mi, si, lams):
    """``si`` (a surface or medium interaction) once per wavelength set."""
    out = []
    for lam in lams:
        sik = type(si)(si)
        sik.wavelengths = lam
        out.append(sik)
    return out


def bsdf_sample_sets(bsdf, ctx, sis, u1, u2, active):
    """One BSDF sample shared by the sets: the sample record (at the first set's interaction)
    and its weight f·cos/pdf at each set of ``sis``. The same sample numbers give the same
    direction at every set (the project's BSDFs have no dispersion); only the weight differs."""
    bs, weight = bsdf.sample(ctx, sis[0], u1, u2, active)
    return bs, [weight] + [bsdf.sample(ctx, sik, u1, u2, active)[1] for sik in sis[1:]]


def any_nonzero(mi, spectra):
    """Per lane: whether any set's Spectrum (a throughput) has a non-zero wavelength."""
    import drjit as dr
    out = mi.Bool(False)
    for s in spectra:
        out |= dr.any(s != 0.0)
    return out


def largest_value(mi, spectra):
    """Per lane: the largest value over every set's wavelengths (Russian roulette's max β;
    throughputs are ≥ 0)."""
    import drjit as dr
    top = mi.Float(0.0)
    for s in spectra:
        top = dr.maximum(top, dr.max(s))
    return top
