"""The effect ladder's translation: one Mitsuba plan per step (pure; no Mitsuba import).

Every step starts from the headline translation (:func:`.translate.plan_scene`, the ``global``
step) and takes back the effects above it:

=========  =================================================================================
step       what the plan holds
=========  =================================================================================
model      ``gl_blinn`` BSDFs (OpenGL's Kd, Ks·lobe, Ka, Ke), OpenGL's lights (``glspot`` with
           k0/k1/k2 and the spot factor, ``directional``), global and per-light ambient as
           tagged emitters, ``ladder_direct`` with ``lighting = "gl"``, no visibility, OpenGL's
           fog blend on the camera ray
brdf       as model, the BSDFs Lambert + energy-conserving, Fresnel-free Beckmann conductor lobe
           wrapped in ``gl_attributes`` to keep OpenGL's Ka and Ke
coating    as brdf with the headline translation's BSDFs (``roughplastic``: Fresnel and coating;
           metals a conductor with a complex index)
lights     the headline translation's emitters and BSDFs (inverse square, ambient environment,
           area emitters), ``ladder_direct`` with ``lighting = "physical"``, no visibility,
           OpenGL's fog blend still on the camera ray
fog        lights with the fog blend replaced by a homogeneous medium in closed form (σt, the
           box, source radiance C_fog)
shadows    fog scenes: fog + visibility; others: the headline plan with Mitsuba's ``direct``
global     the headline plan (``direct``; path tracing by ``ladder_path``: every light at every
           vertex, light-path vertices, two wavelength sets); fog scenes: ``ladder_path`` with the fog
           step's closed-form medium; ambient dropped in a closed scene (it stood for the
           interreflection computed here, :mod:`compare.scene.enclosure`)
scattering fog scenes: the headline plan's scattering medium (:mod:`.scattering_fog`) rendered
           by ``fog_path`` (:mod:`.fog_path`: closed-form transmittance, both events on
           every segment); the export writes stock ``volpath``; ambient as in global
=========  =================================================================================

:func:`step_skip_reasons` says which steps a scene cannot show (they are not rendered).
"""

from __future__ import annotations

import copy
import math
from dataclasses import replace
from typing import Any

import numpy as np

from compare.scene import spectra
from compare.scene.enclosure import ambient_role
from compare.scene.features import scene_features
from compare.scene.model import Scene

from .direct_light import ROLE_SEP
from .ladder import STEP_NAMES
from .scattering_fog import closed_form_plan, plan_scattering
from .translate import (
    Plan,
    _clip01,
    _emitter_value,
    _rgb,
    _scene_bounds,
    _spectrum,
    fog_sigma_t,
    plan_bsdf,
    plan_scene,
)
from .unit_scale import unit_scaled

#: Steps whose estimator traces paths (Monte Carlo noise ~ n^-1/2); the others converge fast.
PATH_TRACED_STEPS = ("global", "scattering")
#: BSDF-sampled environment directions per sample where visibility is tested: occluded ambient
#: light is the slow part of the shadows step (measured, load 3.5: ambient_occlusion reaches
#: p95 0.5 in 36 s with 4 against 61 s with 1; cornell_box 47 s against 57 s); without
#: visibility a Lambertian surface's estimate has no variance and 1 is enough.
SHADOW_ENVIRONMENT_SAMPLES = 4
#: Path segments after which ``ladder_path`` plays Russian roulette (Mitsuba's ``path`` default).
PATH_RR_DEPTH = 5
#: Wavelength sets a ``ladder_path`` path is evaluated at (4 wavelengths each): colour noise from
#: sampling wavelengths is most of the half-vs-half ΔE00 of the path-traced headlines (measured,
#: 128 px, 64 spp, equal time against one set: p95 1.31 → 0.83 ambient_occlusion, 1.09 → 0.62
#: emissive_neighbours, 3.54 → 1.78 phong_vs_blinn; three sets no better at equal time, four
#: slower than their samples pay), docs/reference.md §5.
PATH_WAVELENGTH_SETS = 2
#: The same for ``ladder_direct``: one set (the camera ray's four wavelengths, or four from the
#: emission mixture where a light has a line spectrum). Two lower its noise at equal time in one
#: call (128 px, 64 spp: colorchecker under illuminant A 1.19 → 0.44, diffuse_sphere 0.52 → 0.31),
#: but its kernel is twice the size, and the main job compiles one per step and scene: with two
#: the cold main job took 10 min 55 s, while the direct steps reach their target within budget
#: with one.
DIRECT_WAVELENGTH_SETS = 1
#: The same for ``fog_path`` (the scattering step): two. Once the camera segment is split, most
#: of a fog headline's half-vs-half ΔE00 is colour noise from the wavelengths (fog_exp, 128 px,
#: 64 spp per half: chroma-only p95 1.73 against lightness-only 0.88); two sets bring the p95
#: from 1.85 to 1.17, next to the 1.15 of an RGB render of the same paths, for 1.1–1.5× the time;
#: three gain nothing more (1.14, 1.6× the time), docs/reference.md §10.
FOG_WAVELENGTH_SETS = 2


