"""OpenGL's material as Mitsuba 3 Python BSDFs, for the lower steps of the effect ladder.

``gl_blinn``
    OpenGL's own reflection at a surface point (GL 2.1 §2.14.1): the diffuse term
    ``Kd·max(n·l, 0)`` and the **unnormalised** specular term ``Ks·(n·h)^q`` (Blinn, OpenGL's
    lobe) or ``Ks·(r·v)^q`` (Phong, ``light_model.specular = "phong"``), gated by n·l > 0 and a
    non-zero half vector, as the heuristic renderer evaluates them. ``eval`` returns
    ``(Kd·max(n·l, 0) + Ks·spec)/π``: an emitter whose weight is π·L (irradiance π·Ld of a
    directional light, intensity π·Ld·att of a point light) then gives OpenGL's ``Kd·Ld·(n·l) +
    Ks·Ls·spec``. Component 0 is the diffuse term, 1 the specular one, so an integrator can
    weight them by different light colours (OpenGL's per-light diffuse and specular colours).
    The viewer is local (``si.wi``, the true direction to the camera) or infinite (the camera's
    backward axis, OpenGL's (0, 0, 1) in eye space). Two-sided lighting flips the normal on back
    faces (facing from the geometric normal, as OpenGL's window-space winding); one-sided
    lighting keeps the front normal on back faces, as OpenGL does.
``gl_attributes``
    A stock BSDF (``bsdf``) unchanged, plus OpenGL's ambient reflectance and emission.

Both carry ``Ka`` and ``Ke`` as attributes (``eval_attribute("ambient")``,
``eval_attribute("emission")``) that :mod:`.direct_light` reads: OpenGL's ambient and emission
terms are not reflection of incident light, so they are not part of ``eval``.

Pitfall (measured): an ``rgb`` property reaches a Python plugin as a colour, not a texture;
``Properties.get_texture`` gives the reflectance upsampling and ``get_emissive_texture`` the
illuminant one (D65-based, as stock emitters use), so ``Ke`` matches an ``area`` emitter's.
"""

from __future__ import annotations

from compare.heuristic.lighting import specular_factor

#: Attribute names the integrator reads.
AMBIENT, EMISSION = "ambient", "emission"


def _texture(props, name: str, emissive: bool = False):
    if name not in props:
        return None
    return props.get_emissive_texture(name) if emissive else props.get_texture(name)


def register_gl_material(mi) -> None:
    """Register ``gl_blinn`` and ``gl_attributes`` for the current variant."""
    attributes, eval_attribute = _attribute_methods(mi)
    blinn = _gl_blinn_class(mi, attributes, eval_attribute)
    wrapper = _gl_attributes_class(mi, attributes, eval_attribute)
    mi.register_bsdf("gl_blinn", lambda props: blinn(props))
    mi.register_bsdf("gl_attributes", lambda props: wrapper(props))


def _attribute_methods(mi):
    """The two BSDFs' shared parts: reading Ka/Ke from the properties, and ``eval_attribute``."""
    def attributes(self, props) -> None:
        self.ka = _texture(props, "ka")
        self.ke = _texture(props, "ke", emissive=True)

    def gl_eval_attribute(self, name, si, active=True):
        tex = {AMBIENT: self.ka, EMISSION: self.ke}.get(name)
        if tex is None:
            return mi.Spectrum(0.0)
        return tex.eval(si, active)

    return attributes, gl_eval_attribute


