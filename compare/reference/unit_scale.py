"""The scene the reference renders: scaled by a power of two to a size Mitsuba's ray offsets suit.

Mitsuba offsets every spawned ray along the normal by ε·(1 + max|p|) (``Interaction::offset_p``
in ``include/mitsuba/render/interaction.h``, ε = ``math::RayEpsilon``: relative to the
coordinates' magnitude *plus one*): for a scene of size 10⁻⁶ the offset is ~10² times the scene,
so contact shadows vanish (docs/stability.md, "Scale invariance of the reference"). The image
does not depend on the unit of length: every length times k, the attenuation coefficients
k1 / k and k2 / k², the exponential fog densities / k keep each pixel's value (E ∝ 1/(k0 + k1 d +
k2 d²) with d → k·d; exp(−density·z) with z → k·z). The translation applies that identity
before it plans anything, with k a power of two, so the rescaling is exact in float64 and in
float32 and a scene already of size ≥ 1 is rendered exactly as written.
"""

from __future__ import annotations

import math
from dataclasses import replace

from compare.scene.model import Scene

#: A scene whose largest coordinate is below this is scaled up; 1 is where the "1 +" of Mitsuba's
#: offset ε·(1 + max|p|) stops dominating (at most twice the offset relative to the scene).
MIN_EXTENT = 1.0
#: ... to a largest coordinate in [8, 16): there the offset is within 1/8 of ε·max|p|.
TARGET_EXPONENT = 4


def scene_extent(scene: Scene) -> float:
    """The largest |coordinate| of the camera, the objects' centres and the positional lights."""
    pts = [scene.camera.eye, scene.camera.target]
    pts += [o.center for o in scene.objects]
    pts += [li.position for li in scene.lights if li.is_positional]
    return max(abs(float(c)) for p in pts for c in p)


def unit_scale_factor(scene: Scene) -> float:
    """The power of two k by which the reference scales ``scene``'s lengths (1: unchanged).

    1 where :func:`scene_extent` ≥ :data:`MIN_EXTENT`, else 2^(TARGET_EXPONENT − e) for an
    extent m·2^e (m in [0.5, 1)), which puts the extent in [8, 16).
    """
    extent = scene_extent(scene)
    if extent >= MIN_EXTENT or extent == 0.0:
        return 1.0
    return math.ldexp(1.0, TARGET_EXPONENT - math.frexp(extent)[1])


def _times(v, k: float) -> tuple[float, ...]:
    return tuple(float(c) * k for c in v)


def scaled_scene(scene: Scene, k: float) -> Scene:
    """``scene`` with every length times ``k``, the same image (see the module notes).

    Scaled: the camera's eye, target, near and far; each object's centre and scale (its shape
    parameters stay, so tessellated meshes are shared with the unscaled scene); positional lights'
    positions and attenuation (k0, k1/k, k2/k²); fog densities (/k) and linear start/end (·k);
    ``reference.point_reference_distance``. Directions, angles and colours are lengthless.
    """
    if k == 1.0:
        return scene
    cam = scene.camera
    camera = replace(cam, eye=_times(cam.eye, k), target=_times(cam.target, k),
                     near=cam.near * k, far=cam.far * k)
    objects = tuple(replace(o, center=_times(o.center, k), scale=_times(o.scale, k)) for o in scene.objects)
    lights = []
    for li in scene.lights:
        if li.is_positional:
            k0, k1, k2 = (float(c) for c in li.attenuation)
            li = replace(li, position=_times(li.position, k), attenuation=(k0, k1 / k, k2 / (k * k)))
        lights.append(li)
    fog = scene.fog
    fog = replace(fog, density=fog.density / k, start=fog.start * k, end=fog.end * k)
    ref = scene.reference
    if ref.point_reference_distance is not None:
        ref = replace(ref, point_reference_distance=ref.point_reference_distance * k)
    return replace(scene, camera=camera, objects=objects, lights=tuple(lights), fog=fog, reference=ref)


def unit_scaled(scene: Scene) -> tuple[Scene, float]:
    """``(scaled_scene(scene, k), k)`` with k = :func:`unit_scale_factor` (idempotent: k = 1 the second time)."""
    k = unit_scale_factor(scene)
    return scaled_scene(scene, k), k
