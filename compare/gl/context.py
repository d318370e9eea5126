"""Off-screen OpenGL contexts with a float colour buffer: OSMesa (default) or EGL.

PyOpenGL binds one window-system platform per process, chosen by ``PYOPENGL_PLATFORM`` before
``OpenGL`` is first imported: ``osmesa`` (Mesa's off-screen llvmpipe, the default set here) or
``egl`` (a pbuffer context with an RGBA32F framebuffer object; on a machine with a GPU and its
EGL driver that is the GPU, without one Mesa's EGL gives llvmpipe again, e.g. with
``EGL_PLATFORM=surfaceless``). Each context is created and destroyed by its ``with`` block: no GL
state outlives a render.
"""

from __future__ import annotations

import ctypes
import os

import numpy as np

from compare.core.errors import RenderError


def platform() -> str:
    """The PyOpenGL platform of this process ("osmesa" unless PYOPENGL_PLATFORM says otherwise)."""
    return os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")


def gl_modules():
    """(GL module, platform name), importing PyOpenGL for this process's platform."""
    plat = platform()
    try:
        from OpenGL import GL
    except Exception as exc:  # pragma: no cover - depends on the machine
        raise RenderError(f"PyOpenGL ({plat}) is not available ({exc}); install Debian libosmesa6 "
                          "(osmesa) or libegl1 (egl)") from exc
    return GL, plat


class FloatContext:
    """``with FloatContext(W, H) as ctx``: a current GL context drawing into a W×H float RGBA
    buffer with a 24-bit depth buffer; ``ctx.read()`` -> (H, W, 4) float32, row 0 at the top."""

    def __init__(self, width: int, height: int):
        self.W, self.H = int(width), int(height)
        self.GL, self.platform = gl_modules()
        if self.platform not in ("osmesa", "egl"):
            raise RenderError(f"PYOPENGL_PLATFORM={self.platform!r}: compare.gl supports osmesa and egl")

    # -- OSMesa: the user buffer is the framebuffer (filled on glFinish) ------------------------
    def _open_osmesa(self):
        from OpenGL import arrays, osmesa
        self._ctx = osmesa.OSMesaCreateContextExt(osmesa.OSMESA_RGBA, 24, 0, 0, None)
        if not self._ctx:
            raise RenderError("OSMesaCreateContextExt failed")
        self._buf = arrays.GLfloatArray.zeros((self.H, self.W, 4))
        if not osmesa.OSMesaMakeCurrent(self._ctx, self._buf, self.GL.GL_FLOAT, self.W, self.H):
            osmesa.OSMesaDestroyContext(self._ctx)
            raise RenderError("OSMesaMakeCurrent failed")

    def _close_osmesa(self):
        from OpenGL import osmesa
        osmesa.OSMesaDestroyContext(self._ctx)

    # -- EGL: pbuffer context, drawing into an RGBA32F FBO -----------------------------------
    def _open_egl(self):
        from OpenGL import EGL
        GL = self.GL
        dpy = EGL.eglGetDisplay(EGL.EGL_DEFAULT_DISPLAY)
        major, minor = EGL.EGLint(), EGL.EGLint()
        if not dpy or not EGL.eglInitialize(dpy, ctypes.pointer(major), ctypes.pointer(minor)):
            raise RenderError("eglInitialize failed (no EGL display; without a GPU try EGL_PLATFORM=surfaceless)")
        attribs = (EGL.EGLint * 13)(EGL.EGL_SURFACE_TYPE, EGL.EGL_PBUFFER_BIT, EGL.EGL_RENDERABLE_TYPE,
                                    EGL.EGL_OPENGL_BIT, EGL.EGL_RED_SIZE, 8, EGL.EGL_GREEN_SIZE, 8,
                                    EGL.EGL_BLUE_SIZE, 8, EGL.EGL_DEPTH_SIZE, 24, EGL.EGL_NONE)
        cfg, n = EGL.EGLConfig(), EGL.EGLint()
        if not EGL.eglChooseConfig(dpy, attribs, ctypes.pointer(cfg), 1, ctypes.pointer(n)) or n.value < 1:
            EGL.eglTerminate(dpy)
            raise RenderError("eglChooseConfig found no pbuffer OpenGL config")
        surf = EGL.eglCreatePbufferSurface(dpy, cfg, (EGL.EGLint * 5)(EGL.EGL_WIDTH, self.W, EGL.EGL_HEIGHT,
                                                                       self.H, EGL.EGL_NONE))
        EGL.eglBindAPI(EGL.EGL_OPENGL_API)
        ctx = EGL.eglCreateContext(dpy, cfg, EGL.EGL_NO_CONTEXT, None)   # compatibility profile
        if not ctx or not EGL.eglMakeCurrent(dpy, surf, surf, ctx):
            EGL.eglTerminate(dpy)
            raise RenderError("eglCreateContext/eglMakeCurrent failed")
        self._egl = (dpy, surf, ctx)
        self._fbo = GL.glGenFramebuffers(1)
        GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, self._fbo)
        self._tex = GL.glGenTextures(1)
        GL.glBindTexture(GL.GL_TEXTURE_2D, self._tex)
        GL.glTexImage2D(GL.GL_TEXTURE_2D, 0, GL.GL_RGBA32F, self.W, self.H, 0, GL.GL_RGBA, GL.GL_FLOAT, None)
        GL.glFramebufferTexture2D(GL.GL_FRAMEBUFFER, GL.GL_COLOR_ATTACHMENT0, GL.GL_TEXTURE_2D, self._tex, 0)
        self._rb = GL.glGenRenderbuffers(1)
        GL.glBindRenderbuffer(GL.GL_RENDERBUFFER, self._rb)
        GL.glRenderbufferStorage(GL.GL_RENDERBUFFER, GL.GL_DEPTH_COMPONENT24, self.W, self.H)
        GL.glFramebufferRenderbuffer(GL.GL_FRAMEBUFFER, GL.GL_DEPTH_ATTACHMENT, GL.GL_RENDERBUFFER, self._rb)
        if GL.glCheckFramebufferStatus(GL.GL_FRAMEBUFFER) != GL.GL_FRAMEBUFFER_COMPLETE:
            self._close_egl()
            raise RenderError("RGBA32F framebuffer object incomplete")

    def _close_egl(self):
        from OpenGL import EGL
        dpy, surf, ctx = self._egl
        EGL.eglMakeCurrent(dpy, EGL.EGL_NO_SURFACE, EGL.EGL_NO_SURFACE, EGL.EGL_NO_CONTEXT)
        EGL.eglDestroySurface(dpy, surf)
        EGL.eglDestroyContext(dpy, ctx)
        EGL.eglTerminate(dpy)

    def __enter__(self):
        (self._open_osmesa if self.platform == "osmesa" else self._open_egl)()
        return self

    def __exit__(self, *exc):
        (self._close_osmesa if self.platform == "osmesa" else self._close_egl)()
        return False

    def read(self) -> np.ndarray:
        """(H, W, 4) float32 of the finished frame, row 0 at the top (GL's row 0 is the bottom)."""
        GL = self.GL
        GL.glFinish()
        if self.platform == "osmesa":
            img = np.array(self._buf, copy=True)
        else:
            img = np.asarray(GL.glReadPixels(0, 0, self.W, self.H, GL.GL_RGBA, GL.GL_FLOAT),
                             dtype=np.float32).reshape(self.H, self.W, 4)
        return np.ascontiguousarray(img[::-1])