def _tiny(values) -> bool:
    return max(values) * math.pi < float(np.finfo(np.float32).tiny)


def step_skip_reasons(scene: Scene) -> dict[str, str]:
    """Why the scene cannot show each step's effect.

    Conservative, like :mod:`compare.scene.features`: a step is skipped only when its effect is
    provably absent (e.g. no Ks > 0 means the lobe's normalisation cannot change a pixel).

    Returns
    -------
    dict
        Every name of :data:`.ladder.STEP_NAMES` -> the reason, or "" when the step is rendered
        (``model`` always is).
    """
    f = scene_features(scene)
    out = {name: "" for name in STEP_NAMES}
    if not f.has_specular:
        out["brdf"] = ("no specular term (every Ks is 0 or no light has a specular colour): the "
                       "lobe's normalisation cannot show")
        out["coating"] = ("no specular term (every Ks is 0 or no light has a specular colour): "
                          "a Lambertian surface has no coating to show")
    why = []
    for i, li in enumerate(scene.lights):
        k0, k1, _ = (float(k) for k in li.attenuation)
        if li.is_positional and (k0 != 0.0 or k1 != 0.0):
            why.append(f"lights[{i}] has k0/k1 attenuation")
        if f.has_specular and li.spectrum is None and tuple(li.specular) != tuple(li.diffuse) \
                and any(c != 0 for c in li.specular):
            why.append(f"lights[{i}] has a specular colour of its own")
    if f.has_ambient:
        why.append("ambient light")
    if f.has_emission:
        why.append("emission")
    if not why:
        out["lights"] = ("every positional light already falls off as 1/(k2·d²), one colour per "
                         "light, no ambient, no emission: physical emitters give the same light")
    if not f.has_fog:
        out["fog"] = f.left_out.get("fog", "scene has no fog")
    if not f.needs_interreflection:
        reason = f.left_out.get("interreflection", "no object can see another")
        out["shadows"] = f"no occluder: {reason}"
        out["global"] = f"nothing can see anything else: {reason}"
    if not f.has_fog:
        out["scattering"] = f.left_out.get("fog", "scene has no fog")
    return out


# --------------------------------------------------------------------------------------------
# Shared pieces

def _without_fog(d: dict) -> dict:
    d = {k: v for k, v in d.items() if k not in ("fog", "fog_boundary")}
    d["sensor"] = {k: v for k, v in d["sensor"].items() if k != "medium"}
    return d


def _ldsampler(d: dict) -> None:
    d["sensor"] = dict(d["sensor"])
    d["sensor"]["sampler"] = dict(d["sensor"]["sampler"], type="ldsampler")


def _compositing(scene: Scene) -> str:
    return "film_alpha" if any(c != 0 for c in scene.background) else "none"


#: Nodes of the emission density between the spectra's own (nm): the colour matching
#: functions' shape between a smooth spectrum's nodes.
EMISSION_DENSITY_STEP_NM = 5.0
#: :func:`_spikiness` below which the sensor's wavelength distribution is kept: a smooth
#: illuminant gains nothing from the mixture and loses the sensor's stratification
#: (colorchecker under illuminant A, 64 spp, equal time: p95 0.44 sensor-only against 0.72
#: mixed); lines and fluorescent lamps are far above it (wright_guild_primaries 35 → 1.7 at
#: equal spp, colorchecker_fluorescent 2.3 → 0.59).
SPIKY_EMISSION = 0.1


