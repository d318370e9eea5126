"""The GL backend on EGL (pbuffer context + RGBA32F FBO) gives the same images as on OSMesa.

PyOpenGL binds one platform per process, so the EGL renders run in a subprocess with
``PYOPENGL_PLATFORM=egl``. Without a GPU, Mesa's EGL is llvmpipe again (``EGL_PLATFORM=surfaceless``),
which checks the EGL context and FBO read-back path here; on a machine with a GPU the same code
draws on it. Criterion: the oracle's (inner pixels within 1/255 of the heuristic renderer).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from heuristic_cases import CASES

from compare.heuristic import render_heuristic
from compare.scene.meshes import scene_meshes

pytestmark = pytest.mark.gl

NAMES = ["combined_gouraud", "phong_shading", "fog_radial"]

SCRIPT = r"""
import json, sys
import numpy as np
sys.path.insert(0, "tests")
from heuristic_cases import CASES
from compare.scene.meshes import scene_meshes
from compare.gl import render_gl
out = {}
for name in sys.argv[1:]:
    scene, kw = CASES[name]
    kw = {k: v for k, v in kw.items() if k != "dtype"}
    r = render_gl(scene, meshes=scene_meshes(scene), **kw)
    np.save(f"{sys.argv[0]}.{name}.fb.npy", r.framebuffer)
    np.save(f"{sys.argv[0]}.{name}.id.npy", r.object_id)
    out[name] = dict(platform=r.extras["platform"], renderer=r.extras["gl_renderer"], path=r.extras["path"])
print(json.dumps(out))
"""


def _silhouette(oid):
    p = np.pad(oid, 1, mode="edge")
    H, W = oid.shape
    return np.any([p[1 + dy:1 + dy + H, 1 + dx:1 + dx + W] != oid for dy in (-1, 0, 1) for dx in (-1, 0, 1)], axis=0)


def test_egl_backend_matches(tmp_path, repo_root, parts):
    env = dict(os.environ, PYOPENGL_PLATFORM="egl")
    env.setdefault("EGL_PLATFORM", "surfaceless")
    prefix = str(tmp_path / "egl")
    proc = subprocess.run([sys.executable, "-c", SCRIPT.replace("sys.argv[0]", repr(prefix))] + NAMES,
                          cwd=repo_root, env=env, capture_output=True, text=True, timeout=300, check=False)
    if proc.returncode != 0:
        err = proc.stderr.lower()
        if "eglinitialize failed" in err or "not available" in err or "eglchooseconfig" in err:
            parts.missing("gl", f"no EGL display here: {proc.stderr.strip().splitlines()[-1]}")
        raise AssertionError(proc.stderr[-2000:])
    info = json.loads(proc.stdout.strip().splitlines()[-1])
    for name in NAMES:
        assert info[name]["platform"] == "egl"
        scene, kw = CASES[name]
        h = render_heuristic(scene, meshes=scene_meshes(scene), **kw)
        fb = np.load(f"{prefix}.{name}.fb.npy")
        oid = np.load(f"{prefix}.{name}.id.npy")
        inner = (h.object_id >= 0) & (oid >= 0) & ~_silhouette(h.object_id) & ~_silhouette(oid)
        assert inner.mean() > 0.15
        assert np.abs(h.framebuffer - fb).max(axis=-1)[inner].max() <= 1 / 255, name
