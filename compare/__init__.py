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

_EXPORTS = {
    "load_scene": "compare.scene.load",
    "render_heuristic": "compare.heuristic",
    "render_reference": "compare.reference",
    "reference_ladder": "compare.reference",
    "compare_images": "compare.metrics",
    "write_report": "compare.report",
}

__all__ = ["__version__", "compare_images", "load_scene", "reference_ladder", "render_heuristic",
           "render_reference", "write_report"]


def __getattr__(name: str):
    if name in _EXPORTS:
        import importlib
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'compare' has no attribute {name!r}")
