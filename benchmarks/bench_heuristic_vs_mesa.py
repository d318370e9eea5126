"""Time ``render_heuristic`` against Mesa llvmpipe drawing the same scene.

1024×1024, a lat-long sphere of 4,096 and of 262,144 triangles, two lights (a directional light
and an attenuated point light), Blinn specular, exp fog; Gouraud and Phong shading; plus the
262,144-triangle sphere read from a binary PLY file through ``load_scene`` and rendered with no
mesh given (the geometry comes from the geometry cache, as in the experiment runner).

Each case: two warm-up calls of each renderer, then ``--repeats`` (>= 7) rounds, each timing one
heuristic call and then one Mesa draw, so both see the same machine load (the machine this runs
on may be shared). Reported per case: the median of each side, the ratio of the medians, the
median of the per-round ratios, the process CPU time of each, and the load average.

* heuristic: the whole ``render_heuristic`` call (vertex stage, clipping, visibility, shading,
  XYZ; for the PLY case also the geometry-cache look-up), its ``extras`` step times, and the
  first call.
* Mesa: one OSMesa context with all state set once (and the GLSL program compiled once for Phong);
  each timed call is ``glClear`` + the draw calls + ``glFinish`` (which also copies the float
  buffer out, osmesa.c ``flush_front``).

Also: the PLY loads through ``load_scene`` (ASCII and binary, a cold cache and a warm one) and the
peak RSS at 2048×2048 in a fresh process.

Usage: ``python benchmarks/bench_heuristic_vs_mesa.py [--size 1024] [--repeats 7] [--json out.json]``
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
import time
from pathlib import Path

os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")

import numpy as np

from compare.scene.meshes import TriangleMesh
from compare.scene.model import Camera, Fog, ImageSpec, Light, LightModel, Material, Scene, SceneObject


def latlong_sphere(n_triangles: int, radius: float = 1.0) -> TriangleMesh:
    """Lat-long sphere with exactly ``n_triangles`` = 2·rings·segments (segments = 2·rings); the pole
    triangles are kept (zero area: rasterizers drop them), so the count is exact."""
    rings = round(np.sqrt(n_triangles / 4))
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


class MesaDraw:
    """An OSMesa float context with the benchmark's state set once; ``draw()`` is one timed frame."""

    def __init__(self, scene, mesh, shading):
        from OpenGL import GL, arrays, osmesa

        from compare.gl.render import _draw_meshes, _setup_lit
        from compare.heuristic.render import workflow_encoder
        from compare.heuristic.transform import look_at, perspective
        from compare.scene.features import has_specular_term
        self.GL, self.osmesa, self._draw_meshes = GL, osmesa, _draw_meshes
        W, H = scene.image.width, scene.image.height
        cam = scene.camera
        view = look_at(cam.eye, cam.target, cam.up)
        proj = perspective(cam.fov_y_deg, W / H, cam.near, cam.far)
        self.ctx = osmesa.OSMesaCreateContextExt(osmesa.OSMESA_RGBA, 24, 0, 0, None)
        self.buf = arrays.GLfloatArray.zeros((H, W, 4))
        assert osmesa.OSMesaMakeCurrent(self.ctx, self.buf, GL.GL_FLOAT, W, H)
        self.vbo = [(np.ascontiguousarray(mesh.positions, dtype=np.float32),
                     np.ascontiguousarray(mesh.normals, dtype=np.float32),
                     np.ascontiguousarray(mesh.faces, dtype=np.uint32), 0)]
        self.set_material = _setup_lit(GL, scene, view, proj, workflow_encoder("linear"), shading=shading,
                                       specular="blinn", clamp=True, use_glsl=shading == "phong",
                                       has_spec=has_specular_term(scene))

    def draw(self):
        GL = self.GL
        GL.glClear(GL.GL_COLOR_BUFFER_BIT | GL.GL_DEPTH_BUFFER_BIT)
        self._draw_meshes(GL, self.vbo, self.set_material)
        GL.glFinish()

    def close(self):
        self.osmesa.OSMesaDestroyContext(self.ctx)


def _timed(fn):
    t, c = time.perf_counter(), time.process_time()
    out = fn()
    return time.perf_counter() - t, time.process_time() - c, out


