"""The heuristic side of the error budget: the heuristic's own shortcuts, one link each.

A heuristic variant differs from the ladder's ``model`` step (OpenGL's equation evaluated
spectrally per pixel on the exact surface, integrated over each pixel's area) by several
approximations of its own before any physics: it interpolates colours between vertices, draws a
tessellated surface, lights display-encoded values and clamps them, specular with another lobe
than the scene's light model, and samples each pixel at its centre. Each is removed in turn by
re-rendering with the heuristic renderer itself (noise-free, milliseconds), in one fixed order
(:data:`HEURISTIC_LINKS`):

    variant → per-pixel (Phong) shading → fine tessellation → the scene's specular model
            → linear unclamped workflow → pixel-area sampling → ``model``

A link the variant does not take (a Phong-shaded variant has no interpolation link) is absent
from its chain, not a zero. The last image, the supersampled per-pixel heuristic, differs from
``model`` only by what RGB products cannot express: the spectral link (:func:`spectral_effect`).

The links do not commute (interpolation error depends on the tessellation, clamping on the
workflow), so their sizes depend on the order; docs/metrics.md §8 gives the order's reasons and
how much it moves each link on one scene.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from compare.core.errors import InputError
from compare.core.result import RenderResult
from compare.heuristic import render_heuristic
from compare.scene.model import ImageSpec, Scene

#: Segments of the fine tessellation: a sphere of radius r px polygonised with n segments around
#: deviates from the exact silhouette by r·(1 − cos(π/n)), 0.03 px for r = 100 px and n = 128, far
#: below a pixel; finer tessellations only cost time.
FINE_TESSELLATION = 128

#: Samples per pixel axis of the pixel-area (supersampled) image: an odd count puts the middle
#: sample on the pixel centre (its object id is the centre-sampled image's); 5 × 5 box-filtered
#: samples leave a coverage error of at most 1/50 of an edge's contrast per pixel, against the
#: box filter the reference integrates.
AREA_SAMPLES = 5

#: Names of the images at the two ends of the heuristic side: the variant's own image and the
#: ladder's first step.
VARIANT_IMAGE = "heuristic"
MODEL_IMAGE = "model"


@dataclass(frozen=True)
class HeuristicLink:
    """One of the heuristic's own approximations, removed by re-rendering.

    Attributes
    ----------
    name
        The image after the link (``[a-z]+``: part of a link's key ``<source>-<name>``).
    effect
        What the link measures, for tables.
    remove
        ``(scene, settings) -> settings`` with the approximation removed, or None when the
        settings do not take it (the link is then absent).
    """

    name: str
    effect: str
    remove: Callable[[Scene, dict[str, Any]], dict[str, Any] | None]


def _effective_tessellations(scene: Scene, tessellation: int | None) -> list[int]:
    return [int(tessellation if tessellation is not None else o.tessellation)
            for o in scene.objects if o.shape != "mesh"]


def _per_pixel(scene: Scene, s: dict[str, Any]) -> dict[str, Any] | None:
    return None if s["shading"] == "phong" else {**s, "shading": "phong"}


def _fine(scene: Scene, s: dict[str, Any]) -> dict[str, Any] | None:
    tess = _effective_tessellations(scene, s["tessellation"])
    if not tess or min(tess) >= FINE_TESSELLATION:
        return None      # only mesh files (drawn as they are) or already fine
    return {**s, "tessellation": max(FINE_TESSELLATION, max(tess))}


def _scene_lobe(scene: Scene, s: dict[str, Any]) -> dict[str, Any] | None:
    own = scene.light_model.specular
    return None if s["specular"] == own else {**s, "specular": own}


def _linear_float(scene: Scene, s: dict[str, Any]) -> dict[str, Any] | None:
    if s["workflow"] == "linear" and not s["clamp"]:
        return None
    return {**s, "workflow": "linear", "clamp": False}


def _pixel_area(scene: Scene, s: dict[str, Any]) -> dict[str, Any] | None:
    return None if s["area_samples"] > 1 else {**s, "area_samples": AREA_SAMPLES}


#: The heuristic links in their fixed order (docs/metrics.md §8 gives its reasons): the geometric
#: approximations first (where the equation is evaluated), then what is computed there.
HEURISTIC_LINKS: tuple[HeuristicLink, ...] = (
    HeuristicLink("perpixel", "interpolation (per-vertex → per-pixel shading)", _per_pixel),
    HeuristicLink("fine", f"tessellation (→ {FINE_TESSELLATION} segments)", _fine),
    HeuristicLink("lobe", "specular model (→ the scene's)", _scene_lobe),
    HeuristicLink("linear", "gamma workflow and clamping (→ linear, unclamped)", _linear_float),
    HeuristicLink("area", f"pixel sampling (centre → pixel area, {AREA_SAMPLES}×{AREA_SAMPLES})",
                  _pixel_area),
)

#: Link name -> effect, for every heuristic link.
HEURISTIC_EFFECTS: dict[str, str] = {lk.name: lk.effect for lk in HEURISTIC_LINKS}

#: The upsampling Mitsuba 3 applies to an RGB reflectance or emission in a spectral variant.
RGB_UPSAMPLING = ("Mitsuba 3 upsamples each RGB colour after Jakob & Hanika 2019, an emitter's "
                  "times its D65 spectrum")


def start_settings(scene: Scene, settings: dict[str, Any]) -> dict[str, Any]:
    """A variant's renderer settings in the chain's form: ``shading``, ``workflow``,
    ``specular`` (None resolved to the scene's light model, so equal images have equal settings),
    ``tessellation``, ``clamp`` (default True, OpenGL's) and ``area_samples`` (1: the pixel
    centre)."""
    known = ("shading", "workflow", "specular", "tessellation", "clamp")
    unknown = sorted(set(settings) - set(known))
    if unknown:
        raise InputError(f"variant settings {unknown} are not settings of the heuristic chain "
                         f"(allowed: {', '.join(known)})")
    return {"shading": settings.get("shading", "gouraud"), "workflow": settings.get("workflow", "linear"),
            "specular": settings.get("specular") or scene.light_model.specular,
            "tessellation": settings.get("tessellation"),
            "clamp": bool(settings.get("clamp", True)), "area_samples": 1}


def chain_settings(scene: Scene, settings: dict[str, Any],
                   links: tuple[HeuristicLink, ...] = HEURISTIC_LINKS) -> list[tuple[str, dict[str, Any]]]:
    """The images of a variant's heuristic chain: ``[(name, settings), ...]``.

    The first entry is the variant itself (:data:`VARIANT_IMAGE`, its :func:`start_settings`),
    then one entry per link it takes, in ``links`` order; each link's settings build on the
    previous entry's. A link the variant does not take has no entry.
    """
    cur = start_settings(scene, settings)
    out = [(VARIANT_IMAGE, cur)]
    for lk in links:
        nxt = lk.remove(scene, cur)
        if nxt is not None:
            out.append((lk.name, nxt))
            cur = nxt
    return out


def box_downsample(values: np.ndarray, k: int) -> np.ndarray:
    """The mean of each k × k block: a box filter over each output pixel's area.

    Parameters
    ----------
    values
        (k·H, k·W, C) linear values (CIE XYZ); averaging is only meaningful on linear light.

    Returns
    -------
    (H, W, C) float32.
    """
    h, w = values.shape[0] // k, values.shape[1] // k
    v = np.asarray(values, dtype=np.float64).reshape(h, k, w, k, -1)
    return v.mean(axis=(1, 3)).astype(np.float32)


def render_chain_image(scene: Scene, settings: dict[str, Any], *, backend: str = "auto") -> RenderResult:
    """The heuristic image of one chain entry (:func:`chain_settings`).

    ``area_samples`` k > 1 renders the scene k times wider and higher through the same camera
    (the same frustum, so sample (i, j) of output pixel (x, y) lies at ((x + (i + ½)/k),
    (y + (j + ½)/k)) in its pixel) and box-averages the XYZ of each k × k block; its object ids
    are the middle samples' (k odd: the pixel centres). The framebuffer is the XYZ's linear sRGB
    only for k = 1; for k > 1 it is the block mean of the float framebuffer (linear workflow).
    """
    s = dict(settings)
    k = int(s.pop("area_samples"))
    if k == 1:
        return render_heuristic(scene, **s, backend=backend)
    big = replace(scene, image=ImageSpec(width=scene.image.width * k, height=scene.image.height * k))
    r = render_heuristic(big, **s, backend=backend)
    mid = k // 2
    return replace(r, xyz=box_downsample(r.xyz, k), framebuffer=box_downsample(r.framebuffer, k),
                   object_id=np.ascontiguousarray(r.object_id[mid::k, mid::k]),
                   settings={**r.settings, "area_samples": k})


class ChainCache:
    """The chain images and links of one scene, shared by its variants.

    From the specular-model link on, every variant of a scene reaches the same images (per-pixel,
    fine, the scene's lobe, linear unclamped, pixel area), so their links and the spectral link
    are computed once per scene: :func:`compare.analysis.budget.heuristic_terms` looks them up by
    the settings of the two images they join. One cache per scene (the image size is not part of
    the key); a copy shipped to another process simply starts empty there.
    """

    def __init__(self) -> None:
        self.images: dict[str, RenderResult] = {}
        self.links: dict[tuple[str, str], Any] = {}

    @staticmethod
    def key(settings: dict[str, Any]) -> str:
        """A chain entry's settings as a stable string."""
        return repr(sorted(settings.items()))

    def image(self, scene: Scene, settings: dict[str, Any], render) -> RenderResult:
        """``render(scene, settings)``, once per settings."""
        k = self.key(settings)
        if k not in self.images:
            self.images[k] = render(scene, settings)
        return self.images[k]

    def link(self, a: str, b: str, compute):
        """``compute()`` once per pair of image keys ``a`` (earlier), ``b`` (later)."""
        if (a, b) not in self.links:
            self.links[(a, b)] = compute()
        return self.links[(a, b)]


def named_spectra(scene: Scene) -> list[str]:
    """Where ``scene`` names a spectrum for the reference: ``lights[i].spectrum`` and
    ``materials.<name>.reflectance_spectrum`` of the objects' effective materials."""
    out = [f"lights[{i}].spectrum" for i, L in enumerate(scene.lights) if L.spectrum is not None]
    seen = set()
    for i in range(len(scene.objects)):
        m = scene.object_material(i)
        if m is not None and m.reflectance_spectrum is not None and m.name not in seen:
            seen.add(m.name)
            out.append(f"materials.{m.name}.reflectance_spectrum")
    return out


def spectral_kind(scene: Scene) -> str:
    """``"upsampling"`` when every colour of ``scene`` is RGB (the spectral link is then the
    RGB-to-spectrum upsampling's uncertainty), ``"spectra"`` when it names any spectrum (a
    physical effect of those spectra)."""
    return "spectra" if named_spectra(scene) else "upsampling"


def spectral_effect(scene: Scene) -> str:
    """The name of the link from the supersampled heuristic to ``model`` for ``scene``."""
    if spectral_kind(scene) == "upsampling":
        return f"RGB-to-spectrum upsampling uncertainty (RGB-only colours: {RGB_UPSAMPLING}), and the translation"
    return "spectral vs RGB products of the named spectra, and the translation"


def grey_rgb_only(scene: Scene) -> bool:
    """Every colour of ``scene`` neutral (r = g = b: global ambient, the lights' colours, the
    objects' effective materials, the fog colour where fog is on) and no named spectrum. On such
    a scene every RGB product is exact, so the spectral link measures only how far the
    upsampling of a grey departs from a flat spectrum (docs/metrics.md §8)."""
    if named_spectra(scene):
        return False
    cols = [scene.light_model.ambient]
    for L in scene.lights:
        cols += [L.ambient, L.diffuse, L.specular]
    for i in range(len(scene.objects)):
        m = scene.object_material(i)
        cols += [m.ambient, m.diffuse, m.specular, m.emission]
    if scene.fog.enabled:
        cols.append(scene.fog.color)
    # exact equality: a scene file's grey is written as equal numbers
    return all(max(map(float, c)) == min(map(float, c)) for c in cols)