def emission_density(scene: Scene) -> np.ndarray | None:
    """(N, 2) nodes (nm, 1/nm) of the emission half of the wavelength mixture
    (:func:`.wavelength_sets.wavelength_mixture`): the mean over the lights with a spectrum of
    their own of S(λ)·(x̄ + ȳ + z̄)(λ), each normalised to unit integral over 360–830 nm
    (piecewise linear).

    The matching functions keep the density where the light can be seen: a line is found by
    every sample of this density, a smooth illuminant is sampled about as the sensor samples
    (illuminant A without them puts a third of its samples past 700 nm and measured 1.7× the
    sensor's noise). None where no light has a spectrum of its own (RGB lights are upsampled
    smoothly: the sensor's distribution suits them) or none of them is spiky
    (:data:`SPIKY_EMISSION`)."""
    curves = [spectra.spectrum_samples(li.spectrum) for li in scene.lights if li.spectrum is not None]
    if not curves or max(_spikiness(wl, v) for wl, v in curves) < SPIKY_EMISSION:
        return None
    fine = np.arange(spectra.LAMBDA_MIN_NM, spectra.LAMBDA_MAX_NM + 0.5, EMISSION_DENSITY_STEP_NM)
    grid = np.unique(np.concatenate([fine, *[wl for wl, _ in curves]]))
    weight = spectra.cmf_sum(grid)
    dens = []
    for wl, v in curves:
        d = np.interp(grid, wl, v, left=0.0, right=0.0) * weight
        area = float(np.trapezoid(d, grid))
        if area > 0.0:
            dens.append(d / area)
    if not dens:
        return None
    return np.column_stack([grid, np.mean(dens, axis=0)])


def _spikiness(wl: np.ndarray, v: np.ndarray) -> float:
    """Largest departure of a spectrum (1 nm grid) from its own 21 nm running mean, over its
    peak: about 0.75 for a 10 nm line, 0.6 for FL2's mercury lines, near 0 for a smooth
    illuminant."""
    g = np.arange(spectra.LAMBDA_MIN_NM, spectra.LAMBDA_MAX_NM + 0.5, 1.0)
    d = np.interp(g, wl, v, left=0.0, right=0.0)
    peak = float(d.max())
    if peak <= 0.0:
        return 0.0
    smooth = np.convolve(np.pad(d, 10, mode="edge"), np.ones(21) / 21.0, mode="valid")
    return float(np.max(np.abs(d - smooth))) / peak


def _wavelength_props(scene: Scene, sets: int) -> dict:
    """The integrator properties of ``sets`` wavelength sets, stratified in the mixture with the
    scene's emission where a light's spectrum is spiky (:func:`emission_density`)."""
    dens = emission_density(scene)
    if dens is None:
        return {"wavelength_sets": sets} if sets > 1 else {}
    return {"wavelength_sets": sets,
            "wavelength_emission": " ".join(f"{w:.6g} {v:.6g}" for w, v in dens)}


def _direct_plan(scene: Scene, base: Plan, d: dict, integrator: dict, step: str,
                 notes: dict[str, str], extra: dict[str, Any] | None = None) -> Plan:
    """A plan rendered by ``ladder_direct`` (ldsampler, film alpha = coverage,
    :data:`DIRECT_WAVELENGTH_SETS` wavelength sets)."""
    _ldsampler(d)
    integrator = {**integrator, **_wavelength_props(scene, DIRECT_WAVELENGTH_SETS)}
    d["integrator"] = integrator
    compositing = _compositing(scene)
    settings = dict(base.settings)
    settings.update(integrator="ladder_direct", integrator_reason=f"effect ladder step {step!r}",
                    max_depth=None, sampler="ldsampler", compositing=compositing,
                    ladder_integrator={k: v for k, v in integrator.items()
                                       if not isinstance(v, dict)}, **(extra or {}))
    features = scene_features(scene)
    left = {k: v for k, v in features.left_out.items() if not k.startswith("sweep.")}
    left.update(notes)
    return Plan(scene_dict=d, integrator="ladder_direct", max_depth=None, shape_ids=base.shape_ids,
                compositing=compositing, environment_rgb=(0.0, 0.0, 0.0),
                background_rgb=base.background_rgb, settings=settings, left_out=left)


def _gl_fog_props(scene: Scene) -> dict:
    fog = scene.fog
    if not scene_features(scene).has_fog:
        return {}
    return {"gl_fog_mode": fog.mode, "gl_fog_density": float(fog.density),
            "gl_fog_start": float(fog.start), "gl_fog_end": float(fog.end),
            "gl_fog_distance": fog.distance, **_fog_colour(scene)}


def _fog_colour(scene: Scene) -> dict:
    """``fog_color`` (an emissive RGB), absent when black (Mitsuba refuses an all-zero one)."""
    rgb = [max(float(c), 0.0) for c in scene.fog.color]
    return {"fog_color": _rgb(rgb)} if not _tiny(rgb) else {}


def _eye_props(scene: Scene) -> dict:
    cam = scene.camera
    eye, target = np.asarray(cam.eye, float), np.asarray(cam.target, float)
    axis = (target - eye) / np.linalg.norm(target - eye)
    return {"eye": [float(c) for c in eye], "view_axis": [float(c) for c in axis]}


