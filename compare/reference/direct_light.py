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
step of a fog scene, whose ``fog`` and ``shadows`` steps use that medium.

A miss returns 0 with ``valid = False``: the film's alpha is the coverage and the background
colour is composited afterwards, as for the stock integrators.
"""

from __future__ import annotations

from compare.heuristic.fog import fog_factor
from compare.reference.gl_material import AMBIENT, EMISSION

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
            ctx = mi.BSDFContext()
            L = mi.Spectrum(0.0)
            for emitter in emitters:
                ds, weight = emitter.sample_direction(si, sampler.next_2d(active), active)
                ok = active & (ds.pdf > 0)
                if visibility:
                    ok &= ~scene.ray_test(si.spawn_ray_to(ds.p), ok)
                f = bsdf.eval(ctx, si, si.to_local(ds.d), ok)
                contrib = f * weight
                if self.sigma_t > 0.0:
                    contrib *= self._transmittance(dr.minimum(ds.dist, self._exit_distance(si.p, ds.d)))
                L += dr.select(ok, contrib, 0.0)
            return L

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
            return dr.select(valid, L, 0.0), valid, []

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
        camera segment from the eye.
        """

        def __init__(self, props):
            LadderDirect.__init__(self, props)
            self.max_depth = int(props.get("max_depth", 8))
            self.rr_depth = int(props.get("rr_depth", 5))

        def sample(self, scene, sampler, ray, medium=None, active=True):
            ctx = mi.BSDFContext()
            env = [e for e in scene.emitters() if e.is_environment()]
            others = [e for e in scene.emitters() if not e.is_environment()]
            si = scene.ray_intersect(ray, active)
            valid = mi.Bool(active) & si.is_valid()
            hit = mi.Bool(valid)
            # camera segment, from the eye (rays start on the near plane)
            T = self._transmittance(dr.norm(si.p - mi.Point3f(*self.eye)))
            L = dr.select(hit, self._fog_colour(si, hit) * (1.0 - T), 0.0)
            beta = mi.Spectrum(T)
            L += dr.select(hit, beta * si.emitter(scene).eval(si, hit), 0.0)
            for depth in range(1, max(self.max_depth, 1)):
                bsdf = si.bsdf(ray)
                L += beta * self._next_event(scene, sampler, si, bsdf, others, hit, True)
                bs, bw = bsdf.sample(ctx, si, sampler.next_1d(hit), sampler.next_2d(hit), hit)
                alive = hit & (bs.pdf > 0) & dr.any(bw != 0)
                beta = dr.select(alive, beta * bw, 0.0)
                if depth >= self.rr_depth:
                    q = dr.minimum(dr.max(beta), 0.95)
                    survive = sampler.next_1d(alive) < q
                    alive &= survive
                    beta = dr.select(alive, beta / dr.maximum(q, 1e-30), 0.0)
                delta = mi.has_flag(bs.sampled_type, mi.BSDFFlags.Delta)
                d = si.to_world(bs.wo)
                p = mi.Point3f(si.p)
                ray = si.spawn_ray(d)
                si = scene.ray_intersect(ray, alive)
                hit = alive & si.is_valid()
                escaped = alive & ~si.is_valid()
                s = dr.select(hit, dr.norm(si.p - p), self._exit_distance(p, d)) \
                    if self.sigma_t > 0.0 else mi.Float(0.0)
                incoming = self._escaped(env, d, si, escaped)
                T = self._transmittance(s) if self.sigma_t > 0.0 else mi.Float(1.0)
                # an emitter reached through a Dirac lobe: next-event estimation could not sample it
                incoming += dr.select(hit & delta, si.emitter(scene).eval(si, hit & delta), 0.0)
                if self.sigma_t > 0.0:
                    L += dr.select(alive, beta * (self._fog_colour(si, alive) * (1.0 - T) + incoming * T), 0.0)
                    beta *= T
                else:
                    L += dr.select(alive, beta * incoming, 0.0)
            return dr.select(valid, L, 0.0), valid, []

        def to_string(self):
            return f"LadderPath[max_depth={self.max_depth}, rr_depth={self.rr_depth}, sigma_t={self.sigma_t}]"

    mi.register_integrator("ladder_direct", lambda props: LadderDirect(props))
    mi.register_integrator("ladder_path", lambda props: LadderPath(props))