def _gl_blinn_class(mi, attributes, gl_eval_attribute):
    """``gl_blinn``: OpenGL's diffuse and specular terms as a BSDF (Kd·(n·l) + Ks·spec)/π."""
    import drjit as dr

    flags = mi.BSDFFlags
    sides = flags.FrontSide | flags.BackSide

    class GLBlinn(mi.BSDF):
        def __init__(self, props):
            mi.BSDF.__init__(self, props)
            self.kd = _texture(props, "kd")
            self.ks = _texture(props, "ks")
            self.q = float(props.get("q", 0.0))
            self.phong = str(props.get("specular", "blinn")) == "phong"
            self.two_sided = bool(props.get("two_sided", False))
            self.view = [float(c) for c in props["view"]] if "view" in props else None
            attributes(self, props)
            self.m_components = [flags.DiffuseReflection | sides, flags.GlossyReflection | sides]
            self.m_flags = self.m_components[0] | self.m_components[1]

        eval_attribute = gl_eval_attribute

        def has_attribute(self, name, active=True):
            return name in (AMBIENT, EMISSION)

        def _lobe(self, n_z, wo, v):
            """OpenGL's specular factor with the local normal (0, 0, n_z), n_z = ±1: the heuristic's."""
            zero = 0.0 * n_z
            return specular_factor((zero, zero, n_z), (wo.x, wo.y, wo.z), (v.x, v.y, v.z), self.q,
                                   "phong" if self.phong else "blinn")

        def eval(self, ctx, si, wo, active=True):
            if self.view is None:
                v = si.wi
            else:
                v = si.to_local(mi.Vector3f(*self.view))
            n_z = mi.Float(1.0)
            if self.two_sided:
                back = dr.dot(si.n, si.to_world(si.wi)) < 0
                n_z = dr.select(back, -1.0, 1.0)
            want_d = ctx.is_enabled(flags.DiffuseReflection, 0)
            want_s = ctx.is_enabled(flags.GlossyReflection, 1) and self.ks is not None
            val = mi.Spectrum(0.0)
            if want_d and self.kd is not None:
                val += self.kd.eval(si, active) * dr.maximum(n_z * wo.z, 0.0)
            if want_s:
                val += self.ks.eval(si, active) * self._lobe(n_z, wo, v)
            return dr.select(active, val * dr.inv_pi, 0.0)

        def sample(self, ctx, si, sample1, sample2, active=True):
            # Cosine sampling of the side the normal faces; only stock integrators sample it.
            bs = mi.BSDFSample3f()
            wo = mi.warp.square_to_cosine_hemisphere(sample2)
            wo.z = dr.select(mi.Frame3f.cos_theta(si.wi) < 0, -wo.z, wo.z)
            bs.wo = wo
            bs.pdf = mi.warp.square_to_cosine_hemisphere_pdf(mi.Vector3f(wo.x, wo.y, dr.abs(wo.z)))
            bs.eta, bs.sampled_component = 1.0, 0
            bs.sampled_type = mi.UInt32(+flags.DiffuseReflection)
            value = self.eval(ctx, si, bs.wo, active) / dr.maximum(bs.pdf, 1e-8)
            return bs, dr.select(active & (bs.pdf > 0), value, 0.0)

        def pdf(self, ctx, si, wo, active=True):
            return mi.warp.square_to_cosine_hemisphere_pdf(mi.Vector3f(wo.x, wo.y, dr.abs(wo.z)))

        def eval_pdf(self, ctx, si, wo, active=True):
            return self.eval(ctx, si, wo, active), self.pdf(ctx, si, wo, active)

        def traverse(self, callback):
            pass

        def to_string(self):
            return f"GLBlinn[q={self.q}, phong={self.phong}, two_sided={self.two_sided}]"

    return GLBlinn


def _gl_attributes_class(mi, attributes, gl_eval_attribute):
    """``gl_attributes``: a stock BSDF wrapped to carry Ka and Ke for the integrator."""
    class GLAttributes(mi.BSDF):
        def __init__(self, props):
            mi.BSDF.__init__(self, props)
            self.nested = props["bsdf"]
            attributes(self, props)
            self.m_components = [self.nested.flags(i) for i in range(self.nested.component_count())]
            self.m_flags = self.nested.flags()

        eval_attribute = gl_eval_attribute

        def has_attribute(self, name, active=True):
            return name in (AMBIENT, EMISSION)

        def eval(self, ctx, si, wo, active=True):
            return self.nested.eval(ctx, si, wo, active)

        def sample(self, ctx, si, sample1, sample2, active=True):
            return self.nested.sample(ctx, si, sample1, sample2, active)

        def pdf(self, ctx, si, wo, active=True):
            return self.nested.pdf(ctx, si, wo, active)

        def eval_pdf(self, ctx, si, wo, active=True):
            return self.nested.eval_pdf(ctx, si, wo, active)

        def traverse(self, callback):
            pass

        def to_string(self):
            return f"GLAttributes[{self.nested}]"

    return GLAttributes
