"""``fog_path``: a path tracer for one homogeneous medium in an axis-aligned box, in closed form.

Stock ``volpath`` estimates a homogeneous medium with binary events: on every path segment the
free-flight distance either scatters in the medium or reaches the surface, and a shadow ray's
ratio/delta tracking with majorant σt returns a transmittance of 0 or 1. For a homogeneous
medium each of those has a closed form, and this integrator uses them (same physics, same
light transport, lower variance):

* **transmittance** exp(−σt·ℓ) on every segment and shadow ray, ℓ the segment's length inside
  the medium's box (a slab test; the box is no shape of the scene, so ``ray_intersect`` and
  ``ray_test`` see only real surfaces);
* on every path segment of surface distance t_s, **both** events: the surface, weighted by
  T(t_s), and the medium's in-scattering from one distance t in the part of the segment inside
  the box, drawn from the truncated exponential pdf σt·e^(−σt·t)/(1 − T) (forced, or
  truncated, free-flight sampling: Pharr, Jakob & Humphreys, *Physically Based Rendering*,
  3rd ed. §15.2, and Kulla & Fajardo 2012 §3), whose weight T(t)·σs/pdf is the constant
  albedo·(1 − T); next-event estimation at both;
* the path continues from one of the two: the phase function and the BSDF are both sampled,
  and the medium is chosen with probability P = w_m/(w_m + w_s), w_m = ā(1 − T)·(phase
  weight) and w_s = T·(mean BSDF weight) the two continued throughputs (ā the albedo's mean
  over the path's wavelengths); where a segment after the camera's escapes, w_s = T and the
  path ends with probability 1 − P (the escape as an event); the continued throughput is
  divided by P or 1 − P, so the estimator stays unbiased given the two samples (a one-sample
  choice between two estimators, Veach 1997 §9.2.4); Russian roulette as ``volpath`` (after
  ``rr_depth`` scattering events, survival probability min(max β, 0.95));
* except the camera segment (``split_depth`` = 1, the default): where it reaches a surface,
  the path goes on from **both** events, the medium's first and the surface's once that path
  has ended (its start waits in the loop state), each with its full throughput. This is
  splitting (Arvo & Kirk 1990, "Particle transport and image synthesis") at the one vertex
  where the choice's variance is largest: on fog_exp, of the noise a path leaves, the light
  that the medium's branch brings back from the surfaces it reaches was the largest part, and
  nine tenths of its variance was the choice's (docs/reference.md §10);
* emitters: every emitter of the scene is sampled once at every vertex (delta lights by
  next-event estimation only); an emitter that is not a delta light (the environment, area
  emitters) is also found by the scattered ray, with the balance heuristic between the two as
  in Mitsuba's ``path`` integrator (Veach 1997, §9.2);
* phase function isotropic or Henyey & Greenstein (1941), sampled exactly (PBRT §15.2.3);
* depth counted as ``volpath`` counts it: every surface or medium scattering event is one, the
  camera ray's segment is depth 0, next-event estimation at event k needs k + 1 < max_depth.

Properties
----------
``max_depth`` (int, default 8), ``rr_depth`` (int, default 5): as ``volpath``.
``sigma_t`` (float ≥ 0, 1/scene unit), ``albedo`` (a texture or float in [0, 1]: the
single-scattering albedo, an RGB reflectance upsampled to a spectrum as the ``homogeneous``
medium does), ``phase_g`` (float in (−1, 1), 0 isotropic), ``box_min``/``box_max``
(3 floats, the medium's extent).
``equiangular_points`` (string "x y z x y z ...", default none): points (point or spot
lights) toward which a fraction ``equiangular_fraction`` (in (0, 1), default 0.1) of the
medium distances is drawn by equiangular sampling (Kulla & Fajardo 2012), combined with the
exponential by one-sample MIS. The scattering plan gives it every positional light: without
it, a camera ray passing close to a point light has in-scattering ∝ 1/r² sampled by a density
that does not follow it, an estimator of unbounded variance (fireflies; docs/reference.md §10).
``split_depth`` (int ≥ 0, default 1): the first that many segments go on from both events, as
above (each split branch waits in a slot of the loop state, the deepest resumed first); 0 gives
the one-sample choice everywhere. Two measured less efficient than one (fog_exp, 128 px, 64 spp
per half: p95 1.62 against 1.88, for 1.6× the time).
``hide_environment`` (bool): the camera ray's own view of the environment is not counted and
the film's alpha is the camera ray's coverage (the background is composited afterwards);
light the environment sends into the medium or onto surfaces is counted.
"""

