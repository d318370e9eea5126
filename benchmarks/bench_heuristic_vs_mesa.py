"""Time ``render_heuristic`` against Mesa llvmpipe drawing the same scene (issue 2, speed).

1024×1024, a lat-long sphere of 4,096 and of 262,144 triangles, two lights (a directional light
and an attenuated point light), Blinn specular, exp fog; Gouraud and Phong shading. Each case:
one warm-up call, then the median of ``--repeats`` (>= 5) calls.

Reported per case: median wall time (the target's statistic), median process CPU time (less
sensitive to other jobs on a shared machine), the ratio of the fastest runs, and the load average.

* heuristic: the whole ``render_heuristic`` call with the mesh given (geometry generation is not
  timed, as Mesa gets ready-made vertex arrays), including XYZ conversion.
* Mesa: one OSMesa context with all state set once (and the GLSL program compiled once for Phong);
  each timed call is ``glClear`` + the draw calls + ``glFinish`` (which also copies the float
  buffer out, osmesa.c ``flush_front``).

Usage: ``python benchmarks/bench_heuristic_vs_mesa.py [--size 1024] [--repeats 5] [--json out.json]``
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from pathlib import Path

os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")

import numpy as np

from compare.geometry import TriangleMesh
from compare.scene.model import Camera, Fog, ImageSpec, Light, LightModel, Material, Scene, SceneObject


def latlong_sphere(n_triangles: int, radius: float = 1.0) -> TriangleMesh:
    """Lat-long sphere with exactly ``n_triangles`` = 2·rings·segments (segments = 2·rings); the pole
    triangles are kept (zero area: rasterizers drop them), so the count is exact."""
    rings = int(round(np.sqrt(n_triangles / 4)))
    seg = 2 * rings
    if 2 * rings * seg != n_triangles:
        raise ValueError(f"{n_triangles} is not 4·k²")
    th = np.linspace(0, np.pi, rings + 1)
    ph = np.linspace(0, 2 * np.pi, seg + 1)
    T, Ph = np.meshgrid(th, ph, indexing="ij")
    n = np.stack([np.sin(T) * np.cos(Ph), np.cos(T), -np.sin(T) * np.sin(Ph)], -1).reshape(-1, 3)
    idx = np.arange((rings + 1) * (seg + 1)).reshape(rings + 1, seg + 1)
    a, b, c, d = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
    f = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
    return TriangleMesh(positions=n * radius, normals=n, faces=f.astype(np.int32), object_index=0)


def bench_scene(size: int = 1024) -> Scene:
    return Scene(
        name="bench", image=ImageSpec(size, size),
        camera=Camera(eye=(0.0, 0.0, 3.2), fov_y_deg=45.0, near=0.5, far=20.0),
        light_model=LightModel(ambient=(0.1, 0.1, 0.1)),
        lights=(Light(kind="directional", direction=(-0.5, -0.6, -1.0), diffuse=(0.7, 0.7, 0.7)),
                Light(kind="point", position=(2.0, 2.0, 3.0), diffuse=(0.8, 0.7, 0.6),
                      attenuation=(0.5, 0.1, 0.02))),
        materials=(Material(name="m", ambient=(0.3, 0.2, 0.2), diffuse=(0.7, 0.3, 0.2),
                            specular=(0.8, 0.8, 0.8), shininess=32.0),),
        objects=(SceneObject(shape="sphere", material="m"),),
        fog=Fog(mode="exp", color=(0.5, 0.5, 0.6), density=0.1))


def time_heuristic(scene, mesh, shading, repeats, backend="auto"):
    """Wall and process-CPU seconds of each timed call, and the warm-up (first) call's wall time."""
    from compare.heuristic import render_heuristic
    t = time.perf_counter()
    render_heuristic(scene, meshes=(mesh,), shading=shading, backend=backend)
    first = time.perf_counter() - t
    ts, cs = [], []
    for _ in range(repeats):
        t, c = time.perf_counter(), time.process_time()
        render_heuristic(scene, meshes=(mesh,), shading=shading, backend=backend)
        ts.append(time.perf_counter() - t)
        cs.append(time.process_time() - c)
    return ts, cs, first


