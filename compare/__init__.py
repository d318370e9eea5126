"""Physically based reference comparator for heuristic (OpenGL fixed-function) shading.

The five verbs (docs/design.md §2)::

    scene = compare.load_scene("scenes/diffuse_sphere.toml")
    test = compare.render_heuristic(scene, shading="gouraud", workflow="linear")
    ref = compare.render_reference(scene)
    cmp = compare.compare_images(ref, test)
    cmp.as_dict()

Heavy dependencies (Mitsuba, matplotlib, OpenGL) are imported lazily by the verbs that need them.
"""

from __future__ import annotations

__version__ = "0.1.0"

from compare.core.lazy import lazy_exports

#: Public name -> the module that defines it (imported on first use, so ``import compare`` stays light).
_EXPORTS = {
    # the five verbs
    "load_scene": "compare.scene.load",
    "render_heuristic": "compare.heuristic",
    "render_reference": "compare.reference",
    "reference_ladder": "compare.reference",
    "compare_images": "compare.metrics",
    "write_report": "compare.report",
    "error_budget": "compare.analysis.budget",
    # the data they pass
    "Scene": "compare.scene.model",
    "RenderResult": "compare.core.result",
    "Comparison": "compare.metrics.comparison",
    "LadderStep": "compare.reference.ladder",
    # the errors (exit code 2 from the command line) and warnings
    "CompareError": "compare.core.errors",
    "SceneError": "compare.core.errors",
    "InputError": "compare.core.errors",
    "RenderError": "compare.core.errors",
    "CacheError": "compare.core.errors",
    "NumericalWarning": "compare.core.errors",
}

__all__ = [
    "CacheError",
    "CompareError",
    "Comparison",
    "InputError",
    "LadderStep",
    "NumericalWarning",
    "RenderError",
    "RenderResult",
    "Scene",
    "SceneError",
    "__version__",
    "compare_images",
    "error_budget",
    "load_scene",
    "reference_ladder",
    "render_heuristic",
    "render_reference",
    "write_report",
]


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())
