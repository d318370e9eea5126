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
    """``scattering``: the headline translation's ``volpath`` with the scattering medium.

    ``base`` is :func:`.translate.plan_scene`'s :class:`~.translate.Plan` of a fog scene (its medium already the
    scattering one); the step only records what it includes and leaves out.
    """
    fog = dict(base.settings.get("fog") or {})
    left = {k: v for k, v in base.left_out.items() if not k.startswith("fog.")}
    left.update(scattering_notes(scene, str(fog.get("rule", ""))))
    settings = dict(base.settings, integrator_reason="fog scene: stock volpath through the scattering medium")
    return replace(base, settings=settings, left_out=left)
