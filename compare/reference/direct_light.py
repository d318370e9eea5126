"""``ladder_direct``: direct light at the visible surface, one effect at a time (a Mitsuba 3 Python integrator).

The lower steps of the effect ladder need estimators that stock Mitsuba does not have: direct
light **without** a visibility test, OpenGL's fog blend on the camera ray, and a homogeneous
medium whose transmittance is evaluated in closed form instead of by free-flight sampling. One
integrator does all of them, chosen by properties:

``lighting = "gl"`` (steps ``model``, ``brdf``)
    OpenGL's sum (GL 2.1 §2.14.1): ``Ke + Ka·A_global + Σ_lights att·spot·(Ka·A_i + f·L_i)``.
    ``Ka``/``Ke`` are the BSDF's attributes (:mod:`.gl_material`); each light is one or more
    emitters whose id ends in a role: ``__gl_ds`` (diffuse and specular colour equal), ``__gl_d``
    / ``__gl_s`` (only the diffuse / specular component of the BSDF), ``__gl_a`` (a light's
    ambient colour, weight π·A_i·att·spot), ``__gl_env`` (a ``constant`` emitter of radiance
    A_global). Every light is summed exactly (delta lights need one sample each).
``lighting = "physical"`` (steps ``lights``, ``fog``, ``shadows``)
    Emission seen directly, every delta or area emitter sampled once
    (``Emitter.sample_direction``), and the environment by one BSDF sample (a Lambertian
    surface under a constant environment is then estimated without variance).
``visibility``
    Shadow rays (``Scene.ray_test``) to lights, area emitters and the environment.
``environment_samples``
    BSDF-sampled directions per sample for the environment and the medium (default 1).
``gl_fog_mode`` (``linear``/``exp``/``exp2``), ``gl_fog_density``, ``gl_fog_start``,
``gl_fog_end``, ``gl_fog_distance`` (``eye_z``/``radial``), ``fog_color``
    OpenGL's blend C = f·C + (1 − f)·C_fog (GL 2.1 §3.10) on the camera ray, the distance
    measured **from the eye** (``eye``, ``view_axis``): Mitsuba's camera rays start at the near
    plane, so ``si.t`` is not the eye distance.
``sigma_t``, ``box_min``, ``box_max``, ``fog_color``
    A homogeneous medium in an axis-aligned box on every segment: along a segment of length s
    inside the box radiance L becomes T·L + (1 − T)·C_fog with T = exp(−σt·s) (closed form: the
    medium's in-scattered source radiance is C_fog, so an infinitely long ray sees the fog
    colour). The camera segment runs from the eye; light segments end at the light or at the
    box; the BSDF-sampled segment brings the medium's own radiance (and the environment's
    through it) to the surface.

``ladder_path`` extends it to full transport (next-event estimation with shadow rays at every
bounce, BSDF sampling to continue, the same closed-form medium on every segment): the ``global``
step of every path-traced scene, and of a fog scene, whose ``fog`` and ``shadows`` steps use
that medium. ``light_vertex`` adds a light-path vertex per sample for point and spot lights,
connected to every camera vertex under the balance heuristic.

``wavelength_sets``, ``wavelength_emission`` (both integrators): a path evaluated at that many
sets of four wavelengths, stratified in the sensor's distribution or in a mixture with the
scene's emission (:mod:`.wavelength_sets`).

A miss returns 0 with ``valid = False``: the film's alpha is the coverage and the background
colour is composited afterwards, as for the stock integrators.
"""

from __future__ import annotations

from compare.heuristic.fog import fog_factor
from compare.reference.gl_material import AMBIENT, EMISSION
from compare.reference.wavelength_sets import (
    any_nonzero,
    at_wavelengths,
    bsdf_sample_sets,
    film_spectrum,
    largest_value,
    sample_wavelength_sets,
    wavelength_props,
)

ROLE_SEP = "__gl_"
ROLES = ("ds", "d", "s", "a", "env")