from __future__ import annotations

import math

from compare.reference.wavelength_sets import (
    any_nonzero,
    at_wavelengths,
    bsdf_sample_sets,
    film_spectrum,
    largest_value,
    sample_wavelength_sets,
    wavelength_props,
)

#: |g| below which the Henyey–Greenstein inversion loses precision (cancellation in
#: (1 + g² − s²)/2g): such a lobe is sampled uniformly and weighted by its value (unbiased).
HG_ISOTROPIC_BELOW = 1e-3
#: σt·ℓ below which 1 − e^(−x) is taken from its series (float32 1 − e^(−x) loses its digits).
SERIES_BELOW = 1e-4


def _jit():
    """Mitsuba and Dr.Jit, imported when a plugin runs (the active variant's types)."""
    import drjit
    import mitsuba
    return mitsuba, drjit


def one_minus_exp(x):
    """1 − e^(−x) for x ≥ 0, precise for small x."""
    _, dr = _jit()
    return dr.select(x < SERIES_BELOW, x * (1.0 - 0.5 * x), 1.0 - dr.exp(-x))


def _select(mask, a, b):
    """``dr.select`` over a value or a tuple of values (the per-set spectra)."""
    _, dr = _jit()
    if isinstance(a, tuple):
        return tuple(dr.select(mask, x, y) for x, y in zip(a, b))
    return dr.select(mask, a, b)


def _lane_mean(spectrum):
    """The mean of a Spectrum's four wavelength lanes, per path.

    Not ``dr.mean``: over a Spectrum of Dr.Jit arrays it divides by the arrays' width, which
    enters the kernel as a constant, so that every call of a different size compiled a kernel
    of its own (2–3 s each here).
    """
    return (spectrum[0] + spectrum[1] + spectrum[2] + spectrum[3]) * 0.25


def hg_value(g: float, cos_theta):
    """Henyey–Greenstein phase value (1/sr) at cos θ = d_in · d_out (propagation directions)."""
    mi, dr = _jit()
    if g == 0.0:
        return mi.Float(1.0 / (4.0 * math.pi))
    denom = dr.maximum(1.0 + g * g - 2.0 * g * cos_theta, 1e-12)
    return (1.0 - g * g) / (4.0 * math.pi * denom * dr.sqrt(denom))


def hg_sample(g: float, d_in, u):
    """A direction from the lobe around ``d_in`` and its weight value/pdf (1 when exact)."""
    mi, dr = _jit()
    if abs(g) < HG_ISOTROPIC_BELOW:
        d = mi.warp.square_to_uniform_sphere(u)
        return d, hg_value(g, dr.dot(d_in, d)) * (4.0 * math.pi)
    s = (1.0 - g * g) / (1.0 - g + 2.0 * g * u.x)
    cos_t = dr.clip((1.0 + g * g - s * s) / (2.0 * g), -1.0, 1.0)
    sin_t = dr.sqrt(dr.maximum(1.0 - cos_t * cos_t, 0.0))
    phi = 2.0 * math.pi * u.y
    local = mi.Vector3f(sin_t * dr.cos(phi), sin_t * dr.sin(phi), cos_t)
    return mi.Frame3f(d_in).to_world(local), mi.Float(1.0)


