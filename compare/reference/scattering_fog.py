"""Fog as physics: a homogeneous medium that scatters the scene's own light (pure; no Mitsuba).

OpenGL's fog blends each fragment toward a constant colour, C = f·C + (1 − f)·C_fog (GL 2.1
§3.10); the colour is light that comes from nowhere. A real fog is a participating medium: it
absorbs and scatters, and what it sends toward the eye is the scene's light scattered in it, so
that halving every light halves the fog too. The reference's top fog step renders such a
medium with Mitsuba's stock ``volpath`` (single and multiple scattering, volumetric shadows,
every emitter including the ``glspot`` plugin and the ambient environment lighting the medium):

* **extinction** σt from OpenGL's parameters (:func:`.translate.fog_sigma_t`): ``exp`` σt =
  density (the same law exp(−σt·d)); ``exp2`` and ``linear`` have no homogeneous-medium
  counterpart: σt gives OpenGL's transmittance at the distance from the eye to the objects'
  centroid;
* **single-scattering albedo** ``fog.albedo`` when the scene sets it, else the fog colour
  (clipped to [0, 1], per channel): the colour a deep, bright fog takes under white light
  (the albedo is the fraction of the extinguished light that is scattered, so a grey-blue fog
  colour means a medium that absorbs a little more red);
* **phase function** isotropic, or Henyey & Greenstein (1941) with ``fog.phase_g``;
* **extent** the scene's own bounding box: the axis-aligned box holding the camera, every object
  and every positional light, grown by 5 % so that none of them lies on its boundary (a null
  interface: light crosses it unchanged). Directional light and the environment enter the fog
  at that box. This is the same medium box as the ``fog`` step's, so the ``scattering`` link
  changes the medium's physics only.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

from compare.scene.model import Scene


def fog_albedo(scene: Scene) -> tuple[dict | float, str]:
    """The medium's single-scattering albedo (a plan texture or a number) and where it comes from."""
    fog = scene.fog
    if fog.albedo is not None:
        return float(fog.albedo), f"fog.albedo = {fog.albedo:g} (the scene's)"
    rgb = tuple(min(max(float(c), 0.0), 1.0) for c in fog.color)
    return {"type": "rgb", "value": list(rgb)}, (f"fog.albedo unset: the fog colour {tuple(round(c, 4) for c in rgb)} as the "
                       "single-scattering albedo, per channel")


def fog_phase(scene: Scene) -> dict:
    """``isotropic`` or ``hg`` with g = ``fog.phase_g``."""
    g = float(scene.fog.phase_g)
    return {"type": "isotropic"} if g == 0.0 else {"type": "hg", "g": g}


def scattering_medium(scene: Scene, sigma_t: float) -> tuple[dict, dict]:
    """Mitsuba's ``homogeneous`` medium of the scene's fog, and its record for ``settings``."""
    albedo, rule = fog_albedo(scene)
    phase = fog_phase(scene)
    medium = {"type": "homogeneous", "sigma_t": float(sigma_t), "albedo": albedo, "phase": phase,
              "sample_emitters": True}
    record = {"albedo": albedo if isinstance(albedo, float) else albedo["value"],
              "albedo_rule": rule, "phase": phase["type"], "phase_g": float(scene.fog.phase_g)}
    return medium, record


def scattering_notes(scene: Scene, rule: str) -> dict[str, str]:
    """``left_out`` notes of the scattering-fog step."""
    notes = {
        "fog.color": ("OpenGL blends toward a constant fog colour; the medium scatters the scene's own "
                      "lights instead (single and multiple scattering, volumetric shadows): the fog "
                      "colour only sets the albedo when fog.albedo is unset"),
        "fog.distance": (f"the medium acts along true path lengths; OpenGL uses {scene.fog.distance} "
                         "distance on the camera ray only"),
        "fog.extent": ("the medium fills the scene's bounding box (camera, objects, positional lights, "
                       "+5 %); OpenGL's fog has no extent beyond the fragments it draws"),
    }
    near = float(scene.camera.near)
    notes["fog.near"] = (f"camera rays start on the near plane ({near:g} from the eye): the medium in "
                         f"front of it is skipped, a transmittance of exp(−σt·{near:g}/cos φ)")
    if scene.fog.mode != "exp":
        notes["fog.mode"] = rule
    return notes


def plan_scattering(scene: Scene, base: Any) -> Any:
    """``scattering`` rendered by stock ``volpath`` with the scattering medium.

    ``base`` is :func:`.translate.plan_scene`'s :class:`~.translate.Plan` of a fog scene (its medium already the
    scattering one); the step only records what it includes and leaves out. This is what the
    XML export writes and what :func:`closed_form_plan` is checked against.
    """
    fog = dict(base.settings.get("fog") or {})
    left = {k: v for k, v in base.left_out.items() if not k.startswith("fog.")}
    left.update(scattering_notes(scene, str(fog.get("rule", ""))))
    settings = dict(base.settings, integrator_reason="fog scene: stock volpath through the scattering medium")
    return replace(base, settings=settings, left_out=left)