# --------------------------------------------------------------------------------------------
# OpenGL's lights and material (model, brdf)

def gl_light_emitters(scene: Scene, index: int, has_specular: bool,
                      notes: dict[str, str]) -> dict[str, dict]:
    """Emitters for OpenGL light ``index`` with their roles (see :mod:`.direct_light`).

    Parameters
    ----------
    scene, index
        The scene and the light's index in ``scene.lights``.
    has_specular
        Whether any specular term exists (else the specular colour is not needed).
    notes
        ``left_out`` notes, added to (negative colours clipped).

    Returns
    -------
    dict
        Emitter id ``light_<index>__gl_<role>`` -> plan dict. Values are π·colour (linear sRGB
        upsampled as an illuminant, or the light's spectrum), attenuation and spot factor
        OpenGL's own (``glspot``; ``directional`` has none), so that a ``gl_blinn`` surface
        receives exactly OpenGL's per-light terms (GL 2.1 §2.14.1).
    """
    li = scene.lights[index]
    key = f"lights[{index}]"
    if li.kind == "directional":
        dvec = np.asarray(li.direction, dtype=np.float64)
        geo = {"type": "directional", "direction": (dvec / np.linalg.norm(dvec)).tolist()}
        value_key = "irradiance"
    else:
        axis = np.asarray(li.spot_direction, dtype=np.float64)
        geo = {"type": "glspot", "position": [float(c) for c in li.position],
               "axis": (axis / np.linalg.norm(axis)).tolist(),
               "exponent": float(li.spot_exponent),
               "cutoff_deg": float(li.spot_cutoff_deg) if li.is_spot else 180.0,
               "attenuation": [float(k) for k in li.attenuation]}
        value_key = "intensity"

    def colour(rgb, what: str):
        rgb = tuple(float(c) for c in rgb)
        if min(rgb) < 0:
            notes[f"{key}.{what}.negative"] = (
                f"{what} colour {rgb} has negative components; no emitter emits negative power: "
                "clipped to 0")
            rgb = tuple(max(c, 0.0) for c in rgb)
        return None if _tiny(rgb) else _rgb([math.pi * c for c in rgb])

    out: dict[str, dict] = {}
    spec_rgb = tuple(li.specular) if has_specular else (0.0, 0.0, 0.0)
    if li.spectrum is not None:
        out["ds"] = _emitter_value(li, 1.0, notes, key)
    elif spec_rgb == tuple(li.diffuse):
        v = colour(li.diffuse, "diffuse")
        if v is not None:
            out["ds"] = v
    else:
        for role, rgb, what in (("d", li.diffuse, "diffuse"), ("s", spec_rgb, "specular")):
            v = colour(rgb, what)
            if v is not None:
                out[role] = v
    if any(c != 0 for c in li.ambient):
        v = colour(li.ambient, "ambient")
        if v is not None:
            out["a"] = v
    return {f"light_{index}{ROLE_SEP}{role}": dict(geo, **{value_key: v}) for role, v in out.items()}


def gl_material_props(scene: Scene, index: int) -> dict:
    """Ka (reflectance), Ke (radiance) of object ``index``'s effective material."""
    m = scene.object_material(index)
    props: dict[str, Any] = {}
    if any(c > 0 for c in m.ambient):
        props["ka"] = _rgb(_clip01(m.ambient))
    if any(c > 0 for c in m.emission):
        props["ke"] = _rgb(max(float(c), 0.0) for c in m.emission)
    return props


def gl_blinn_bsdf(scene: Scene, index: int, has_specular: bool) -> dict:
    """The ``gl_blinn`` description of object ``index`` (OpenGL's own terms)."""
    m = scene.object_material(index)
    lm = scene.light_model
    if m.reflectance_spectrum is not None:
        wl, kd_v = spectra.spectrum_samples(m.reflectance_spectrum)
        kd = _spectrum(wl, kd_v)
    else:
        kd = _rgb(_clip01(m.diffuse))
    b: dict[str, Any] = {"type": "gl_blinn", "kd": kd, "q": float(m.shininess),
                         "specular": lm.specular, "two_sided": bool(lm.two_sided)}
    if has_specular and any(c > 0 for c in m.specular):
        b["ks"] = _rgb(_clip01(m.specular))
    if not lm.local_viewer:
        cam = scene.camera
        v = np.asarray(cam.eye, float) - np.asarray(cam.target, float)
        b["view"] = (v / np.linalg.norm(v)).tolist()
    b.update(gl_material_props(scene, index))
    return b