class FogPathEstimator:
    """The estimator's methods (copied into the registered integrator class, which holds the
    properties: ``max_depth``, ``rr_depth``, ``sigma_t``, ``g``, ``box_min``, ``box_max``,
    ``hide_environment``, ``albedo``)."""

    # -- closed-form medium -------------------------------------------------------

    def box_interval(self, o, d, tmax):
        """(a, b): the part 0 ≤ a ≤ t ≤ b ≤ tmax of o + t·d inside the box (b ≤ a: none)."""
        mi, dr = _jit()
        a, b = mi.Float(0.0), mi.Float(tmax)
        for k in range(3):
            lo, hi = self.box_min[k], self.box_max[k]
            flat = d[k] == 0.0
            inv = dr.rcp(dr.select(flat, 1.0, d[k]))
            t0, t1 = (lo - o[k]) * inv, (hi - o[k]) * inv
            inside = (o[k] >= lo) & (o[k] <= hi)
            near = dr.select(flat, dr.select(inside, -dr.inf, dr.inf), dr.minimum(t0, t1))
            far = dr.select(flat, dr.select(inside, dr.inf, -dr.inf), dr.maximum(t0, t1))
            a, b = dr.maximum(a, near), dr.minimum(b, far)
        return a, b

    def optical_depth(self, o, d, tmax):
        """σt·ℓ of the segment o + t·d, 0 ≤ t ≤ tmax (ℓ its length inside the box)."""
        _, dr = _jit()
        a, b = self.box_interval(o, d, tmax)
        return self.sigma_t * dr.maximum(b - a, 0.0)

    def albedo_of(self, wavelengths):
        """The single-scattering albedo at the path's wavelengths (a Spectrum in [0, 1])."""
        mi, dr = _jit()
        if self.albedo is None:
            return mi.Spectrum(0.0)
        si = dr.zeros(mi.SurfaceInteraction3f)
        si.wavelengths = wavelengths
        return self.albedo.eval(si)

    def medium_distance(self, sampler, ray, a, b, one_m_T, active):
        """One distance t in [a, b] and its weight e^(−σt(t − a))·σt/pdf(t) (a Float: times the
        albedo, that is e^(−σt(t − a))·σs/pdf(t)).

        Without ``equiangular_points``: the truncated exponential σt e^(−σt(t − a))/(1 − T),
        weight 1 − T. With them: one-sample MIS (the balance heuristic, Veach 1997
        §9.2.4) of that pdf and equiangular sampling toward each point (Kulla & Fajardo 2012,
        eq. 6), a fraction ``equiangular_fraction`` of the samples shared by the points and
        the rest to the exponential.
        """
        mi, dr = _jit()
        sig = max(self.sigma_t, 1e-30)
        u = sampler.next_1d(active) * one_m_T
        t_exp = a - dr.select(u < SERIES_BELOW, -u * (1.0 + 0.5 * u), dr.log(1.0 - u)) / sig
        t_exp = dr.clip(t_exp, a, dr.maximum(b, a))
        if not self.equiangular_points:
            return t_exp, one_m_T
        k = len(self.equiangular_points)
        f = self.equiangular_fraction
        # [0, 1 − f): the exponential; [1 − f + i·f/k, 1 − f + (i + 1)·f/k): point i
        pick = sampler.next_1d(active)
        u_eq = sampler.next_1d(active)
        t, pdf_eq = mi.Float(t_exp), []
        for i, c in enumerate(self.equiangular_points):
            delta, dist, th_a, th_b = self.equiangular_frame(ray, c, a, b)
            t_i = dr.clip(delta + dist * dr.tan(th_a + u_eq * (th_b - th_a)), a, dr.maximum(b, a))
            lo = 1.0 - f + i * f / k
            chosen = (pick >= lo) & ((pick < lo + f / k) | (i == k - 1))
            t = dr.select(chosen, t_i, t)
            pdf_eq.append((delta, dist, th_a, th_b))
        t = dr.select(pick < 1.0 - f, t_exp, t)
        decay = dr.exp(-self.sigma_t * (t - a))
        pdf = (1.0 - f) * sig * decay / dr.maximum(one_m_T, 1e-30)
        for delta, dist, th_a, th_b in pdf_eq:
            width = dr.maximum(th_b - th_a, 1e-12)
            pdf += (f / k) * dist / (width * (dist * dist + (t - delta) ** 2))
        return t, self.sigma_t * decay / dr.maximum(pdf, 1e-30)

    def equiangular_frame(self, ray, c, a, b):
        """Δ (ray distance of the point nearest to c), D (c's distance from the ray) and the
        angles of a and b seen from c, atan((t − Δ)/D) (Kulla & Fajardo 2012 §4)."""
        mi, dr = _jit()
        to_c = mi.Vector3f(c[0], c[1], c[2]) - ray.o
        delta = dr.dot(to_c, ray.d)
        # a light on the ray itself: D = 0 has no angles; a floor far below the scene's size
        dist = dr.maximum(dr.norm(to_c - delta * ray.d), 1e-4)
        return delta, dist, dr.atan((a - delta) / dist), dr.atan((b - delta) / dist)

    # -- next-event estimation ------------------------------------------------------

    def nee(self, scene, sampler, its, shadow_from, scatter, active):
        """Σ over emitters of one light sample: f·L·T/pdf, MIS-weighted for non-delta ones,
        at each wavelength set (a list of Spectra).

        ``its``: the interaction once per set (the first one's sample places the light: an
        emitter samples positions independently of the wavelengths, so the sets share the
        point and its shadow ray); ``scatter(d, active) -> (values, pdf)``: the BSDF·cos or
        phase value per set toward world direction d and the solid-angle pdf of sampling d by
        it; ``shadow_from(p)``: the shadow ray toward point p.
        """
        mi, dr = _jit()
        total = [mi.Spectrum(0.0) for _ in its]
        for emitter in scene.emitters():
            sample = sampler.next_2d(active)
            ds, weight = emitter.sample_direction(its[0], sample, active)
            ok = active & (ds.pdf > 0.0)
            shadow = shadow_from(ds.p)
            ok &= ~scene.ray_test(shadow, ok)
            values, pdf = scatter(ds.d, ok)
            mis = dr.select(ds.delta, 1.0, ds.pdf / dr.maximum(ds.pdf + pdf, 1e-30))
            tr = dr.exp(-self.optical_depth(shadow.o, shadow.d, shadow.maxt))
            for k, itk in enumerate(its):
                if k > 0:
                    _, weight = emitter.sample_direction(itk, sample, ok)
                total[k] += dr.select(ok, values[k] * weight * (mis * tr), 0.0)
        return total

    def emission(self, scene, sis, prev_p, prev_pdf, prev_delta, depth, active):
        """Emitted radiance where the segment ends (surface or environment), balance-weighted
        against the previous vertex's next-event estimation, at each set of ``sis`` (the hit
        once per wavelength set)."""
        mi, dr = _jit()
        si = sis[0]
        emitter = si.emitter(scene, active)
        ok = active & (emitter != None)     # a Dr.Jit pointer array: "is not None" would not vectorise
        if self.hide_environment:
            ok &= si.is_valid() | (depth > 0)
        ref = dr.zeros(mi.Interaction3f)
        ref.p, ref.time, ref.wavelengths = prev_p, si.time, si.wavelengths
        ds = mi.DirectionSample3f(scene, si, ref)
        em_pdf = emitter.pdf_direction(ref, ds, ok & ~prev_delta)
        mis = dr.select(prev_delta, 1.0, prev_pdf / dr.maximum(prev_pdf + em_pdf, 1e-30))
        return [dr.select(ok, emitter.eval(sik, ok) * mis, 0.0) for sik in sis]

    # -- one path segment -----------------------------------------------------------

    def segment(self, scene, sampler, ray, state, albedo, mean_albedo, lams):
        """Trace one segment: both events' light, then one event continues the path.

        ``albedo`` and ``lams``: the medium's albedo and the wavelengths, one per set
        (``mean_albedo`` the albedo's mean over every set's lanes, fixed for the path); in
        ``state`` beta and L are tuples of one Spectrum per set (the sets share every
        geometric decision and differ only in the values of emitters, BSDFs and albedo).
        Returns the continued ray, the state and the slot of the surface branch (pending where
        a segment before ``split_depth`` reached a surface and the medium branch goes on)."""
        mi, dr = _jit()
        beta, L, depth, active, valid, prev_p, prev_pdf, prev_delta = state
        beta, L = list(beta), list(L)
        sets = range(len(lams))
        ctx = mi.BSDFContext()
        si = scene.ray_intersect(ray, active)
        sis = at_wavelengths(mi, si, lams)
        hit = active & si.is_valid()
        valid |= hit & (depth == 0)
        a, b = self.box_interval(ray.o, ray.d, dr.select(hit, si.t, ray.maxt))
        ell = dr.maximum(b - a, 0.0)
        tau = self.sigma_t * ell
        T = dr.exp(-tau)
        one_m_T = one_minus_exp(tau)
        emitted = self.emission(scene, sis, prev_p, prev_pdf, prev_delta, depth, active)
        for k in sets:
            L[k] += beta[k] * T * emitted[k]
        more = active & (depth + 1 < self.max_depth)

        # the medium: one distance on [a, b] and its weight T(t − a)·σs/pdf
        in_medium = more & (mean_albedo * one_m_T > 0.0)
        t_med, w_dist = self.medium_distance(sampler, ray, a, b, one_m_T, in_medium)
        w_med = [alb * w_dist for alb in albedo]
        p_med = ray(t_med)
        mit = dr.zeros(mi.Interaction3f)
        mit.p, mit.time, mit.wavelengths = p_med, ray.time, ray.wavelengths
        mits = at_wavelengths(mi, mit, lams)

        def phase(d, ok):
            v = hg_value(self.g, dr.dot(ray.d, d))
            return [mi.Spectrum(v)] * len(lams), v
        scattered = self.nee(scene, sampler, mits, mit.spawn_ray_to, phase, in_medium)
        for k in sets:
            L[k] += beta[k] * w_med[k] * scattered[k]

        # the surface
        bsdf = si.bsdf(ray)
        smooth = hit & more & mi.has_flag(bsdf.flags(), mi.BSDFFlags.Smooth)

        def surface(d, ok):
            wo = si.to_local(d)
            value, pdf = bsdf.eval_pdf(ctx, sis[0], wo, ok)
            return [value] + [bsdf.eval(ctx, sis[k], wo, ok) for k in sets if k > 0], pdf
        reflected = self.nee(scene, sampler, sis, si.spawn_ray_to, surface, smooth)
        for k in sets:
            L[k] += beta[k] * T * reflected[k]

        # continue from one of them
        d_med, w_phase = hg_sample(self.g, ray.d, sampler.next_2d(in_medium))
        u1, u2 = sampler.next_1d(hit & more), sampler.next_2d(hit & more)
        bs, bw = bsdf_sample_sets(bsdf, ctx, sis, u1, u2, hit & more)
        # the choice follows the two continued throughputs, both already sampled (measured on
        # fog_exp: 1.5x the efficiency of choosing by ā(1 − T) against T alone)
        s_med = mean_albedo * w_dist * w_phase
        s_surf = dr.select(hit & (bs.pdf > 0.0), T * sum(_lane_mean(w) for w in bw) / len(bw), 0.0)
        # a later segment that escapes ends the path with probability T/(w_m + T) (Russian
        # roulette on the escape; measured on fog_exp: the same noise on covered pixels in 60 %
        # of the time); the camera segment always continues (the sky's pixels keep their noise)
        s_surf = dr.select(hit | (depth == 0), s_surf, T)
        p_m = dr.select(in_medium, s_med / dr.maximum(s_med + s_surf, 1e-30), 0.0)
        split = depth < self.split_depth
        if self.split_depth > 0:
            # the camera segment goes on from both events, the medium's now and the surface's
            # from its slot once that path ends: no choice, so no division by its probability
            # (fog_exp, 128 px: 1.9x the efficiency, the choice's variance being most of the noise)
            p_m = dr.select(split, dr.select(in_medium, 1.0, 0.0), p_m)
        go_med = sampler.next_1d(more) < p_m
        surf_ray = si.spawn_ray(si.to_world(bs.wo))
        go_surf = hit & more & ~go_med & (bs.pdf > 0.0)
        go_med &= in_medium
        both = split & go_med & hit & more & (bs.pdf > 0.0)
        slot = (both, surf_ray.o, surf_ray.d, tuple(beta[k] * T * bw[k] for k in sets), si.p, bs.pdf,
                mi.has_flag(bs.sampled_type, mi.BSDFFlags.Delta))
        beta = [dr.select(go_med, beta[k] * w_med[k] * (w_phase / dr.maximum(p_m, 1e-30)),
                          beta[k] * T * bw[k] / dr.maximum(1.0 - p_m, 1e-30)) for k in sets]
        prev_pdf = dr.select(go_med, hg_value(self.g, dr.dot(ray.d, d_med)), bs.pdf)
        prev_delta = dr.select(go_med, False, mi.has_flag(bs.sampled_type, mi.BSDFFlags.Delta))
        prev_p = dr.select(go_med, p_med, si.p)
        o = dr.select(go_med, p_med, surf_ray.o)
        d = dr.select(go_med, d_med, surf_ray.d)
        active = (go_med | go_surf) & any_nonzero(mi, beta)
        new_ray = mi.Ray3f(o, d, dr.largest(mi.Float), ray.time, ray.wavelengths)
        return new_ray, (tuple(beta), tuple(L), depth + 1, active, valid, prev_p, prev_pdf, prev_delta), slot

    def resume_split(self, ray, state, slots):
        """Where a path has ended and a surface branch waits in one of ``slots`` (slot k: the
        branch split off at depth k), go on with the deepest such branch from depth k + 1.

        ``state`` is the loop's (beta, L, depth, active, valid, prev_p, prev_pdf, prev_delta),
        each slot (pending, o, d, beta, prev_p, prev_pdf, prev_delta) as :meth:`segment` made it.
        Returns the next segment's origin, direction and maxt, the state and the slots."""
        mi, dr = _jit()
        beta, L, depth, active, valid, prev_p, prev_pdf, prev_delta = state
        o, d, maxt = ray.o, ray.d, ray.maxt
        out = list(slots)
        for k in reversed(range(len(slots))):
            pending, s_o, s_d, s_beta, s_p, s_pdf, s_delta = slots[k]
            swap = ~active & pending
            o = dr.select(swap, s_o, o)
            d = dr.select(swap, s_d, d)
            maxt = dr.select(swap, dr.largest(mi.Float), maxt)
            beta = _select(swap, s_beta, beta)
            prev_p = dr.select(swap, s_p, prev_p)
            prev_pdf = dr.select(swap, s_pdf, prev_pdf)
            prev_delta = dr.select(swap, s_delta, prev_delta)
            depth = dr.select(swap, k + 1, depth)
            active = active | (swap & any_nonzero(mi, s_beta))
            out[k] = (pending & ~swap, s_o, s_d, s_beta, s_p, s_pdf, s_delta)
        state = (beta, L, depth, active, valid, prev_p, prev_pdf, prev_delta)
        return o, d, maxt, state, out

    def russian_roulette(self, sampler, beta, depth, active):
        """``volpath``'s rule: after rr_depth events survive with min(max β, 0.95)."""
        mi, dr = _jit()
        q = dr.minimum(largest_value(mi, beta), 0.95)
        rr = active & (depth > self.rr_depth)
        active &= (sampler.next_1d(active) < q) | ~rr
        return tuple(dr.select(rr, b / dr.maximum(q, 1e-30), b) for b in beta), active

    # -- the estimator --------------------------------------------------------------

    def sample(self, scene, sampler, ray, medium=None, active=True):
        mi, dr = _jit()
        lams, lam_weights = sample_wavelength_sets(mi, sampler, ray.wavelengths, mi.Bool(active),
                                                   self.wavelength_sets, self.wavelength_distribution)
        K = len(lams)
        albedo = [self.albedo_of(lam) if self.sigma_t > 0.0 else mi.Spectrum(0.0) for lam in lams]
        # fixed for the path: computed once here, not in every iteration of the loop
        mean_albedo = sum(_lane_mean(alb) for alb in albedo) / K
        state0 = (tuple(mi.Spectrum(1.0) for _ in lams), tuple(mi.Spectrum(0.0) for _ in lams),
                  mi.UInt32(0), mi.Bool(active), mi.Bool(False), mi.Point3f(ray.o), mi.Float(0.0),
                  mi.Bool(True))
        n_slots = self.split_depth
        slot0 = (mi.Bool(False), mi.Point3f(0.0), mi.Vector3f(0.0), tuple(mi.Spectrum(0.0) for _ in range(K)),
                 mi.Point3f(0.0), mi.Float(0.0), mi.Bool(False))
        ray0 = mi.Ray3f(ray)

        def cond(sampler, o, d, maxt, *state):
            pending = state[3]
            for k in range(n_slots):
                pending = pending | state[8 + 7 * k]
            return pending

        def body(sampler, o, d, maxt, *state):
            beta, L, depth, active = state[:4]
            slots = [state[8 + 7 * k:15 + 7 * k] for k in range(n_slots)]
            beta, active = self.russian_roulette(sampler, beta, depth, active)
            r = mi.Ray3f(o, d, maxt, ray0.time, ray0.wavelengths)
            r, st, slot = self.segment(scene, sampler, r, (beta, L, depth, active, *state[4:8]), albedo,
                                       mean_albedo, lams)
            for k in range(n_slots):
                put = slot[0] & (depth == k)
                slots[k] = tuple(_select(put, m, s) for m, s in zip(slot, slots[k]))
            o, d, maxt, st, slots = self.resume_split(r, st, slots)
            return (sampler, o, d, maxt, *st, *(v for slot in slots for v in slot))

        slot_labels = tuple(f"slot{k}_{n}" for k in range(n_slots)
                            for n in ("pending", "o", "d", "beta", "p", "pdf", "delta"))
        out = dr.while_loop(state=(sampler, ray0.o, ray0.d, ray0.maxt, *state0, *(slot0 * n_slots)),
                            cond=cond, body=body,
                            labels=("sampler", "o", "d", "maxt", "beta", "L", "depth", "active",
                                    "valid", "prev_p", "prev_pdf", "prev_delta") + slot_labels)
        L, valid = list(out[5]), out[8]
        if lam_weights is not None:
            L = [film_spectrum(mi, L, lams, lam_weights, ray.wavelengths)]
        if not self.hide_environment:
            valid = mi.Bool(active)
        return L[0], valid, []

    def aov_names(self):
        return []

    def to_string(self):
        return (f"FogPath[max_depth={self.max_depth}, sigma_t={self.sigma_t}, g={self.g}, "
                f"box={self.box_min}..{self.box_max}]")