#: Why the ``scattering`` step renders with ``fog_path`` (recorded in its settings).
FOG_PATH_REASON = (
    "fog scene: the scattering medium is homogeneous in a box, so fog_path evaluates "
    "transmittance in closed form on every segment and shadow ray and estimates both the "
    "surface and the medium's in-scattering on every segment (stock volpath's free-flight and "
    "ratio-tracking events are 0 or 1); same physics, lower variance (docs/reference.md)")
#: What the XML export writes instead of the Python plugin (recorded in ``left_out``).
FOG_PATH_EXPORT_NOTE = (
    "fog_path is a Python plugin of this project: the XML export writes the stock equivalent, "
    "volpath with the same homogeneous medium as the interior of a null-BSDF box (the same "
    "image in expectation, noisier)")


def closed_form_integrator(medium: dict, box_min, box_max, max_depth: int) -> dict:
    """The ``fog_path`` integrator description of a ``homogeneous`` medium dict in a box."""
    phase = medium["phase"]
    return {"type": "fog_path", "max_depth": int(max_depth), "sigma_t": float(medium["sigma_t"]),
            "albedo": medium["albedo"], "phase_g": float(phase.get("g", 0.0)),
            "box_min": [float(c) for c in box_min], "box_max": [float(c) for c in box_max],
            "hide_environment": True}


def positional_lights(scene_dict: dict) -> list[list[float]]:
    """Positions (scene units) of the point and spot emitters of a plan's scene dict, in order.

    ``fog_path`` draws part of its medium distances toward them (equiangular sampling): near a
    point light the in-scattered light grows as 1/r², which the exponential distance density
    alone samples with unbounded variance."""
    return [[float(c) for c in v["position"]] for v in scene_dict.values()
            if isinstance(v, dict) and v.get("type") in ("point", "glspot") and "position" in v]


def closed_form_plan(stock: Any, box_min, box_max, wavelengths: dict | None = None) -> Any:
    """``scattering`` rendered by ``fog_path`` (:mod:`.fog_path`): the stock plan's medium in
    closed form.

    ``stock`` is :func:`plan_scattering`'s plan; ``box_min``/``box_max`` the medium's box (the
    bounds of the ``fog_boundary`` shape); ``wavelengths`` the integrator's wavelength-set
    properties (``wavelength_sets``, ``wavelength_emission``). The box shape, the medium and the
    sensor's medium leave the scene (the integrator holds them) and the camera's own view of the environment is
    hidden: the background is composited as for the stock plan (``raycast``: the coverage of a
    ray grid, the same map for both halves), with no environment to take out.
    """
    d = {k: v for k, v in stock.scene_dict.items() if k not in ("fog", "fog_boundary")}
    d["sensor"] = {k: v for k, v in stock.scene_dict["sensor"].items() if k != "medium"}
    # ldsampler: its randomised sets keep their advantage over the passes' many small calls
    # (fog_exp, 96 px, 256 spp per half in sixteen calls of 16: p95 1.39 against 2.27 for
    # multijitter; in calls of 64 1.44 against 1.41), docs/reference.md §5
    d["sensor"]["sampler"] = dict(d["sensor"]["sampler"], type="ldsampler")
    integ = closed_form_integrator(stock.scene_dict["fog"], box_min, box_max, int(stock.max_depth or 8))
    lights = positional_lights(stock.scene_dict)
    if lights:
        integ["equiangular_points"] = " ".join(repr(float(c)) for p in lights for c in p)
    integ.update(wavelengths or {})
    d["integrator"] = integ
    # the film's alpha would be the coverage too, but per sample: it adds the silhouettes'
    # sampling noise to each half, which the stock plan's ray-grid coverage does not
    compositing = "raycast" if any(c != 0 for c in stock.background_rgb) else "none"
    settings = dict(stock.settings, integrator="fog_path", integrator_reason=FOG_PATH_REASON,
                    compositing=compositing, exported_as="volpath", sampler="ldsampler",
                    ladder_integrator={k: v for k, v in integ.items() if not isinstance(v, dict)})
    left = dict(stock.left_out, **{"scattering.export": FOG_PATH_EXPORT_NOTE})
    return replace(stock, scene_dict=d, integrator="fog_path", compositing=compositing,
                   environment_rgb=(0.0, 0.0, 0.0), settings=settings, left_out=left)
