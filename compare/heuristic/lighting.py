"""The OpenGL 2.1 lighting equation (§2.14.1) as array kernels, evaluated in eye space.

One function per term; :func:`light_vec` sums them the way Mesa's fixed-function vertex program
does (docs/opengl.md §1). It runs per vertex (flat and Gouraud shading) or per fragment
(Phong shading). Vectors are tuples of three 1-D arrays (x, y, z), so the same code runs on numpy
arrays (any float dtype) and on Dr.Jit arrays (see :mod:`.arrays`); :func:`light_points` is the
numpy (N, 3) front end. Colours are whatever encoding the workflow feeds in (linear or
sRGB-encoded).

Numerical guards (each yields the limit of the formula, never NaN, for valid input):

* zero normal (degenerate vertex): ``normalize`` returns the zero vector, so n·l = 0 and the point
  gets ambient + emission only (Mesa would produce NaN from rsq(0)).
* light exactly at the point (d = 0): the direction is undefined, so n·l := 0 (no diffuse, no
  specular); the attenuation 1/k0 still scales the per-light ambient, and with k0 = 0 it is +inf:
  clamped output saturates to 1, unclamped output keeps +inf and the renderer counts it.
* zero half vector (l = -v): no reflection direction exists; the specular factor is 0.
* a term whose colour is exactly 0 contributes 0 even when att·spot is +inf (a black light adds nothing).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .arrays import ops_for


@dataclass(frozen=True)
class EyeLight:
    """One light in eye space, ready for the kernels (colours already in the workflow's encoding).

    position : (4,) eye-space homogeneous position; w = 0 for a directional light (GL_POSITION).
    ambient, diffuse, specular : (3,) colours.
    attenuation : (3,) k0, k1, k2 (used only when positional).
    spot_direction : (3,) unit eye-space spot axis.
    spot_exponent : >= 0;  cos_cutoff : cos(cutoff) clamped to >= 0 (Mesa ``_CosCutoff``).
    is_spot : cutoff != 180.
    """

    position: np.ndarray
    ambient: np.ndarray
    diffuse: np.ndarray
    specular: np.ndarray
    attenuation: np.ndarray
    spot_direction: np.ndarray
    spot_exponent: float
    cos_cutoff: float
    is_spot: bool

    @property
    def positional(self) -> bool:
        return bool(self.position[3] != 0)


@dataclass(frozen=True)
class PointMaterial:
    """Material parameters per evaluated point: (N, 3) colours and (N,) shininess (numpy)."""

    ambient: np.ndarray
    diffuse: np.ndarray
    specular: np.ndarray
    emission: np.ndarray
    shininess: np.ndarray

    def take(self, idx: np.ndarray) -> PointMaterial:
        return PointMaterial(*(a[idx] for a in (self.ambient, self.diffuse, self.specular,
                                                self.emission, self.shininess)))

    def vec(self) -> VecMaterial:
        return VecMaterial(*(_cols(a) for a in (self.ambient, self.diffuse, self.specular, self.emission)),
                           self.shininess)


@dataclass(frozen=True)
class VecMaterial:
    """Material per point as 3-tuples of 1-D arrays (numpy or Dr.Jit) and a 1-D shininess."""

    ambient: tuple
    diffuse: tuple
    specular: tuple
    emission: tuple
    shininess: object


def _cols(a):
    """(N, 3) numpy array -> tuple of 3 columns; a tuple passes through."""
    if isinstance(a, np.ndarray):
        return (a[..., 0], a[..., 1], a[..., 2])
    return tuple(a)


def _stack(v) -> np.ndarray:
    return np.stack(v, axis=-1)


def dot(a, b):
    """Dot product of two 3-vectors (tuples or (N, 3) arrays) -> 1-D array."""
    a, b = _cols(a), _cols(b)
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _normalize(v):
    x = ops_for(v[0])
    n = x.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    inv = x.where(n > 0, x.divide(1.0, n), 0.0)
    return (v[0] * inv, v[1] * inv, v[2] * inv)


def normalize(v):
    """Unit vector(s); a zero vector stays zero (see the module notes). (N, 3) in, (N, 3) out."""
    if isinstance(v, np.ndarray):
        return _stack(_normalize(_cols(v))).astype(v.dtype)
    return _normalize(v)


def attenuation(d, k):
    """Distance attenuation 1 / (k0 + k1·d + k2·d²), GL 2.1 eq. 2.4; +inf where the denominator is 0."""
    den = k[0] + k[1] * d + k[2] * d * d
    return ops_for(d).divide(1.0, den)


def spot_factor(s, cos_cutoff: float, exponent: float):
    """Spotlight factor: s^exponent inside the cone (strict s > cos cutoff, as Mesa's SLT), else 0.

    s : cosine of the angle between the light-to-point direction and the spot axis.
    """
    x = ops_for(s)
    inside = s > cos_cutoff
    return x.where(inside, x.power(x.maximum(s, 0.0), exponent), 0.0)


def lambert(n, l):
    """Diffuse factor n ⊙ l = max(n·l, 0)."""
    d = dot(n, l)
    return ops_for(d).maximum(d, 0.0)


def _spec_blinn(n, l, v, shininess):
    x = ops_for(n[0])
    hv = (l[0] + v[0], l[1] + v[1], l[2] + v[2])
    h = _normalize(hv)
    nh = dot(n, h)
    spec = x.power(x.maximum(nh, 0.0), shininess)
    ok = (dot(n, l) > 0) & (dot(hv, hv) > 0)
    return x.where(ok, spec, 0.0)


def _spec_phong(n, l, v, shininess):
    x = ops_for(n[0])
    nl = dot(n, l)
    r = tuple(2.0 * nl * n[i] - l[i] for i in range(3))
    rv = dot(r, v)
    spec = x.power(x.maximum(rv, 0.0), shininess)
    return x.where(nl > 0, spec, 0.0)


def specular_factor(n, l, v, shininess, model: str = "blinn"):
    """The specular factor on 3-tuples of 1-D arrays of either backend (the Mitsuba plugins too).

    ``model``: ``"blinn"`` (:func:`specular_blinn`, OpenGL) or ``"phong"`` (:func:`specular_phong`);
    n, l, v : 3-tuples, unit vectors; returns the factor (N,), 0 where n·l <= 0.
    """
    return (_spec_phong if model == "phong" else _spec_blinn)(n, l, v, shininess)


def specular_blinn(n, l, v, shininess):
    """Blinn specular factor (OpenGL): (n ⊙ ĥ)^shininess with ĥ = normalize(l + v), gated by n·l > 0.

    ``0^0 = 1`` (the specification; Mesa's shininess-0 quirk with attenuated lights is not modelled,
    docs/opengl.md §8). A zero half vector (l = -v) gives 0 (no reflection direction).
    """
    n, l, v = _cols(n), _bcols(l, n), _bcols(v, n)
    return _spec_blinn(n, l, v, shininess)


def specular_phong(n, l, v, shininess):
    """Phong specular factor (r ⊙ v)^shininess with r = reflect(-l, n) = 2(n·l)n - l, gated by n·l > 0.

    Phong 1975, "Illumination for computer generated pictures", CACM 18(6). Not in OpenGL.
    """
    n, l, v = _cols(n), _bcols(l, n), _bcols(v, n)
    return _spec_phong(n, l, v, shininess)


def _bcols(a, like):
    if isinstance(a, np.ndarray) and a.ndim == 1:
        return tuple(np.full_like(_cols(like)[0], a[i]) for i in range(3))
    return _cols(a)


def _scaled(factor, term):
    """factor · term (3-vector), where a zero term component stays 0 even if factor is +inf."""
    x = ops_for(factor)
    return tuple(x.where(t == 0, 0.0, x.multiply(factor, t)) for t in term)


def light_vec(P, n, mat: VecMaterial, lights, *, scene_ambient, local_viewer: bool,
              specular: str | None = "blinn", separate_specular: bool = False, clamp: bool = True,
              param=float):
    """Lit colour of points, GL 2.1 §2.14.1 (and §2.14.6 clamping), on 3-tuples of 1-D arrays.

    Parameters
    ----------
    P : eye-space positions; n : eye-space normals (normalised here, as with GL_NORMALIZE).
    mat : per-point material.
    lights : enabled :class:`EyeLight` tuple.
    scene_ambient : (3,) GL_LIGHT_MODEL_AMBIENT.
    local_viewer : v = normalize(-P) if True, else (0, 0, 1).
    specular : "blinn" (n·h), "phong" (r·v), or None to skip the specular term (every Ks is 0).
    separate_specular : GL_SEPARATE_SPECULAR_COLOR: the specular sum goes to the secondary colour.
    clamp : clamp both colours to [0, 1] (GL_CLAMP_VERTEX_COLOR).
    param : turns each scalar light/model parameter into what the arrays combine with: ``float``
        for numpy; the Dr.Jit path passes opaque scalars, so that its compiled kernels do not
        depend on the values (a new light colour reuses the cached kernel).

    Returns
    -------
    primary, secondary : 3-tuples; secondary is zero unless ``separate_specular``.
    """
    x = ops_for(P[0])
    zero = 0.0 * P[0]
    n = _normalize(n)
    if local_viewer:
        v = _normalize((-P[0], -P[1], -P[2]))
    else:
        v = (zero, zero, zero + 1.0)
    spec_fn = {"blinn": _spec_blinn, "phong": _spec_phong, None: None}[specular]
    sa = [param(c) for c in scene_ambient]
    prim = [mat.emission[i] + mat.ambient[i] * sa[i] for i in range(3)]
    sec = [zero, zero, zero]
    for L in lights:
        pos = [float(c) for c in L.position]
        if pos[3] != 0:
            VP = tuple(param(pos[i] / pos[3]) - P[i] for i in range(3))
            d = x.sqrt(dot(VP, VP))
            VP = _normalize(VP)
            att = attenuation(d, [param(k) for k in L.attenuation])
        else:
            ln = float(np.sqrt(sum(c * c for c in pos[:3])))
            VP = tuple(zero + param(pos[i] / ln if ln > 0 else 0.0) for i in range(3))
            att = zero + 1.0
        if L.is_spot:
            sd = [param(c) for c in L.spot_direction]
            s = -(VP[0] * sd[0] + VP[1] * sd[1] + VP[2] * sd[2])
            att = att * spot_factor(s, param(L.cos_cutoff), param(L.spot_exponent))
        nl = lambert(n, VP)
        ambdiff = tuple(mat.ambient[i] * param(L.ambient[i]) + nl * (mat.diffuse[i] * param(L.diffuse[i]))
                        for i in range(3))
        if spec_fn is None:
            spec = (zero, zero, zero)
        else:
            sf = spec_fn(n, VP, v, mat.shininess)
            spec = tuple(sf * (mat.specular[i] * param(L.specular[i])) for i in range(3))
        if separate_specular:
            a, s_ = _scaled(att, ambdiff), _scaled(att, spec)
            prim = [prim[i] + a[i] for i in range(3)]
            sec = [sec[i] + s_[i] for i in range(3)]
        else:
            a = _scaled(att, tuple(ambdiff[i] + spec[i] for i in range(3)))
            prim = [prim[i] + a[i] for i in range(3)]
    if clamp:
        prim = [x.minimum(x.maximum(c, 0.0), 1.0) for c in prim]
        sec = [x.minimum(x.maximum(c, 0.0), 1.0) for c in sec]
    return tuple(prim), tuple(sec)


def light_points(P: np.ndarray, n: np.ndarray, mat: PointMaterial, lights, **kw):
    """numpy front end of :func:`light_vec`: P, n (N, 3) -> primary, secondary (N, 3), dtype of P."""
    prim, sec = light_vec(_cols(P), _cols(n), mat.vec(), lights, **kw)
    return _stack(prim).astype(P.dtype), _stack(sec).astype(P.dtype)
