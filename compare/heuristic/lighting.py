"""The OpenGL 2.1 lighting equation (§2.14.1) as array kernels, evaluated in eye space.

One function per term; :func:`light_points` sums them the way Mesa's fixed-function vertex
program does (research/opengl.md §1). It runs per vertex (flat and Gouraud shading) or per
fragment (Phong shading) on the same inputs. All arrays share one float dtype (float32 like
Mesa, or float64); colours are whatever encoding the workflow feeds in (linear or sRGB-encoded).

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
    """Material parameters per evaluated point: (N, 3) colours and (N,) shininess."""

    ambient: np.ndarray
    diffuse: np.ndarray
    specular: np.ndarray
    emission: np.ndarray
    shininess: np.ndarray

    def take(self, idx: np.ndarray) -> "PointMaterial":
        return PointMaterial(*(a[idx] for a in (self.ambient, self.diffuse, self.specular,
                                                self.emission, self.shininess)))


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise dot product of (N, 3) arrays (or (3,) broadcast) -> (N,)."""
    return np.einsum("...i,...i->...", a, b)


def normalize(v: np.ndarray) -> np.ndarray:
    """(N, 3) -> unit rows; a zero row stays zero (see the module notes)."""
    n = np.sqrt(dot(v, v))
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(n[..., None] > 0, v / n[..., None], np.zeros_like(v))


def attenuation(d: np.ndarray, k: np.ndarray) -> np.ndarray:
    """Distance attenuation 1 / (k0 + k1·d + k2·d²), GL 2.1 eq. 2.4; +inf where the denominator is 0."""
    den = k[0] + k[1] * d + k[2] * d * d
    with np.errstate(divide="ignore"):
        return np.asarray(1, dtype=d.dtype) / den


def spot_factor(s: np.ndarray, cos_cutoff: float, exponent: float) -> np.ndarray:
    """Spotlight factor: s^exponent inside the cone (strict s > cos cutoff, as Mesa's SLT), else 0.

    s : (N,) cosine of the angle between the light-to-point direction and the spot axis.
    """
    dt = s.dtype.type
    inside = s > dt(cos_cutoff)
    return np.where(inside, np.power(np.maximum(s, dt(0)), dt(exponent)), dt(0))


def lambert(n: np.ndarray, l: np.ndarray) -> np.ndarray:
    """Diffuse factor n ⊙ l = max(n·l, 0), (N,)."""
    return np.maximum(dot(n, l), n.dtype.type(0))


def specular_blinn(n: np.ndarray, l: np.ndarray, v: np.ndarray, shininess: np.ndarray) -> np.ndarray:
    """Blinn specular factor (OpenGL): (n ⊙ ĥ)^shininess with ĥ = normalize(l + v), gated by n·l > 0.

    ``0^0 = 1`` (the specification; Mesa's shininess-0 quirk with attenuated lights is not modelled,
    research/opengl.md §8.1). A zero half vector (l = -v) gives 0 (no reflection direction).
    """
    h = normalize(l + v)
    base = np.maximum(dot(n, h), n.dtype.type(0))
    spec = np.power(base, shininess)
    zero_h = dot(h, h) == 0
    return np.where((dot(n, l) > 0) & ~zero_h, spec, n.dtype.type(0))


def specular_phong(n: np.ndarray, l: np.ndarray, v: np.ndarray, shininess: np.ndarray) -> np.ndarray:
    """Phong specular factor (r ⊙ v)^shininess with r = reflect(-l, n) = 2(n·l)n - l, gated by n·l > 0.

    Phong 1975, "Illumination for computer generated pictures", CACM 18(6). Not in OpenGL.
    """
    nl = dot(n, l)
    r = 2 * nl[..., None] * n - l
    spec = np.power(np.maximum(dot(r, v), n.dtype.type(0)), shininess)
    return np.where(nl > 0, spec, n.dtype.type(0))


def _scaled(factor: np.ndarray, term: np.ndarray) -> np.ndarray:
    """factor (N,) · term (N, 3), where a zero term stays 0 even if factor is +inf."""
    with np.errstate(invalid="ignore", over="ignore"):
        out = factor[..., None] * term
    return np.where(term == 0, np.zeros_like(out), out)


def light_points(P: np.ndarray, n: np.ndarray, mat: PointMaterial, lights: tuple[EyeLight, ...], *,
                 scene_ambient: np.ndarray, local_viewer: bool, specular: str | None = "blinn",
                 separate_specular: bool = False, clamp: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Lit colour of N points, GL 2.1 §2.14.1 (and §2.14.6 clamping).

    Parameters
    ----------
    P : (N, 3) eye-space positions.
    n : (N, 3) eye-space normals (normalised here, as with GL_NORMALIZE).
    mat : per-point material, colours (N, 3), shininess (N,).
    lights : enabled lights in eye space.
    scene_ambient : (3,) GL_LIGHT_MODEL_AMBIENT.
    local_viewer : v = normalize(-P) if True, else (0, 0, 1).
    specular : "blinn" (n·h), "phong" (r·v), or None to skip the specular term (every Ks is 0).
    separate_specular : GL_SEPARATE_SPECULAR_COLOR: the specular sum goes to the secondary colour.
    clamp : clamp both colours to [0, 1] (GL_CLAMP_VERTEX_COLOR).

    Returns
    -------
    primary, secondary : (N, 3) colours in the input's encoding; secondary is zero unless
    ``separate_specular``.
    """
    dt = P.dtype.type
    n = normalize(n)
    if local_viewer:
        v = normalize(-P)
    else:
        v = np.broadcast_to(np.array([0, 0, 1], dtype=P.dtype), P.shape)
    spec_fn = {"blinn": specular_blinn, "phong": specular_phong, None: None}[specular]
    primary = mat.emission + mat.ambient * scene_ambient.astype(P.dtype)
    secondary = np.zeros_like(P)
    for L in lights:
        if L.positional:
            VP = L.position[:3] / L.position[3] - P
            d = np.sqrt(dot(VP, VP))
            VP = normalize(VP)
            att = attenuation(d, L.attenuation)
        else:
            VP = np.broadcast_to(normalize(L.position[:3][None])[0], P.shape)
            att = np.ones(P.shape[0], dtype=P.dtype)
        if L.is_spot:
            att = att * spot_factor(-dot(VP, L.spot_direction), L.cos_cutoff, L.spot_exponent)
        ambdiff = mat.ambient * L.ambient + lambert(n, VP)[..., None] * (mat.diffuse * L.diffuse)
        if spec_fn is None:
            spec = np.zeros_like(ambdiff)
        else:
            spec = spec_fn(n, VP, v, mat.shininess)[..., None] * (mat.specular * L.specular)
        if separate_specular:
            primary = primary + _scaled(att, ambdiff)
            secondary = secondary + _scaled(att, spec)
        else:
            primary = primary + _scaled(att, ambdiff + spec)
    if clamp:
        primary = np.clip(primary, dt(0), dt(1))
        secondary = np.clip(secondary, dt(0), dt(1))
    return primary, secondary