def role_of(emitter_id: str) -> str | None:
    """The OpenGL role of an emitter from its id suffix (None: a physical emitter)."""
    if ROLE_SEP not in emitter_id:
        return None
    role = emitter_id.rsplit(ROLE_SEP, 1)[1]
    return role if role in ROLES else None


def register_ladder_direct(mi) -> None:
    """Register ``ladder_direct`` and ``ladder_path`` for the current variant."""
    import drjit as dr


    def is_light_vertex_source(emitter) -> bool:
        """Point-like emitters (``point``, ``spot``): the light-vertex connection starts there."""
        flags = emitter.flags()
        return bool(mi.has_flag(flags, mi.EmitterFlags.DeltaPosition))

    def light_vertex_pdf_area(n, d, dist, n_sources):
        """Area density at a surface point (geometric normal ``n``) of the light-vertex
        strategy's first hit: a source chosen uniformly of ``n_sources``, a direction uniform
        on the sphere (1/4π), converted by |cos θ|/dist² (Veach 1997, eq. 8.10)."""
        return dr.abs(dr.dot(n, d)) / (4.0 * dr.pi * n_sources * dr.square(dist))

    def vec(props, name, default):
        return [float(c) for c in props[name]] if name in props else list(default)

    class LadderDirect(mi.SamplingIntegrator):
        def __init__(self, props):
            mi.SamplingIntegrator.__init__(self, props)
            self.lighting = str(props.get("lighting", "physical"))
            self.visibility = bool(props.get("visibility", False))
            self.environment_samples = int(props.get("environment_samples", 1))
            self.gl_fog = str(props.get("gl_fog_mode", "none"))
            self.fog_density = float(props.get("gl_fog_density", 1.0))
            self.fog_start = float(props.get("gl_fog_start", 0.0))
            self.fog_end = float(props.get("gl_fog_end", 1.0))
            self.fog_distance = str(props.get("gl_fog_distance", "eye_z"))
            self.sigma_t = float(props.get("sigma_t", 0.0))
            self.box_min = vec(props, "box_min", (0, 0, 0))
            self.box_max = vec(props, "box_max", (0, 0, 0))
            self.eye = vec(props, "eye", (0, 0, 0))
            self.view_axis = vec(props, "view_axis", (0, 0, -1))
            self.fog_color = props.get_emissive_texture("fog_color") \
                if "fog_color" in props else None
            self.wavelength_sets, self.wavelength_distribution = wavelength_props(mi, props)

        def _wavelength_sets(self, sampler, wavelengths, active):
            """This integrator's wavelength sets (:func:`.wavelength_sets.sample_wavelength_sets`)."""
            return sample_wavelength_sets(mi, sampler, wavelengths, active, self.wavelength_sets,
                                          self.wavelength_distribution)

        # -- pieces ---------------------------------------------------------------------

        def _exit_distance(self, p, d):
            """Distance from p (inside the box) along unit d to the medium box's boundary."""
            t = mi.Float(dr.inf)
            for k in range(3):
                dk = d[k]
                far = dr.select(dk > 0, self.box_max[k], self.box_min[k])
                tk = dr.select(dr.abs(dk) > 1e-12, (far - p[k]) / dk, dr.inf)
                t = dr.minimum(t, dr.maximum(tk, 0.0))
            return t

        def _through_medium(self, L, s, si, active):
            """Radiance L after a segment of length s in the medium: T·L + (1 − T)·C_fog."""
            if self.sigma_t <= 0.0:
                return L
            T = dr.exp(-self.sigma_t * dr.minimum(s, 1e30))
            return L * T + self._fog_colour(si, active) * (1.0 - T)

        def _fog_colour(self, si, active):
            # A black fog colour has no emissive texture (Mitsuba refuses an all-zero one).
            return mi.Spectrum(0.0) if self.fog_color is None else self.fog_color.eval(si, active)

        def _transmittance(self, s):
            if self.sigma_t <= 0.0:
                return 1.0
            return dr.exp(-self.sigma_t * dr.minimum(s, 1e30))

        def _gl_fog_factor(self, c):
            """OpenGL's fog factor f(c), GL 2.1 eqs. 3.24-3.26, clamped to [0, 1]: the heuristic's."""
            return fog_factor(c, self.gl_fog, self.fog_density, self.fog_start, self.fog_end)

        def _gl_terms(self, scene, sampler, si, bsdf, active):
            ctx = mi.BSDFContext()
            ka = bsdf.eval_attribute(AMBIENT, si, active)
            L = bsdf.eval_attribute(EMISSION, si, active)
            for emitter in scene.emitters():
                role = role_of(emitter.id())
                if role is None:
                    continue
                if role == "env":
                    L += ka * emitter.eval(si, active)
                    continue
                ds, weight = emitter.sample_direction(si, sampler.next_2d(active), active)
                ok = active & (ds.pdf > 0)
                if role == "a":
                    L += dr.select(ok, ka * weight * dr.inv_pi, 0.0)
                    continue
                # roles select lobes by type, not by component index (roughplastic lists its
                # glossy coating first, blendbsdf and gl_blinn their diffuse part)
                c = mi.BSDFContext()
                c.type_mask = {"ds": ctx.type_mask, "d": +mi.BSDFFlags.Diffuse,
                               "s": mi.BSDFFlags.Glossy | mi.BSDFFlags.Delta}[role]
                f = bsdf.eval(c, si, si.to_local(ds.d), ok)
                L += dr.select(ok, f * weight, 0.0)
            return L

        def _next_event(self, scene, sampler, si, bsdf, emitters, active, visibility):
            """f·Le·T from every emitter in ``emitters`` to ``si``, one sample each (with a
            shadow ray where ``visibility``; T through the medium where there is one)."""
            return self._next_event_sets(scene, sampler, [si], bsdf, emitters, active, visibility)[0]

        def _next_event_sets(self, scene, sampler, sis, bsdf, emitters, active, visibility, mis=None):
            """:meth:`_next_event` at one surface point seen at several wavelength sets.

            ``sis`` are the same interaction with different ``wavelengths`` (the first one's
            samples place the light; the emitters sample positions independently of the
            wavelengths, so every set shares the point and its shadow ray). ``mis``, where given,
            is ``(pdf_area, connectable, n_sources)``: the area density at the point of the BSDF
            sample that reached it, and where a light-vertex connection could also have made the
            path (not at the first hit, not after a Dirac lobe); there the light of a point-like
            emitter is weighted against that connection by the balance heuristic
            (:meth:`LadderPath._connect`). Returns one spectrum per set."""
            ctx = mi.BSDFContext()
            out = [mi.Spectrum(0.0) for _ in sis]
            si = sis[0]
            for emitter in emitters:
                sample = sampler.next_2d(active)
                ds, weight = emitter.sample_direction(si, sample, active)
                ok = active & (ds.pdf > 0)
                if visibility:
                    ok &= ~scene.ray_test(si.spawn_ray_to(ds.p), ok)
                scale = mi.Float(1.0)
                if self.sigma_t > 0.0:
                    scale *= self._transmittance(dr.minimum(ds.dist, self._exit_distance(si.p, ds.d)))
                if mis is not None and is_light_vertex_source(emitter):
                    pdf_bsdf, connectable, n_sources = mis
                    pdf_light = light_vertex_pdf_area(si.n, ds.d, ds.dist, n_sources)
                    scale *= dr.select(connectable, pdf_bsdf / dr.maximum(pdf_bsdf + pdf_light, 1e-30), 1.0)
                wo = si.to_local(ds.d)
                for k, sik in enumerate(sis):
                    if k > 0:
                        _, weight = emitter.sample_direction(sik, sample, ok)
                    f = bsdf.eval(ctx, sik, wo, ok)
                    out[k] += dr.select(ok, f * weight * scale, 0.0)
            return out

        def _escaped(self, env, d, si, active):
            """Radiance of the environment emitters ``env`` seen along ``d`` where ``active``."""
            incoming = mi.Spectrum(0.0)
            if env:
                esi = dr.zeros(mi.SurfaceInteraction3f)
                esi.wi = -d
                esi.wavelengths = si.wavelengths
                for e in env:
                    incoming += dr.select(active, e.eval(esi, active), 0.0)
            return incoming

        def _physical_terms(self, scene, sampler, si, bsdf, active):
            L = si.emitter(scene).eval(si, active)
            env = [e for e in scene.emitters() if e.is_environment()]
            others = [e for e in scene.emitters() if not e.is_environment()]
            L += self._next_event(scene, sampler, si, bsdf, others, active, self.visibility)
            if env or self.sigma_t > 0.0:
                n = self.environment_samples
                for _ in range(n):
                    L += self._bsdf_sampled_segment(scene, sampler, si, bsdf, env, active) * (1.0 / n)
            return L

        def _bsdf_sampled_segment(self, scene, sampler, si, bsdf, env, active):
            """One BSDF-sampled direction: the environment and the medium seen along it."""
            ctx = mi.BSDFContext()
            bs, bw = bsdf.sample(ctx, si, sampler.next_1d(active), sampler.next_2d(active), active)
            d = si.to_world(bs.wo)
            ok = active & (bs.pdf > 0) & ~mi.has_flag(bs.sampled_type, mi.BSDFFlags.Delta)
            seen = mi.Bool(True)
            s = self._exit_distance(si.p, d) if self.sigma_t > 0.0 else mi.Float(dr.inf)
            if self.visibility:
                hit = scene.ray_intersect(si.spawn_ray(d), ok)
                seen = ~hit.is_valid()
                s = dr.select(seen, s, dr.minimum(hit.t, s))
            incoming = self._through_medium(self._escaped(env, d, si, ok & seen), s, si, ok)
            return dr.select(ok, bw * incoming, 0.0)

        # -- the estimator --------------------------------------------------------------

        def sample(self, scene, sampler, ray, medium=None, active=True):
            si = scene.ray_intersect(ray, active)
            valid = mi.Bool(active) & si.is_valid()
            bsdf = si.bsdf(ray)
            lams, lam_weights = self._wavelength_sets(sampler, ray.wavelengths, valid)
            # every set replays the same sample numbers (a clone of the sampler's state), so the
            # sets see the same light samples and differ only in their wavelengths
            samplers = [sampler] + [sampler.clone() for _ in lams[1:]]
            sis = [si] if lam_weights is None else at_wavelengths(mi, si, lams)
            L = [self._one_set(scene, smp, sik, bsdf, valid) for smp, sik in zip(samplers, sis)]
            out = L[0] if lam_weights is None else film_spectrum(mi, L, lams, lam_weights, ray.wavelengths)
            return dr.select(valid, out, 0.0), valid, []

        def _one_set(self, scene, sampler, si, bsdf, valid):
            """The pixel's estimate at the wavelengths of ``si``: the light terms, then OpenGL's
            fog blend or the closed-form medium on the camera segment."""
            if self.lighting == "gl":
                L = self._gl_terms(scene, sampler, si, bsdf, valid)
            else:
                L = self._physical_terms(scene, sampler, si, bsdf, valid)
            to_p = si.p - mi.Point3f(*self.eye)
            if self.gl_fog != "none":
                if self.gl_fog_distance_is_radial():
                    c = dr.norm(to_p)
                else:
                    c = dr.abs(dr.dot(to_p, mi.Vector3f(*self.view_axis)))
                f = self._gl_fog_factor(c)
                L = L * f + self._fog_colour(si, valid) * (1.0 - f)
            if self.sigma_t > 0.0:
                L = self._through_medium(L, dr.norm(to_p), si, valid)
            return L

        def gl_fog_distance_is_radial(self) -> bool:
            return self.fog_distance == "radial"

        def aov_names(self):
            return []

        def to_string(self):
            return (f"LadderDirect[lighting={self.lighting}, visibility={self.visibility}, "
                    f"gl_fog={self.gl_fog}, sigma_t={self.sigma_t}]")

    class LadderPath(LadderDirect):
        """Full transport: the ``global`` step's path tracer (with the closed-form medium in a fog scene).

        A path tracer with ``max_depth`` counted as Mitsuba does (path segments: 2 is direct
        light only). At every surface interaction **every** non-environment emitter is sampled
        with a shadow ray (next-event estimation), and the BSDF is sampled to continue; an
        emitter hit by a continued path adds nothing (next-event estimation already counted
        it) unless the path got there through a Dirac (delta) lobe, which next-event estimation
        cannot see; the environment is seen only by continued paths that escape, so under a
        constant environment a Lambertian surface's sky light is estimated by cosine-weighted
        sampling, the density the integrand itself has. Stock ``path`` instead picks one
        emitter per vertex at random and samples a constant environment uniformly over the
        sphere with multiple importance sampling (Veach 1997, ch. 9), which for the suite's
        point lights plus sky lowers nothing and adds the choice's variance
        (docs/reference.md §5 has the measurements). Past ``rr_depth`` segments a path
        continues with probability q = min(max(β), 0.95) and its weight is divided by q
        (Russian roulette as Mitsuba's ``path``: unbiased, fewer long paths in closed scenes).
        Every segment passes through the medium in closed form (T·L + (1 − T)·C_fog), the
        camera segment from the eye. With ``light_vertex`` (no medium), point and spot lights
        are also reached through a light-path vertex (:meth:`_connect`); with
        ``wavelength_sets`` every path carries that many sets of four wavelengths.
        """

        def __init__(self, props):
            LadderDirect.__init__(self, props)
            self.max_depth = int(props.get("max_depth", 8))
            self.rr_depth = int(props.get("rr_depth", 5))
            self.light_vertex = bool(props.get("light_vertex", False))

        # -- the light-vertex connection --------------------------------------------------

        def _light_vertex(self, scene, sampler, sources, lams, active):
            """One vertex of a light path: a source chosen uniformly, a direction uniform on
            the sphere, the first surface hit.

            Returns
            -------
            tuple
                ``(si, valid, Li, d_light, pdf_area)``: the hit; where there is one; the
                source's radiance arriving there per wavelength set (I·spot/r², a list of
                spectra); the unit direction from the hit to the source (world); the hit's area
                density under this strategy (:func:`light_vertex_pdf_area`).
            """
            n = len(sources)
            pick = dr.minimum(mi.UInt32(sampler.next_1d(active) * n), n - 1)
            origin = dr.zeros(mi.Interaction3f)
            origin.wavelengths = lams[0]
            pos = mi.Point3f(0.0)
            for k, e in enumerate(sources):
                ds, _ = e.sample_direction(origin, mi.Point2f(0.5), active & (pick == k))
                pos = dr.select(pick == k, ds.p, pos)
            d = mi.warp.square_to_uniform_sphere(sampler.next_2d(active))
            si = scene.ray_intersect(mi.Ray3f(pos, d, 0.0, lams[0]), active)
            ok = active & si.is_valid()
            Li = [mi.Spectrum(0.0) for _ in lams]
            d_light = mi.Vector3f(0.0)
            dist = mi.Float(1.0)
            # the hit carries set 0's wavelengths (the ray's): only the other sets are evaluated again
            others = at_wavelengths(mi, si, lams[1:])
            for k, e in enumerate(sources):
                m = ok & (pick == k)
                ds, w = e.sample_direction(si, mi.Point2f(0.5), m)
                d_light = dr.select(m, ds.d, d_light)
                dist = dr.select(m, ds.dist, dist)
                Li[0] = dr.select(m, w, Li[0])
                for j, sij in enumerate(others, start=1):
                    _, w = e.sample_direction(sij, mi.Point2f(0.5), m)
                    Li[j] = dr.select(m, w, Li[j])
            return si, ok, Li, d_light, light_vertex_pdf_area(si.n, d_light, dist, n)

        def _connect(self, scene, sis, bsdf, y, active):
            """The light-vertex connection at eye vertex ``sis`` (one per wavelength set): the
            path eye → x → y → source.

            Weighted by the balance heuristic against the other way to make the same path, BSDF
            sampling at x then next-event estimation at y (Veach 1997, §10.2: the s = 2
            strategies of bidirectional path tracing; Keller 1997's instant radiosity, one
            virtual light per sample and no clamp). Both strategies sample y, so their densities
            are compared in area measure; the weighted contribution
            f_x·cos_y/r²·f_y·Li / (p_light + p_bsdf·cos_y/r²) stays finite where either density
            vanishes (a connection close to y is left to BSDF sampling, whose density there
            grows as 1/r²). Returns one contribution per set (spectra, to be multiplied by the
            path throughput)."""
            ctx = mi.BSDFContext()
            y_si, y_ok, Li, d_light, pdf_light = y
            si = sis[0]
            v = y_si.p - si.p
            r2 = dr.squared_norm(v)
            w = v * dr.rsqrt(dr.maximum(r2, 1e-30))
            cos_y = dr.abs(dr.dot(y_si.n, w))
            ok = active & y_ok & (r2 > 0) & (cos_y > 0)
            wo = si.to_local(w)
            pdf_bsdf = bsdf.pdf(ctx, si, wo, ok)
            ok &= ~scene.ray_test(si.spawn_ray_to(y_si.p), ok)
            g = cos_y / dr.maximum(r2, 1e-30)
            scale = g / dr.maximum(pdf_light + pdf_bsdf * g, 1e-30)
            y_bsdf = y_si.bsdf()
            y_wo = y_si.to_local(d_light)
            y_view = mi.SurfaceInteraction3f(y_si)      # y seen from x
            y_view.wi = y_si.to_local(-w)
            out = []
            for sik, yk, Lik in zip(sis, at_wavelengths(mi, y_view, [sk.wavelengths for sk in sis]), Li):
                f_x = bsdf.eval(ctx, sik, wo, ok)
                f_y = y_bsdf.eval(ctx, yk, y_wo, ok)
                out.append(dr.select(ok, f_x * f_y * Lik * scale, 0.0))
            return out

        # -- the estimator ----------------------------------------------------------------

        def sample(self, scene, sampler, ray, medium=None, active=True):
            env = [e for e in scene.emitters() if e.is_environment()]
            others = [e for e in scene.emitters() if not e.is_environment()]
            wavelengths = ray.wavelengths
            active = mi.Bool(active)
            lams, lam_weights = self._wavelength_sets(sampler, wavelengths, active)
            K = len(lams)
            sources = [e for e in others if is_light_vertex_source(e)] \
                if self.light_vertex and self.sigma_t <= 0.0 else []
            y = self._light_vertex(scene, sampler, sources, lams, active) if sources else None
            # one symbolic loop iteration per path segment: the kernel holds one segment's code
            # whatever max_depth is (unrolled, the Cornell box's kernel compiled for 7 s)
            state = (sampler, mi.Point3f(ray.o), mi.Vector3f(ray.d), mi.Float(ray.maxt),
                     mi.Point3f(ray.o), mi.UInt32(1), active, mi.Bool(False), mi.Float(0.0),
                     mi.Bool(True), tuple(mi.Spectrum(1.0) for _ in range(K)),
                     tuple(mi.Spectrum(0.0) for _ in range(K)))

            def cond(sampler, o, d, maxt, prev_p, v, active, *rest):
                return active

            def body(*state):
                return self._segment(scene, state, env, others, sources, y, lams, wavelengths)

            out = dr.while_loop(state=state, cond=cond, body=body,
                                labels=("sampler", "o", "d", "maxt", "prev_p", "v", "active", "valid",
                                        "prev_pdf", "prev_delta", "beta", "L"))
            valid, L = out[7], list(out[11])
            result = L[0] if lam_weights is None else film_spectrum(mi, L, lams, lam_weights, wavelengths)
            return dr.select(valid, result, 0.0), valid, []

        def _segment(self, scene, state, env, others, sources, y, lams, wavelengths):
            """One path segment (ending at vertex v, the camera ray's hit being v = 1) and, where
            the path may go on, the work at its vertex: next-event estimation, the light-vertex
            connection, the BSDF sample that continues it, Russian roulette. ``state`` is the
            loop's (sampler, o, d, maxt, prev_p, v, active, valid, prev_pdf, prev_delta, beta,
            L), beta and L one spectrum per wavelength set."""
            sampler, o, d, maxt, prev_p, v, active, valid, prev_pdf, prev_delta, beta, L = state
            beta, L = list(beta), list(L)
            ctx = mi.BSDFContext()
            sets = range(len(lams))
            first = v == 1
            si = scene.ray_intersect(mi.Ray3f(o, d, maxt, 0.0, wavelengths), active)
            hit = active & si.is_valid()
            valid |= hit & first
            escaped = active & ~si.is_valid() & ~first
            sis = at_wavelengths(mi, si, lams)
            if self.sigma_t > 0.0:
                # the camera segment from the eye (rays start on the near plane); later ones from
                # the previous vertex to the hit or to the medium box's boundary
                s = dr.select(first, dr.norm(si.p - mi.Point3f(*self.eye)),
                              dr.select(hit, dr.norm(si.p - prev_p), self._exit_distance(prev_p, d)))
                T = self._transmittance(s)
                seen = dr.select(first, hit, active)
                for k in sets:
                    L[k] += dr.select(seen, beta[k] * self._fog_colour(sis[k], seen) * (1.0 - T), 0.0)
                    beta[k] = beta[k] * T
            # emission: seen by the camera, or reached through a Dirac lobe, which next-event
            # estimation cannot sample; the environment where a continued path escapes
            lit = hit & (first | prev_delta)
            for k in sets:
                L[k] += dr.select(lit, beta[k] * sis[k].emitter(scene).eval(sis[k], lit), 0.0)
                L[k] += dr.select(escaped, beta[k] * self._escaped(env, d, sis[k], escaped), 0.0)
            more = hit & (v < self.max_depth)
            bsdf = si.bsdf()
            mis = None
            if sources:
                pdf_area = prev_pdf * dr.abs(dr.dot(si.n, d)) / dr.maximum(dr.square(si.t), 1e-30)
                mis = (pdf_area, ~first & ~prev_delta, len(sources))
            nee = self._next_event_sets(scene, sampler, sis, bsdf, others, more, True, mis)
            for k in sets:
                L[k] += beta[k] * nee[k]
            if sources:
                conn = self._connect(scene, sis, bsdf, y, more & (v + 1 < self.max_depth))
                for k in sets:
                    L[k] += beta[k] * conn[k]
            u1, u2 = sampler.next_1d(more), sampler.next_2d(more)
            bs, bws = bsdf_sample_sets(bsdf, ctx, sis, u1, u2, more)
            alive = more & (bs.pdf > 0)
            for k in sets:
                beta[k] = dr.select(alive, beta[k] * bws[k], 0.0)
            alive &= any_nonzero(mi, beta)
            roulette = alive & (v >= self.rr_depth)
            q = dr.minimum(largest_value(mi, beta), 0.95)
            alive &= ~roulette | (sampler.next_1d(roulette) < q)
            for k in sets:
                beta[k] = dr.select(roulette, beta[k] / dr.maximum(q, 1e-30), beta[k])
            new_ray = si.spawn_ray(si.to_world(bs.wo))
            delta = mi.has_flag(bs.sampled_type, mi.BSDFFlags.Delta)
            return (sampler, new_ray.o, new_ray.d, mi.Float(new_ray.maxt), mi.Point3f(si.p), v + 1,
                    alive, valid, bs.pdf, delta, tuple(beta), tuple(L))
        def to_string(self):
            return f"LadderPath[max_depth={self.max_depth}, rr_depth={self.rr_depth}, sigma_t={self.sigma_t}]"

    mi.register_integrator("ladder_direct", lambda props: LadderDirect(props))
    mi.register_integrator("ladder_path", lambda props: LadderPath(props))