def _gl_scene(scene: Scene, base: Plan, bsdf_for, notes: dict[str, str]) -> dict:
    features = scene_features(scene)
    d = _without_fog(copy.copy(base.scene_dict))
    d = {k: v for k, v in d.items() if not k.startswith("light_") and k != "ambient_environment"}
    for sid, i in base.shape_ids.items():
        sh = {k: v for k, v in base.scene_dict[sid].items() if k != "emitter"}
        sh["bsdf"] = bsdf_for(i, base.scene_dict[sid]["bsdf"])
        d[sid] = sh
    for i in range(len(scene.lights)):
        d.update(gl_light_emitters(scene, i, features.has_specular, notes))
    amb = tuple(max(float(c), 0.0) for c in scene.light_model.ambient)
    if features.has_ambient and not _tiny(amb):
        d[f"ambient{ROLE_SEP}env"] = {"type": "constant", "radiance": _rgb(amb)}
    return d


def _gl_notes(scene: Scene) -> dict[str, str]:
    notes = {
        "model.clamp": ("OpenGL clamps each colour to [0, 1] (GL 2.1 §2.14.6); a radiance is not "
                        "clamped, so where the heuristic saturates the model step is brighter"),
        "model.spectral": ("OpenGL's products (Kd·Ld, Ka·A, ...) are per RGB channel; here they "
                           "are products of spectra (reflectance upsampling × D65-based "
                           "illuminants): equal for neutral colours, measured otherwise"),
    }
    if scene.light_model.separate_specular:
        notes["model.separate_specular"] = (
            "GL_SEPARATE_SPECULAR_COLOR only changes where OpenGL clamps (no textures here); "
            "without clamping the sum is the same")
    return notes


def plan_model(scene: Scene, base: Plan) -> Plan:
    """``model``: OpenGL's equation at the visible surface, evaluated spectrally."""
    f = scene_features(scene)
    notes = _gl_notes(scene)
    d = _gl_scene(scene, base, lambda i, _b: gl_blinn_bsdf(scene, i, f.has_specular), notes)
    integ = {"type": "ladder_direct", "lighting": "gl", **_eye_props(scene), **_gl_fog_props(scene)}
    return _direct_plan(scene, base, d, integ, "model", notes)


def plan_brdf(scene: Scene, base: Plan) -> Plan:
    """``brdf``: the model step with the energy-conserving microfacet lobe."""
    notes = _gl_notes(scene)
    for k, v in base.left_out.items():
        if ".material." in k or k.endswith(".specular_lobe"):
            notes[k] = v

    f = scene_features(scene)
    lobe_notes: dict[str, str] = {}

    def wrap(i: int, _headline: dict) -> dict:
        physical, _ = plan_bsdf(scene, i, f.has_specular, lobe_notes, lobe="conductor")
        return {"type": "gl_attributes", "bsdf": physical, **gl_material_props(scene, i)}
    d = _gl_scene(scene, base, wrap, notes)
    notes.update(lobe_notes)
    notes["brdf.fresnel"] = "no Fresnel term: the lobe's albedo is Ks at every angle (the coating step adds it)"
    integ = {"type": "ladder_direct", "lighting": "gl", **_eye_props(scene), **_gl_fog_props(scene)}
    return _direct_plan(scene, base, d, integ, "brdf", notes)


def plan_coating(scene: Scene, base: Plan) -> Plan:
    """``coating``: the brdf step with the headline's materials (Fresnel, coating, metals)."""
    notes = _gl_notes(scene)
    for k, v in base.left_out.items():
        if ".material." in k or k.endswith(".specular_lobe"):
            notes[k] = v

    def wrap(i: int, physical: dict) -> dict:
        return {"type": "gl_attributes", "bsdf": physical, **gl_material_props(scene, i)}
    d = _gl_scene(scene, base, wrap, notes)
    integ = {"type": "ladder_direct", "lighting": "gl", **_eye_props(scene), **_gl_fog_props(scene)}
    return _direct_plan(scene, base, d, integ, "coating", notes)


# --------------------------------------------------------------------------------------------
# Physical emitters, fog, shadows

def _physical_notes(base: Plan) -> dict[str, str]:
    return {k: v for k, v in base.left_out.items() if not k.startswith("fog.")}


