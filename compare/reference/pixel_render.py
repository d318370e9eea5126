"""Rendering chosen pixels only: the sample mask of adaptive passes (:mod:`.adaptive`).

``mi.render`` samples every pixel of the film (or of one crop window) equally. An adaptive pass
wants a different count in every tile, so it drives the scene's own sensor, sampler and
integrator from Python over a list of **slots**, each one pixel and ``spp`` samples, as
Mitsuba's ``SamplingIntegrator::render`` does for a whole film (``src/render/integrator.cpp``,
``render_sample``): position = pixel + ``sampler.next_2d()`` (the box filter of the project's
film puts every sample in its own pixel), aperture sample when the sensor needs one, wavelength
sample, ``sensor.sample_ray_differential`` with the differentials scaled by 1/√spp,
``integrator.sample``, the spectrum weighted by the ray weight and converted to XYZ with
``mi.spectrum_to_xyz`` (what the ``xyza`` film stores), alpha = 1 where the path is valid. The
samples are summed per pixel in float64 (``numpy.bincount``).

A slot is a run of ``spp`` consecutive lanes and the sampler is told so (its sample count and
samples per wavefront both ``spp``, as ``render`` sets them), so ``ldsampler`` and
``multijitter`` see the layout they see in ``mi.render`` (lanes pixel-major, one stratified set
per pixel): each slot is a stratified set of its own. The slot list is data, not a constant of
the kernel, so one compiled kernel serves every pass (``tests/test_reference_adaptive.py`` checks the mean
against ``mi.render`` on the same scene).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from compare.core.aligned import aligned_copy


def make_pixel_renderer(mi, mscene) -> Callable[[np.ndarray, int, int], tuple[np.ndarray, np.ndarray]]:
    """``render_pixels(pixels, spp, seed) -> (sums, counts)`` for the loaded scene ``mscene``.

    Parameters (of the returned function)
    ----------
    pixels
        (M,) int flat pixel indices (row-major over the film's W x H), one slot each; a pixel may
        appear more than once.
    spp
        Samples per slot.
    seed
        Sampler seed of the call (calls of one render must use distinct seeds).

    Returns
    -------
    sums
        (H·W, 4) float64 sums over the samples of each pixel of X, Y, Z (the film's XYZ, display
        white Y = 1 as ``mi.render``'s ``xyza`` film) and alpha.
    counts
        (H·W,) float64 samples per pixel (``spp`` x the pixel's slots).
    """
    import drjit as dr
    sensor = mscene.sensors()[0]
    film = sensor.film()
    integrator = mscene.integrator()
    width, height = (int(v) for v in film.crop_size())
    npix = width * height

    def render_pixels(pixels: np.ndarray, spp: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
        pixels = np.asarray(pixels, np.int64)
        sums = np.zeros((npix, 4))
        counts = np.bincount(pixels, minlength=npix).astype(np.float64) * spp
        if pixels.size == 0:
            return sums, counts
        sampler = sensor.sampler().clone()
        sampler.set_sample_count(int(spp))
        # as SamplingIntegrator::render does: the lanes of one slot are the samples 0..spp-1 of
        # one sequence (unset, every lane is sample 0 of a sequence of its own, and ldsampler's
        # stratification is lost: fog_exp's 16-spp pilot had p95 3.79 against 2.30)
        sampler.set_samples_per_wavefront(int(spp))
        # an opaque seed and an aligned pixel buffer: either one as it comes (a literal, any
        # address) would make a call's kernel a new one (2–3 s of compiling for a path tracer)
        sampler.seed(dr.opaque(mi.UInt32, int(seed)), int(pixels.size * spp))
        lane_pixel = np.repeat(pixels, spp)
        idx = mi.UInt32(aligned_copy(lane_pixel, np.uint32))
        pos = mi.Vector2f(mi.Float(idx % width), mi.Float(idx // width)) + sampler.next_2d()
        aperture = sampler.next_2d() if sensor.needs_aperture_sample() else mi.Point2f(0.5)
        t = sensor.shutter_open()
        if sensor.shutter_open_time() > 0:
            t = t + sampler.next_1d() * sensor.shutter_open_time()
        wavelength = sampler.next_1d()
        ray, weight = sensor.sample_ray_differential(t, wavelength, pos / mi.ScalarVector2f(width, height),
                                                     aperture)
        ray.scale_differential(dr.rsqrt(float(spp)))
        spec, valid, _ = integrator.sample(mscene, sampler, ray, sensor.get_medium(), True)
        xyz = mi.spectrum_to_xyz(spec * weight, ray.wavelengths)
        alpha = dr.select(valid, mi.Float(1.0), mi.Float(0.0))
        dr.eval(xyz, alpha)          # one kernel for all four outputs (each read alone re-runs it)
        values = [np.array(xyz[0]), np.array(xyz[1]), np.array(xyz[2]), np.array(alpha)]
        for c, v in enumerate(values):
            sums[:, c] = np.bincount(lane_pixel, weights=v.astype(np.float64), minlength=npix)
        return sums, counts

    return render_pixels