def run_case(scene, mesh, shading, repeats, backend="auto", given_mesh=True):
    """Interleaved rounds of ``render_heuristic`` and Mesa on one scene; a dict of the timings.

    ``given_mesh``: pass ``mesh`` to the renderer (as Mesa gets ready vertex arrays), else let it
    build (first call) and then look up its meshes in the geometry cache."""
    from compare.heuristic import render_heuristic
    kw = {"meshes": (mesh,)} if given_mesh else {}
    ours = lambda: render_heuristic(scene, shading=shading, backend=backend, **kw)
    first, _, r = _timed(ours)
    _timed(ours)              # a second warm-up: the first timed call of a process still paid
    mesa = MesaDraw(scene, mesh, shading)                     # ~0.5 s (fresh allocations)
    try:
        mesa.draw()                                           # warm-up
        mesa.draw()
        th, ch, tm, cm, steps = [], [], [], [], []
        for _ in range(repeats):
            t, c, r = _timed(ours)
            th.append(t)
            ch.append(c)
            steps.append({k: v for k, v in r.extras.items() if k.endswith("_s")})
            t, c, _ = _timed(mesa.draw)
            tm.append(t)
            cm.append(c)
    finally:
        mesa.close()
    med = lambda v: 1e3 * statistics.median(v)
    row = {"shading": shading, "size": scene.image.width, "backend": r.extras.get("backend", backend),
           "heuristic_ms": med(th), "mesa_ms": med(tm), "heuristic_cpu_ms": med(ch), "mesa_cpu_ms": med(cm),
           "heuristic_first_call_ms": 1e3 * first,
           "heuristic_samples_ms": [1e3 * t for t in th], "mesa_samples_ms": [1e3 * t for t in tm],
           "heuristic_steps_ms": {k: med([s[k] for s in steps]) for k in steps[0]},
           "load_average": os.getloadavg()[0]}
    row["ratio"] = row["heuristic_ms"] / row["mesa_ms"]
    row["paired_ratio"] = statistics.median(a / b for a, b in zip(th, tm))
    row["cpu_ratio"] = row["heuristic_cpu_ms"] / row["mesa_cpu_ms"]
    return row


def write_ply(path: Path, mesh: TriangleMesh, text: bool) -> Path:
    """``mesh`` (positions, normals, triangles) as a PLY file (float32 vertices, int32 indices)."""
    from plyfile import PlyData, PlyElement
    v = np.empty(len(mesh.positions), dtype=[(c, "f4") for c in ("x", "y", "z", "nx", "ny", "nz")])
    for i, c in enumerate("xyz"):
        v[c] = mesh.positions[:, i]
        v["n" + c] = mesh.normals[:, i]
    f = np.empty(len(mesh.faces), dtype=[("vertex_indices", "i4", (3,))])
    f["vertex_indices"] = mesh.faces
    PlyData([PlyElement.describe(v, "vertex"), PlyElement.describe(f, "face")], text=text).write(str(path))
    return path


def ply_scene_file(directory: Path, mesh: TriangleMesh, text: bool, size: int) -> Path:
    """A scene file with the benchmark's camera, lights and material, and ``mesh`` as a PLY object."""
    name = "sphere_ascii.ply" if text else "sphere_binary.ply"
    write_ply(directory / name, mesh, text)
    toml = f"""name = "bench_ply"
[image]
width = {size}
height = {size}
[camera]
eye = [0, 0, 3.2]
target = [0, 0, 0]
fov_y_deg = 45
near = 0.5
far = 20
[light_model]
ambient = [0.1, 0.1, 0.1]
[[lights]]
kind = "directional"
direction = [-0.5, -0.6, -1.0]
diffuse = [0.7, 0.7, 0.7]
[[lights]]
kind = "point"
position = [2.0, 2.0, 3.0]
diffuse = [0.8, 0.7, 0.6]
attenuation = [0.5, 0.1, 0.02]
[[materials]]
name = "m"
ambient = [0.3, 0.2, 0.2]
diffuse = [0.7, 0.3, 0.2]
specular = [0.8, 0.8, 0.8]
shininess = 32
[[objects]]
shape = "mesh"
material = "m"
file = "{name}"
normals = "file"
[fog]
mode = "exp"
color = [0.5, 0.5, 0.6]
density = 0.1
"""
    path = directory / ("ascii.toml" if text else "binary.toml")
    path.write_text(toml)
    return path