def plan_lights(scene: Scene, base: Plan) -> Plan:
    """``lights``: the headline translation's emitters and BSDFs, unshadowed, no fog."""
    d = _without_fog(copy.copy(base.scene_dict))
    notes = _physical_notes(base)
    notes["visibility"] = "not tested in this step (no shadows)"
    # OpenGL's fog blend stays on the camera ray until the fog step replaces it by the medium,
    # so that this step changes the emitters only.
    integ = {"type": "ladder_direct", "lighting": "physical", **_eye_props(scene), **_gl_fog_props(scene)}
    distances = base.settings.get("point_reference_distance") or {}
    if distances:
        notes["lights.attenuation_distance"] = (
            "k0/k1 attenuation matched to inverse square at " + ", ".join(
                f"{k}: d_ref = {v:.4g}" for k, v in distances.items()) + " (equal there only)")
    return _direct_plan(scene, base, d, integ, "lights", notes,
                        {"attenuation_reference_distance": dict(distances)})


def fog_medium(scene: Scene, base: Plan) -> dict:
    """The closed-form medium: σt, the box (camera, objects and positional lights, ×1.05)."""
    sigma, rule = fog_sigma_t(scene)
    shapes = {sid: base.scene_dict[sid] for sid in base.shape_ids}
    lo, hi = _scene_bounds(scene, shapes)
    centre = (lo + hi) / 2
    half = (hi - lo) / 2 * 1.05 + 1e-3 * max(float(np.max(hi - lo)), 1.0)
    return {"sigma_t": sigma, "rule": rule, "box_min": (centre - half).tolist(),
            "box_max": (centre + half).tolist()}


def plan_fog(scene: Scene, base: Plan, *, visibility: bool = False) -> Plan:
    """``fog`` (and ``shadows`` of a fog scene): a homogeneous medium in closed form."""
    d = _without_fog(copy.copy(base.scene_dict))
    med = fog_medium(scene, base)
    notes = _physical_notes(base)
    notes["fog.distance"] = (f"the medium measures the true (radial) distance from the eye; "
                             f"OpenGL here uses {scene.fog.distance}")
    notes["fog.light_paths"] = ("light reaching a surface is attenuated by the medium too, and the "
                                "medium's own radiance lights surfaces; OpenGL fogs the camera "
                                "ray only")
    if scene.fog.mode != "exp":
        notes["fog.mode"] = med["rule"]
    notes["fog.scattering"] = ("the closed-form medium does not scatter the scene's lights (the "
                               "scattering step does)")
    if not visibility:
        notes["visibility"] = "not tested in this step (no shadows)"
    integ = {"type": "ladder_direct", "lighting": "physical", "visibility": bool(visibility),
             "environment_samples": SHADOW_ENVIRONMENT_SAMPLES if visibility else 1,
             "sigma_t": float(med["sigma_t"]), "box_min": med["box_min"], "box_max": med["box_max"],
             **_fog_colour(scene), **_eye_props(scene)}
    return _direct_plan(scene, base, d, integ, "shadows" if visibility else "fog", notes,
                        {"fog": {**med, "source_rgb": [float(c) for c in scene.fog.color]}})


def plan_shadows(scene: Scene, base: Plan) -> Plan:
    """``shadows``: direct light with shadow rays to lights, area emitters and the environment."""
    if scene_features(scene).has_fog:
        return plan_fog(scene, base, visibility=True)
    d = _without_fog(copy.copy(base.scene_dict))
    integ = {"type": "ladder_direct", "lighting": "physical", "visibility": True,
             "environment_samples": SHADOW_ENVIRONMENT_SAMPLES, **_eye_props(scene)}
    return _direct_plan(scene, base, d, integ, "shadows", _physical_notes(base))


def plan_shadows_stock(scene: Scene, base: Plan) -> Plan:
    """Direct light with visibility by Mitsuba's own ``direct`` (no fog): the stock estimator
    the ``shadows`` step is checked against."""
    d = dict(base.scene_dict)
    _ldsampler(d)
    integ: dict[str, Any] = {"type": "direct"}
    if base.compositing == "film_alpha":
        integ["hide_emitters"] = True
    d["integrator"] = integ
    settings = dict(base.settings, integrator="direct", max_depth=None, sampler="ldsampler",
                    integrator_reason="Mitsuba's direct: direct light with shadow rays")
    return replace(base, scene_dict=d, integrator="direct", max_depth=None, settings=settings)


