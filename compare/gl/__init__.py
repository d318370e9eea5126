"""The scene drawn through the system's OpenGL (PyOpenGL + OSMesa llvmpipe), into a float buffer.

``render_gl(scene, shading=..., workflow=...)`` -> :class:`compare.core.result.RenderResult` with
``renderer="gl"``. It is both the optional GL backend of the timing study and the oracle of the
heuristic renderer's tests (one implementation).
"""

from .render import MAX_LIGHTS, gl_available, render_gl

__all__ = ["MAX_LIGHTS", "gl_available", "render_gl"]