def register_fog_path(mi) -> None:
    """Register the ``fog_path`` integrator for the current variant."""

    class FogPath(mi.SamplingIntegrator):
        def __init__(self, props):
            mi.SamplingIntegrator.__init__(self, props)
            self.max_depth = int(props.get("max_depth", 8))
            self.rr_depth = int(props.get("rr_depth", 5))
            self.sigma_t = float(props.get("sigma_t", 0.0))
            self.g = float(props.get("phase_g", 0.0))
            self.box_min = [float(c) for c in props.get("box_min", [0.0, 0.0, 0.0])]
            self.box_max = [float(c) for c in props.get("box_max", [0.0, 0.0, 0.0])]
            self.hide_environment = bool(props.get("hide_environment", False))
            self.split_depth = int(props.get("split_depth", 1))
            self.equiangular_fraction = float(props.get("equiangular_fraction", 0.1))
            # a string "x y z x y z ...": a Properties value cannot be a list of any length
            flat = [float(c) for c in str(props.get("equiangular_points", "")).split()]
            self.equiangular_points = [flat[i:i + 3] for i in range(0, len(flat) - 2, 3)]
            self.albedo = props.get_texture("albedo") if "albedo" in props else None
            self.wavelength_sets, self.wavelength_distribution = wavelength_props(mi, props)
            if not (math.isfinite(self.sigma_t) and self.sigma_t >= 0.0):
                raise ValueError(f"fog_path: sigma_t = {self.sigma_t!r} must be finite and >= 0")
            if not -1.0 < self.g < 1.0:
                raise ValueError(f"fog_path: phase_g = {self.g!r} must lie in (-1, 1)")
            if mi.variant().startswith("scalar"):
                raise ValueError("fog_path needs a JIT variant (llvm_* or cuda_*), not "
                                 f"{mi.variant()}: render the medium with volpath there")
            if not 0.0 < self.equiangular_fraction < 1.0:
                raise ValueError(f"fog_path: equiangular_fraction = {self.equiangular_fraction!r} "
                                 "must lie in (0, 1)")
            if self.split_depth < 0:
                raise ValueError(f"fog_path: split_depth = {self.split_depth} must be >= 0")
            if self.max_depth < 1:
                raise ValueError(f"fog_path: max_depth = {self.max_depth} must be >= 1")

    # nanobind classes take one base: the estimator's methods are copied in
    for name, method in vars(FogPathEstimator).items():
        if callable(method) and not name.startswith("__"):
            setattr(FogPath, name, method)
    mi.register_integrator("fog_path", lambda props: FogPath(props))