def without_computed_ambient(scene: Scene, plan: Plan) -> Plan:
    """``plan`` with the ambient environment dropped where it stood for interreflection.

    A path-traced plan computes the light surfaces send each other; in a closed scene OpenGL's
    ambient term stood for exactly that light, so keeping it would count it twice
    (:func:`compare.scene.enclosure.ambient_role`). An open scene keeps it: there it is sky light.
    The decision is recorded in ``settings["ambient_role"]`` and, when dropped, ``left_out``.
    """
    d = plan.scene_dict
    if "ambient_environment" not in d:
        return plan
    role, why = ambient_role(scene)
    settings = dict(plan.settings, ambient_role=role, ambient_role_reason=why)
    if role != "interreflection":
        return replace(plan, settings=settings)
    d = {k: v for k, v in d.items() if k != "ambient_environment"}
    left = {k: v for k, v in plan.left_out.items() if k != "ambient.model"}
    left["ambient"] = (f"{why}; the path-traced reference computes that light, so the ambient "
                       "environment is dropped (never both)")
    settings["environment_rgb"] = [0.0, 0.0, 0.0]
    return replace(plan, scene_dict=d, environment_rgb=(0.0, 0.0, 0.0), settings=settings, left_out=left)


def _ladder_path_plan(scene: Scene, base: Plan) -> Plan:
    """The headline's path-traced plan with the project's ``ladder_path`` for Mitsuba's ``path``.

    The same scene, BSDFs, emitters and depth; the estimator samples every light at every
    vertex, the environment by BSDF sampling, the light of point-like lights also through a
    light-path vertex (weighted by multiple importance), and evaluates every path at
    :data:`PATH_WAVELENGTH_SETS` sets of wavelengths (:mod:`.direct_light`), which reaches a
    given noise floor in a fraction of stock ``path``'s time (docs/reference.md §5). A camera ray that misses returns 0 with alpha 0, so
    the background is composited by film alpha (no ray-cast coverage needed). The export
    (:mod:`.export`) keeps stock ``path``, which estimates the same image. The sampler is
    ``ldsampler``: the passes add many render calls of 16–64 spp, and its randomised point sets
    keep their advantage when combined so (ambient_occlusion, 96 px, 256 spp in sixteen calls of
    16: p95 0.63, in one call 0.63) where ``multijitter``'s stratification is lost (2.40 against
    0.58), docs/reference.md §4.
    """
    return _with_ladder_path(scene, base, dict(base.scene_dict), reason=PATH_REASON)


#: Why a path-traced headline renders with ``ladder_path`` (recorded in its settings).
PATH_REASON = ("path tracing (light reaches the camera after more than one bounce): ladder_path, "
               "every light sampled at every vertex, the environment by BSDF sampling, point "
               "lights also through a light-path vertex, two wavelength sets per path; stock "
               "path in the export")


def _with_ladder_path(scene: Scene, base: Plan, d: dict, *, reason: str, medium: dict | None = None,
                      settings: dict | None = None, left_out: dict | None = None) -> Plan:
    """``base`` rendered by ``ladder_path`` (``ldsampler``, film alpha) over the scene dict ``d``;
    ``medium`` the closed-form medium's integrator properties, ``settings`` and ``left_out``
    what the plan adds to or keeps of the base's."""
    _ldsampler(d)
    integ = {"type": "ladder_path", "max_depth": int(base.max_depth or 8), "rr_depth": PATH_RR_DEPTH,
             **_wavelength_props(scene, PATH_WAVELENGTH_SETS), "light_vertex": True,
             **(medium or {}), **_eye_props(scene)}
    d["integrator"] = integ
    compositing = _compositing(scene)
    merged = dict(base.settings)
    merged.update(integrator="ladder_path", compositing=compositing, sampler="ldsampler",
                  integrator_reason=reason, environment_rgb=[0.0, 0.0, 0.0],
                  ladder_integrator={k: v for k, v in integ.items() if not isinstance(v, dict)},
                  **(settings or {}))
    return replace(base, scene_dict=d, integrator="ladder_path", compositing=compositing,
                   environment_rgb=(0.0, 0.0, 0.0), settings=merged,
                   left_out=base.left_out if left_out is None else left_out)