def ply_load_times(directory: Path, mesh: TriangleMesh, size: int, repeats: int = 3) -> dict:
    """Seconds of ``load_scene`` on the PLY scene, ASCII and binary: cold (cache emptied, the file
    parsed; best of ``repeats``) and warm (the cache holds the file: a stat and a look-up)."""
    from compare.scene.geometry_cache import default_cache
    from compare.scene.load import load_scene
    out = {}
    for text in (True, False):
        path = ply_scene_file(directory, mesh, text, size)
        load = lambda path=path: load_scene(path)
        cold = []
        for _ in range(repeats):
            default_cache().clear()
            cold.append(_timed(load)[0])
        warm = min(_timed(load)[0] for _ in range(repeats))
        ply = directory / ("sphere_ascii.ply" if text else "sphere_binary.ply")
        out["ascii" if text else "binary"] = {"cold_s": min(cold), "warm_s": warm,
                                              "file_mib": ply.stat().st_size / 2**20}
    return out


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


def _table(rows) -> str:
    head = ("| case | heuristic ms (median / CPU) | Mesa ms (median / CPU) | ratio of medians | "
            "median of per-round ratios | ratio CPU |\n|---|---|---|---|---|---|")
    lines = [head]
    for r in rows:
        lines.append(f"| {r['case']} | {r['heuristic_ms']:.1f} / {r['heuristic_cpu_ms']:.1f} | "
                     f"{r['mesa_ms']:.1f} / {r['mesa_cpu_ms']:.1f} | **{r['ratio']:.2f}** | "
                     f"{r['paired_ratio']:.2f} | {r['cpu_ratio']:.2f} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=1024)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--triangles", type=int, nargs="+", default=[4096, 262144])
    ap.add_argument("--shading", nargs="+", default=["gouraud", "phong"])
    ap.add_argument("--no-ply", action="store_true", help="leave out the PLY-through-load_scene case")
    ap.add_argument("--memory-size", type=int, default=2048, help="image size for the peak-memory check (0: skip)")
    ap.add_argument("--json", default=None)
    ap.add_argument("--backend", default="auto", choices=("auto", "numpy", "drjit"))
    args = ap.parse_args(argv)
    if args.repeats < 7:
        ap.error("--repeats must be >= 7")
    print(f"uptime: {os.popen('uptime').read().strip()}", flush=True)
    scene = bench_scene(args.size)
    rows = []

    def report(row):
        rows.append(row)
        print(f"{row['case']:32s} heuristic {row['heuristic_ms']:7.1f} ms (cpu {row['heuristic_cpu_ms']:6.1f}, "
              f"first {row['heuristic_first_call_ms']:6.0f})  Mesa {row['mesa_ms']:6.1f} ms "
              f"(cpu {row['mesa_cpu_ms']:6.1f})  ratio {row['ratio']:4.2f} (per round {row['paired_ratio']:4.2f}, "
              f"cpu {row['cpu_ratio']:4.2f})  load {row['load_average']:.1f}", flush=True)

    for n in args.triangles:
        mesh = latlong_sphere(n)
        for shading in args.shading:
            row = run_case(scene, mesh, shading, args.repeats, args.backend)
            row.update(triangles=n, case=f"{n:,} tris, {shading.capitalize()}")
            report(row)
    ply = None
    if not args.no_ply:
        from compare.scene.load import load_scene
        from compare.scene.meshes import object_mesh
        n = max(args.triangles)
        with tempfile.TemporaryDirectory() as tmp:
            ply = ply_load_times(Path(tmp), latlong_sphere(n), args.size)
            ply_scene = load_scene(Path(tmp) / "binary.toml")
            mesh = object_mesh(ply_scene, 0)
            for shading in args.shading:
                row = run_case(ply_scene, mesh, shading, args.repeats, args.backend, given_mesh=False)
                row.update(triangles=n, case=f"{n:,} tris from PLY via load_scene, {shading.capitalize()}")
                report(row)
        for k, v in ply.items():
            print(f"load_scene of the {n:,}-triangle {k} PLY ({v['file_mib']:.1f} MiB): cold {v['cold_s']:.3f} s, "
                  f"cached {1e3 * v['warm_s']:.1f} ms")
    mem = None
    if args.memory_size:
        mem = {}
        for backend in ("drjit", "numpy"):
            peak, base = peak_memory_mb(args.memory_size, max(args.triangles), "phong", backend)
            mem[backend] = {"peak_rss_mib": peak, "after_imports_mib": base}
            print(f"peak RSS, {args.memory_size}² phong, {max(args.triangles)} tris, {backend}: {peak:.0f} MiB "
                  f"(after imports {base:.0f} MiB)")
    print()
    print(_table(rows))
    print(f"\nuptime: {os.popen('uptime').read().strip()}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"rows": rows, "ply_load": ply, "memory": mem}, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
