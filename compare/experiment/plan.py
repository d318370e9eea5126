"""Scene x sweep -> the variants a run renders, and the ``--quick`` settings.

A variant is one heuristic (or GL) render setting, identified by a stable id derived from its
settings alone (``gouraud-linear-blinn-t32``), so ids match across runs and machines. Sweep axes
that cannot change the image are dropped by :func:`compare.scene.features.sweep_axes` (their reasons
are in ``scene_features(scene).left_out``), so no time is spent rendering identical images.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field, fields, replace
from typing import Any

from compare.scene.model import ImageSpec, Scene

#: Default value of an axis the scene's sweep does not vary (OpenGL's default shading; the
#: linear workflow the comparator recommends).
DEFAULT_SHADING = "gouraud"
DEFAULT_WORKFLOW = "linear"


@dataclass(frozen=True)
class ExperimentSettings:
    """How a run is sized. All fields are recorded in ``summary.json["settings"]``.

    Attributes
    ----------
    quick
        Demo/CI mode: images at most ``quick_width`` px wide, reference spp at most
        ``quick_spp``.
    quick_width
        Maximum image width in quick mode, px (the height keeps the aspect ratio).
    quick_spp
        Maximum reference spp budget in quick mode.
    warmup, repeats
        Timing rounds per heuristic variant (a warm-up, then >= 5 timed repeats: docs/report.md).
    seed
        Base seed of the reference; convergence levels use ``seed + 1 + level index`` so that
        they are independent of the converged image they are compared with.
    include_gl
        Add one variant drawn by real OpenGL (OSMesa) when it is available.
    reference_max_time_s, quick_reference_max_time_s
        Wall-time budget of the headline reference (the ladder's ``global`` step, path traced
        where the scene needs it); its noise target may stop it earlier. A scene's own
        ``reference.max_time_s`` replaces it in a full run (a scene whose path-traced headline
        needs longer to bound its intervals says so in its file) and caps it with ``quick``. Whether the reference then resolved each error, and how
        sure each statistic is, is in ``stats[mask]["resolved"]`` and ``["ci95"]``.
    reference_step_max_time_s, quick_reference_step_max_time_s
        Wall-time budget of each ladder step below ``global`` (direct lighting, no path tracing:
        most reach the noise target in 0.3-5 s at 256 px wide).

    The budgets add up to the main job's bound (cold, 2 cores, 19 scenes: <= 10 min): 12
    scenes are path traced (15 s each, plus their convergence levels), every scene has 1-5
    direct steps (10 s at most each, 0.3-5 s typical), and the heuristic variants, comparisons
    and page take the rest (docs/report.md, "Time budget of the main job").
    """

    quick: bool = False
    quick_width: int = 64
    quick_spp: int = 64
    warmup: int = 1
    repeats: int = 5
    seed: int = 0
    include_gl: bool = True
    reference_max_time_s: float | None = 15.0
    # --quick renders end by their spp cap (or noise target), never by the clock: the regression
    # check needs the same reference images on every machine, and a pass cut by the time a
    # kernel took to compile there would move its statistics (quick images take well under a
    # second per step once compiled)
    quick_reference_max_time_s: float | None = None
    reference_step_max_time_s: float | None = 10.0
    quick_reference_step_max_time_s: float | None = None

    def reference_time_budget(self, scene_max_time_s: float | None) -> float | None:
        """The converged reference's time budget, seconds (None: no limit)."""
        if scene_max_time_s is not None and not self.quick:
            return float(scene_max_time_s)
        mine = self.quick_reference_max_time_s if self.quick else self.reference_max_time_s
        budgets = [b for b in (mine, scene_max_time_s) if b is not None]
        return min(budgets) if budgets else None

    def step_time_budget(self, scene_max_time_s: float | None) -> float | None:
        """The time budget of each ladder step below ``global``, seconds (None: no limit)."""
        mine = self.quick_reference_step_max_time_s if self.quick else self.reference_step_max_time_s
        budgets = [b for b in (mine, scene_max_time_s) if b is not None]
        return min(budgets) if budgets else None

    def as_dict(self) -> dict[str, Any]:
        """Every field by name (``summary.json["settings"]``); :meth:`from_dict` reads it back."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @classmethod
    def from_dict(cls, settings: dict[str, Any], **overrides: Any) -> ExperimentSettings:
        """The settings recorded by :meth:`as_dict` (keys that are not fields, such as the run's
        ``cache`` and ``scheduler``, are ignored; a missing field takes its default), with
        ``overrides`` applied."""
        names = {f.name for f in fields(cls)}
        return cls(**{**{k: v for k, v in settings.items() if k in names}, **overrides})


@dataclass(frozen=True)
class Variant:
    """One render setting of the sweep.

    Attributes
    ----------
    id
        Stable identifier derived from the settings (``<shading>-<workflow>-<specular>-t<n>``,
        prefixed ``gl-`` for the OpenGL variant).
    renderer
        ``"heuristic"`` or ``"gl"``.
    settings
        Keyword arguments of the renderer: ``shading``, ``workflow``, ``specular`` (None: the
        scene's model) and ``tessellation`` (None: each object's own).
    label
        The effective values, for tables: ``specular`` and ``tessellation`` resolved.
    """

    id: str
    renderer: str
    settings: dict[str, Any]
    label: dict[str, Any] = field(default_factory=dict)


def quick_scene(scene: Scene, settings: ExperimentSettings) -> Scene:
    """Shrink ``scene`` for ``--quick``: width <= ``quick_width`` (aspect kept), spp <= ``quick_spp``.

    Never enlarges an image or raises a budget; the sweep's reference spp levels above the
    budget are dropped.
    """
    if not settings.quick:
        return scene
    w, h = scene.image.width, scene.image.height
    if w > settings.quick_width:
        h = max(1, round(h * settings.quick_width / w))
        w = settings.quick_width
    spp = min(scene.reference.spp or settings.quick_spp, settings.quick_spp)
    levels = tuple(s for s in scene.sweep.reference_spp if s < spp) or (max(1, spp // 4),)
    return replace(scene, image=ImageSpec(width=w, height=h),
                   reference=replace(scene.reference, spp=spp),
                   sweep=replace(scene.sweep, reference_spp=levels))


def scene_tessellation(scene: Scene) -> str:
    """The label of "each object's own tessellation": the common value, or ``obj`` if mixed."""
    values = {o.tessellation for o in scene.objects if o.shape != "mesh"}
    return str(values.pop()) if len(values) == 1 else "obj"


def variant_id(shading: str, workflow: str, specular: str, tessellation: str, renderer: str = "heuristic") -> str:
    """``gouraud-linear-blinn-t32``; ``gl-`` prefix for the OpenGL variant."""
    core = f"{shading}-{workflow}-{specular}-t{tessellation}"
    return core if renderer == "heuristic" else f"{renderer}-{core}"


def plan_variants(scene: Scene, axes: dict[str, tuple], *, include_gl: bool = False) -> list[Variant]:
    """The variants of ``scene``'s sweep: the product shading x tessellation x specular x workflow.

    Parameters
    ----------
    scene
        The (possibly quick-shrunk) scene.
    axes
        :func:`compare.scene.features.sweep_axes` of the scene: axis -> values; a missing or empty axis
        means the scene's own value only.
    include_gl
        Append one ``gl`` variant (Gouraud, linear: what real OpenGL draws by default).

    Returns
    -------
    list of Variant
        In a fixed order (the product's order), ids unique.
    """
    shading = tuple(axes.get("shading") or (DEFAULT_SHADING,))
    workflow = tuple(axes.get("workflow") or (DEFAULT_WORKFLOW,))
    specular = tuple(axes.get("specular") or (None,))
    tessellation = tuple(axes.get("tessellation") or (None,))
    own_spec = scene.light_model.specular
    own_tess = scene_tessellation(scene)
    out: list[Variant] = []
    seen: set[str] = set()
    for sh, tess, spec, wf in itertools.product(shading, tessellation, specular, workflow):
        spec_label = spec or own_spec
        tess_label = own_tess if tess is None else str(int(tess))
        vid = variant_id(sh, wf, spec_label, tess_label)
        if vid in seen:           # e.g. specular axis ("blinn",) equal to the scene's own
            continue
        seen.add(vid)
        out.append(Variant(id=vid, renderer="heuristic",
                           settings={"shading": sh, "workflow": wf, "specular": spec,
                                     "tessellation": None if tess is None else int(tess)},
                           label={"shading": sh, "workflow": wf, "specular": spec_label,
                                  "tessellation": tess_label}))
    if include_gl:
        sh = DEFAULT_SHADING if DEFAULT_SHADING in shading else shading[0]
        wf = DEFAULT_WORKFLOW if DEFAULT_WORKFLOW in workflow else workflow[0]
        out.append(Variant(id=variant_id(sh, wf, own_spec, own_tess, renderer="gl"), renderer="gl",
                           settings={"shading": sh, "workflow": wf},
                           label={"shading": sh, "workflow": wf, "specular": own_spec,
                                  "tessellation": own_tess}))
    return out


def reference_levels(scene: Scene) -> tuple[int, ...]:
    """The spp levels of the reference's convergence curve: the sweep's, below the budget, sorted."""
    budget = scene.reference.spp
    levels = sorted({int(s) for s in scene.sweep.reference_spp if budget is None or s < budget})
    return tuple(levels)