def plan_global(scene: Scene, base: Plan) -> Plan:
    """``global``: the headline translation (interreflection); for a fog scene the fog step's
    closed-form medium (with its fog-colour source) under full transport (``ladder_path``), so
    that this step adds interreflection only and ``scattering`` the fog's physics."""
    if not scene_features(scene).has_fog:
        plan = without_computed_ambient(scene, base)
        if plan.integrator != "path":
            return plan
        return _ladder_path_plan(scene, plan)
    d = _without_fog(copy.copy(base.scene_dict))
    med = fog_medium(scene, base)
    notes = _physical_notes(base)
    notes["fog.distance"] = (f"the medium measures the true (radial) distance from the eye; "
                             f"OpenGL here uses {scene.fog.distance}")
    notes["fog.light_paths"] = ("every path segment passes through the medium (attenuated, plus "
                                "the medium's fog-colour radiance); OpenGL fogs the camera ray only")
    if scene.fog.mode != "exp":
        notes["fog.mode"] = med["rule"]
    notes["fog.scattering"] = ("the closed-form medium does not scatter the scene's lights (the "
                               "scattering step does)")
    left = {k: v for k, v in base.left_out.items() if not k.startswith("fog.")}
    left.update(notes)
    medium = {"sigma_t": float(med["sigma_t"]), "box_min": med["box_min"], "box_max": med["box_max"],
              **_fog_colour(scene)}
    plan = _with_ladder_path(scene, base, d, reason="fog scene: full transport through the closed-form medium",
                             medium=medium, left_out=left,
                             settings={"fog": {**med, "source_rgb": [float(c) for c in scene.fog.color]}})
    return without_computed_ambient(scene, plan)


def plan_scattering_step(scene: Scene, base: Plan, *, stock: bool = False) -> Plan:
    """``scattering``: the scattering medium (:mod:`.scattering_fog`) rendered by ``fog_path``
    in closed form, or with ``stock=True`` by stock ``volpath`` (the XML export's integrator,
    the estimator ``fog_path`` is checked against; also where the scene file forces
    ``reference.integrator = "volpath"``)."""
    plan = plan_scattering(scene, base)
    closed_form = not stock and "fog" in plan.scene_dict   # no medium: a step the scene cannot show
    if closed_form and scene.reference.integrator == "volpath":
        plan = replace(plan, settings=dict(plan.settings, integrator_reason=(
            "reference.integrator = 'volpath' in the scene file: stock volpath through the "
            "scattering medium")))
    elif closed_form:
        med = fog_medium(scene, base)
        plan = closed_form_plan(plan, med["box_min"], med["box_max"],
                                wavelengths=_wavelength_props(scene, FOG_WAVELENGTH_SETS))
    return without_computed_ambient(scene, plan)


def plan_scattering_stock(scene: Scene, *, tessellation: int | None = None,
                          reason: str | None = None) -> Plan:
    """The ``scattering`` step's plan with stock ``volpath`` (benchmarks and tests compare it
    with the step's ``fog_path``; scalar variants render it), ``reason`` its integrator_reason."""
    scene, unit_scale = unit_scaled(scene)
    plan = plan_scattering_step(scene, plan_scene(scene, tessellation=tessellation), stock=True)
    extra = {"unit_scale": unit_scale} if unit_scale != 1.0 else {}
    if reason is not None:
        extra["integrator_reason"] = reason
    return replace(plan, settings=dict(plan.settings, ladder_step="scattering", **extra))


#: Why a scalar variant renders the scattering step with stock volpath.
SCALAR_FOG_REASON = ("fog scene on a scalar variant: fog_path needs a JIT variant (llvm_/cuda_), "
                     "so stock volpath renders the scattering medium")


def for_variant(plan: Plan, scene: Scene, variant: str, *, tessellation: int | None = None) -> Plan:
    """``plan``, or where the variant cannot run it (``fog_path`` on a scalar variant) the
    stock ``volpath`` plan of the same step."""
    if plan.integrator == "fog_path" and variant.startswith("scalar"):
        return plan_scattering_stock(scene, tessellation=tessellation, reason=SCALAR_FOG_REASON)
    return plan


def plan_step(scene: Scene, step: str, *, tessellation: int | None = None) -> Plan:
    """The plan of ladder step ``step``.

    Parameters
    ----------
    scene
        A validated scene.
    step
        One of :data:`.ladder.STEP_NAMES` (the plan is built even for a step the scene cannot
        show; :func:`step_skip_reasons` says which those are).
    tessellation
        As :func:`.translate.plan_scene`.

    Returns
    -------
    Plan
        With ``settings["ladder_step"] = step``.
    """
    scene, unit_scale = unit_scaled(scene)       # as plan_scene does: the steps' plugins see its lengths
    base = plan_scene(scene, tessellation=tessellation)
    plan = {"model": plan_model, "brdf": plan_brdf, "coating": plan_coating, "lights": plan_lights,
            "fog": plan_fog, "shadows": plan_shadows, "global": plan_global,
            "scattering": plan_scattering_step}[step](scene, base)
    extra = {"unit_scale": unit_scale} if unit_scale != 1.0 else {}
    return replace(plan, settings=dict(plan.settings, ladder_step=step, **extra))
