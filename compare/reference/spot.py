"""``glspot``: a point emitter with OpenGL's spot profile, as a Mitsuba Python plugin.

Mitsuba's ``spot`` ramps linearly in angle between ``beam_width`` and ``cutoff_angle``
(``src/emitters/spot.cpp``); OpenGL's spot factor is ``max(cos θ, 0)^e`` inside the cone and
exactly 0 outside (``cos θ < cos(cutoff)``; OpenGL 2.1 §2.14.1, docs/opengl.md). An angular
intensity profile is physical, so the reference reproduces it exactly:

    radiance arriving at x = I(λ) · spot(θ) / |p - x|²,  spot(θ) = cos^e θ if cos θ >= cos(cutoff) else 0

The effect ladder's lower steps also need OpenGL's own distance attenuation: the optional
``attenuation = [k0, k1, k2]`` replaces 1/d² by 1/(k0 + k1·d + k2·d²), and ``cutoff_deg = 180``
turns the spot factor off (an OpenGL point light).

with θ the angle between the spot axis and the direction from the light to x. The plugin is a
delta-position emitter implementing the methods the ``direct``/``path``/``volpath`` integrators
call (``sample_direction``, ``pdf_direction``, ``eval``, ``sample_wavelengths``,
``sample_position``); light tracing (``sample_ray``) is not supported. Python plugins cost
nothing at run time in the JIT variants (docs/mitsuba.md §2: traced once into the kernel);
in ``scalar_spectral`` they run per sample and are much slower.
"""

from __future__ import annotations

import math

import numpy as np

from compare.heuristic.lighting import attenuation, spot_factor


def register_glspot(mi) -> None:
    """Register ``glspot`` for the current Mitsuba variant (idempotent per variant)."""
    import drjit as dr

    # Bound now, for this variant: ``mi.<name>`` can resolve to another variant's class later
    # (the variant is process-global), and scalar variants have no EmitterPtr.
    scalar = mi.variant().startswith("scalar")
    emitter_ptr = (lambda e: e) if scalar else mi.EmitterPtr

    class GLSpot(mi.Emitter):
        def __init__(self, props):
            super().__init__(props)
            self.m_flags = mi.EmitterFlags.DeltaPosition
            self.intensity = props.get_emissive_texture("intensity", 1.0) \
                if hasattr(props, "get_emissive_texture") else props["intensity"]
            self.pos = [float(c) for c in props["position"]]
            ax = np.asarray([float(c) for c in props["axis"]], dtype=np.float64)
            self.axis = (ax / np.linalg.norm(ax)).tolist()
            self.exponent = float(props["exponent"])
            cutoff = float(props["cutoff_deg"])
            # cutoff 180 is OpenGL's "not a spot": no spot factor at all
            self.is_spot = cutoff < 180.0
            self.cos_cutoff = math.cos(math.radians(cutoff))
            # OpenGL's distance attenuation 1/(k0 + k1 d + k2 d²) (GL 2.1 eq. 2.4); the physical
            # default (0, 0, 1) is the inverse square law.
            k = [float(c) for c in props["attenuation"]] if "attenuation" in props \
                else [0.0, 0.0, 1.0]
            self.k = k

        def _spot(self, cos_theta):
            if not self.is_spot:
                return 1.0 + 0.0 * cos_theta
            # the heuristic's spot factor: strict s > cos cutoff (Mesa's SLT), 0^0 = 1 (GL)
            return spot_factor(cos_theta, self.cos_cutoff, self.exponent)

        def sample_direction(self, it, sample, active=True):
            # Default-constructed and every field set: dr.zeros() cannot build these in the
            # scalar variants.
            ds = mi.DirectionSample3f()
            p = mi.Point3f(*self.pos)
            ds.p = p
            ds.n = mi.Normal3f(0.0)
            ds.uv = mi.Point2f(0.0)
            ds.pdf = mi.Float(1.0)
            ds.delta = mi.Bool(True)
            ds.time = it.time
            v = p - it.p
            dist = dr.norm(v)
            inv = dr.rcp(dist)
            ds.d = v * inv
            ds.dist = dist
            ds.emitter = emitter_ptr(self)
            cos_theta = -dr.dot(ds.d, mi.Vector3f(*self.axis))
            falloff = self._spot(cos_theta)
            si = mi.SurfaceInteraction3f()
            si.wavelengths = it.wavelengths
            si.p = p
            si.t = mi.Float(0.0)
            si.time = it.time
            si.uv = mi.Point2f(0.0)
            att = attenuation(dist, self.k)           # GL 2.1 eq. 2.4, the heuristic's
            value = self.intensity.eval(si, active) * (falloff * att)
            return ds, dr.select(active & (falloff > 0), value, 0.0)

        def pdf_direction(self, it, ds, active=True):
            return mi.Float(0.0)

        def eval(self, si, active=True):
            return mi.Spectrum(0.0)

        def sample_wavelengths(self, si, sample, active=True):
            return self.intensity.sample_spectrum(si, mi.sample_shifted(sample), active)

        def sample_position(self, time, sample, active=True):
            ps = mi.PositionSample3f()
            ps.uv = mi.Point2f(0.5)
            ps.p = mi.Point3f(*self.pos)
            ps.n = mi.Normal3f(*self.axis)
            ps.pdf = mi.Float(1.0)
            ps.delta = mi.Bool(True)
            ps.time = time
            return ps, mi.Float(1.0)

        def sample_ray(self, time, wavelength_sample, spatial_sample, direction_sample, active=True):
            raise NotImplementedError("glspot does not support light tracing (sample_ray)")

        def bbox(self):
            p = mi.ScalarPoint3f(*self.pos)
            return mi.ScalarBoundingBox3f(p, p)

        def traverse(self, callback):
            pass

        def to_string(self):
            return (f"GLSpot[position={self.pos}, axis={self.axis}, exponent={self.exponent}, "
                    f"cos_cutoff={self.cos_cutoff}, attenuation={self.k}]")

    mi.register_emitter("glspot", lambda props: GLSpot(props))
