"""The heuristic renderer: OpenGL 2.1 fixed-function lighting, shading and fog in numpy.

``render_heuristic(scene, shading=..., workflow=...)`` -> :class:`compare.core.result.RenderResult`.
See docs/heuristic.md for what is computed and where Mesa departs from the specification.
"""

from .render import render_heuristic

__all__ = ["render_heuristic"]