def time_mesa(scene, mesh, shading, repeats):
    from OpenGL import GL, arrays, osmesa

    from compare.gl.render import _draw_meshes, _setup_lit
    from compare.heuristic.render import _has_specular, workflow_encoder
    from compare.heuristic.transform import look_at, perspective
    W, H = scene.image.width, scene.image.height
    cam = scene.camera
    view = look_at(cam.eye, cam.target, cam.up)
    proj = perspective(cam.fov_y_deg, W / H, cam.near, cam.far)
    ctx = osmesa.OSMesaCreateContextExt(osmesa.OSMESA_RGBA, 24, 0, 0, None)
    buf = arrays.GLfloatArray.zeros((H, W, 4))
    assert osmesa.OSMesaMakeCurrent(ctx, buf, GL.GL_FLOAT, W, H)
    try:
        vbo = [(np.ascontiguousarray(mesh.positions, dtype=np.float32),
                np.ascontiguousarray(mesh.normals, dtype=np.float32),
                np.ascontiguousarray(mesh.faces, dtype=np.uint32), 0)]
        set_material = _setup_lit(GL, scene, view, proj, workflow_encoder("linear"), shading=shading,
                                  specular="blinn", clamp=True, use_glsl=shading == "phong",
                                  has_spec=_has_specular(scene))

        def draw():
            GL.glClear(GL.GL_COLOR_BUFFER_BIT | GL.GL_DEPTH_BUFFER_BIT)
            _draw_meshes(GL, vbo, set_material)
            GL.glFinish()
        draw()
        ts, cs = [], []
        for _ in range(repeats):
            t, c = time.perf_counter(), time.process_time()
            draw()
            ts.append(time.perf_counter() - t)
            cs.append(time.process_time() - c)
        return ts, cs
    finally:
        osmesa.OSMesaDestroyContext(ctx)


def peak_memory_mb(size: int, triangles: int, shading: str, backend: str = "auto") -> float:
    """Peak resident memory (MiB) of a fresh process that renders the benchmark scene once.

    A subprocess, because Dr.Jit's allocations are invisible to tracemalloc and the process peak
    (``ru_maxrss``) must not include earlier cases; the baseline of the imports is subtracted."""
    import subprocess
    import sys
    code = f"""
import resource, sys
sys.path.insert(0, {str(Path(__file__).parent)!r})
from bench_heuristic_vs_mesa import bench_scene, latlong_sphere
from compare.heuristic import render_heuristic
import drjit, drjit.llvm
scene, mesh = bench_scene({size}), latlong_sphere({triangles})
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
render_heuristic(scene, meshes=(mesh,), shading={shading!r}, backend={backend!r})
print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, base)
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    peak, base = (int(v) for v in out.split()[-2:])
    return peak / 1024, base / 1024


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=1024)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--triangles", type=int, nargs="+", default=[4096, 262144])
    ap.add_argument("--shading", nargs="+", default=["gouraud", "phong"])
    ap.add_argument("--memory-size", type=int, default=2048, help="image size for the peak-memory check")
    ap.add_argument("--json", default=None)
    ap.add_argument("--backend", default="auto", choices=("auto", "numpy", "drjit"))
    args = ap.parse_args(argv)
    if args.repeats < 5:
        ap.error("--repeats must be >= 5")
    scene = bench_scene(args.size)
    rows = []
    for n in args.triangles:
        mesh = latlong_sphere(n)
        for shading in args.shading:
            th, ch, first = time_heuristic(scene, mesh, shading, args.repeats, args.backend)
            tm, cm = time_mesa(scene, mesh, shading, args.repeats)
            med = lambda v: 1e3 * statistics.median(v)
            row = dict(triangles=n, shading=shading, size=args.size, backend=args.backend,
                       heuristic_ms=med(th), mesa_ms=med(tm), heuristic_cpu_ms=med(ch), mesa_cpu_ms=med(cm),
                       heuristic_first_call_ms=1e3 * first,
                       heuristic_range_ms=[1e3 * min(th), 1e3 * max(th)], mesa_range_ms=[1e3 * min(tm), 1e3 * max(tm)],
                       load_average=os.getloadavg()[0])
            row["ratio"] = row["heuristic_ms"] / row["mesa_ms"]
            row["cpu_ratio"] = row["heuristic_cpu_ms"] / row["mesa_cpu_ms"]
            row["min_ratio"] = min(th) / min(tm)
            rows.append(row)
            print(f"{n:7d} tris {shading:8s} heuristic {row['heuristic_ms']:7.1f} ms (cpu {row['heuristic_cpu_ms']:6.1f}, "
                  f"first {row['heuristic_first_call_ms']:6.0f})  Mesa {row['mesa_ms']:6.1f} ms (cpu {row['mesa_cpu_ms']:6.1f})"
                  f"  ratio {row['ratio']:4.2f} (cpu {row['cpu_ratio']:4.2f}, min {row['min_ratio']:4.2f})"
                  f"  load {row['load_average']:.1f}", flush=True)
    mem = None
    if args.memory_size:
        mem = {}
        for backend in ("drjit", "numpy"):
            peak, base = peak_memory_mb(args.memory_size, max(args.triangles), "phong", backend)
            mem[backend] = dict(peak_rss_mib=peak, after_imports_mib=base)
            print(f"peak RSS, {args.memory_size}² phong, {max(args.triangles)} tris, {backend}: {peak:.0f} MiB "
                  f"(after imports {base:.0f} MiB)")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(dict(rows=rows, memory=mem), f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
