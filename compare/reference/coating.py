"""The physical material of an OpenGL Kd + Ks surface: Fresnel, a coating, a metal (pure; no Mitsuba).

OpenGL's ``Kd + Ks·(n·h)^q`` is a plastic: a diffuse base seen through a smooth-ish clear coat
whose reflection is white and rises toward grazing angles (Fresnel). Its physical counterpart is
Mitsuba's ``roughplastic`` (Weidlich & Wilkie 2007's layered model as Mitsuba 3 implements it):
a rough dielectric interface of index :data:`COATING_IOR` over a Lambertian base, the base's
light attenuated by the interface's transmission and internal reflections, so that the material
never reflects more than it receives. The interface's roughness is the Beckmann α equivalent to
the Blinn exponent, α = √(2/(q+2)) (Walter et al. 2007, §5.2; :func:`.translate.blinn_alpha`).

A metal (``materials.metal``) has no diffuse base: a rough conductor whose complex index
(n, k) is fitted to the reflectance Ks at normal incidence with the edge tint equal to it
(Gulbrandsen 2014), so that its Fresnel reflectance is Ks at normal incidence and rises to 1 at
grazing angles.
"""

from __future__ import annotations

import math

#: Index of refraction of the coating: Mitsuba's ``polypropylene`` (1.49, its ``roughplastic``
#: default), between PMMA (1.49) and polystyrene (1.59), the plastics a Phong highlight was
#: meant to look like; normal-incidence reflectance ((n−1)/(n+1))² = 3.9 %.
COATING_IOR = 1.49
#: Index of the medium outside: air at standard conditions (Mitsuba's default ``ext_ior``).
AIR_IOR = 1.000277
#: Largest normal-incidence reflectance a conductor index is fitted to: Gulbrandsen's n(r) has a
#: pole at r = 1 (a perfect mirror needs k → ∞).
MAX_METAL_REFLECTANCE = 0.999


def dielectric_f0(ior: float = COATING_IOR, ext_ior: float = AIR_IOR) -> float:
    """Normal-incidence Fresnel reflectance ((n₁ − n₂)/(n₁ + n₂))² of a dielectric interface."""
    return ((ior - ext_ior) / (ior + ext_ior)) ** 2


def metal_index(reflectance: float, edge_tint: float | None = None) -> tuple[float, float]:
    """Complex index (n, k) of a conductor with normal-incidence reflectance ``reflectance``.

    Gulbrandsen, "Artist Friendly Metallic Fresnel", JCGT 3(4), 2014, eqs. 4–5:
    n = g·(1−r)/(1+r) + (1−g)·(1+√r)/(1−√r), k = √((r·(n+1)² − (n−1)²)/(1−r)).

    Parameters
    ----------
    reflectance
        r in [0, 1]: clipped to [0, :data:`MAX_METAL_REFLECTANCE`].
    edge_tint
        g in [0, 1] (default r): the colour toward grazing angles.

    Returns
    -------
    (n, k)
        Real and imaginary parts of the index relative to the outside medium; the Fresnel
        reflectance at normal incidence ((n−1)² + k²)/((n+1)² + k²) equals r.
    """
    r = min(max(float(reflectance), 0.0), MAX_METAL_REFLECTANCE)
    g = r if edge_tint is None else min(max(float(edge_tint), 0.0), 1.0)
    sr = math.sqrt(r)
    n = g * (1 - r) / (1 + r) + (1 - g) * (1 + sr) / (1 - sr)
    k = math.sqrt(max(r * (n + 1) ** 2 - (n - 1) ** 2, 0.0) / (1 - r))
    return n, k


def conductor_f0(n: float, k: float) -> float:
    """Normal-incidence reflectance ((n−1)² + k²)/((n+1)² + k²) of a conductor (Born & Wolf §14.2)."""
    return ((n - 1) ** 2 + k * k) / ((n + 1) ** 2 + k * k)


def plastic_bsdf(diffuse: dict, ks_rgb, alpha: float) -> dict:
    """``roughplastic``: Lambertian ``diffuse`` (a plan texture) under a Beckmann coating of
    roughness ``alpha``; ``ks_rgb`` scales the coating's reflection (1 = the physical coating:
    Mitsuba's ``specular_reflectance`` multiplies the Fresnel-weighted lobe)."""
    return {"type": "roughplastic", "distribution": "beckmann", "alpha": float(alpha),
            "int_ior": COATING_IOR, "ext_ior": AIR_IOR, "nonlinear": False,
            "diffuse_reflectance": diffuse,
            "specular_reflectance": {"type": "rgb", "value": [float(c) for c in ks_rgb]}}


def metal_bsdf(ks_rgb, alpha: float) -> tuple[dict, dict]:
    """``roughconductor`` of a metal of reflectance ``ks_rgb`` (linear sRGB in [0, 1]), and its record.

    The index is fitted to max Ks (one real index for all wavelengths); the colour is Ks/max Ks
    as ``specular_reflectance`` (≤ 1, so the lobe's albedo stays ≤ the Fresnel reflectance).
    """
    r = max(float(c) for c in ks_rgb)
    n, k = metal_index(r)
    tint = [float(c) / r if r > 0 else 0.0 for c in ks_rgb]
    return ({"type": "roughconductor", "distribution": "beckmann", "alpha": float(alpha),
             "eta": n, "k": k, "specular_reflectance": {"type": "rgb", "value": tint}},
            {"eta": n, "k": k, "f0": conductor_f0(n, k)})
