"""Speed side by side, in one interleaved run: the heuristic renderer against Mesa llvmpipe, and
the full comparison against colour-science and the FLIP package.

Part 1, renderers. 1024² (``--size``), the lat-long sphere of :mod:`bench_heuristic_vs_mesa`
(two lights, Blinn specular, exp fog) written to a binary PLY file and read through
``load_scene``, rendered with no mesh given (the geometry cache serves it, as in the experiment
runner). A grid of triangle counts × screen coverage × shading; the coverage is set by the camera
distance (the near plane always in front of the sphere, so nothing is clipped):

* ``small``: eye at 10 (about 5 % of the frame covered),
* ``partial``: eye at 3.2 (about half),
* ``full``: eye at 1.5 (every pixel covered).

Each case: two warm-up calls of each renderer, then ``--repeats`` rounds, each timing one
``render_heuristic`` call, one with ``xyz=False`` (the frame a GL draw gives: framebuffer and ids,
no XYZ image) and then one Mesa ``glClear`` + draw + ``glFinish`` (the float buffer copied out by
OSMesa), so all see the same load. Reported: the median of each side, the ratio
of the medians, the median of the per-round ratios, and where the heuristic's call goes (the
median over the rounds of each step in ``extras``: ``vertex_s`` the numpy vertex stage and
clipping, ``lighting_s`` per-vertex lighting, ``raster_s`` visibility, ``shade_s`` the
full-frame pixel kernel with the outputs; "rest" is the call less those: argument checks, the
geometry-cache look-up, result packaging).

Part 2, comparison. A render-like pair (:func:`bench_metrics.make_pair`) at each ``--sizes``
(W×H), timed in interleaved rounds: colour-science's ``XYZ_to_Lab`` of both images and
``delta_E(..., "CIE 2000")`` (the yardstick), ``compare_images`` without FLIP (Lab, ΔE00 with its
split, masks, pooled statistics with intervals, banding), ``compare_images`` with neither banding
nor FLIP, and the ``flip-evaluator`` package on the same pair (LDR).

The load average is printed before and after each part: the machine may be shared, so ratios
within one run are what to compare.

Usage: ``python benchmarks/bench_speed.py [--quick] [--json out.json]``
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")
# this checkout's package first (an installed one may be another checkout's), then the helpers here
sys.path[:0] = [str(Path(__file__).resolve().parent.parent), str(Path(__file__).resolve().parent)]

import numpy as np
from bench_heuristic_vs_mesa import MesaDraw, latlong_sphere, ply_scene_file

#: camera distance (sphere of radius 1, fov_y 45°) and near plane for each coverage
COVERAGES = {"small": (10.0, 0.5), "partial": (3.2, 0.5), "full": (1.5, 0.3)}
#: the heuristic's steps reported per case (``extras`` keys), in pipeline order
STEPS = ("vertex_s", "lighting_s", "raster_s", "shade_s", "rest_s", "prepare_s")
#: a load average above this (on 2 cores) means the machine was not quiet
QUIET_LOAD = 1.5


def _load() -> str:
    return " ".join(f"{v:.2f}" for v in os.getloadavg())


def _ply_scene(directory: Path, n: int, size: int, coverage: str):
    """The benchmark scene with the ``n``-triangle sphere from a binary PLY at ``coverage``."""
    from compare.scene.load import load_scene
    eye, near = COVERAGES[coverage]
    sub = directory / f"{n}_{coverage}"
    sub.mkdir()
    path = ply_scene_file(sub, latlong_sphere(n), False, size)
    text = path.read_text().replace("eye = [0, 0, 3.2]", f"eye = [0, 0, {eye}]")
    path.write_text(text.replace("near = 0.5", f"near = {near}"))
    return load_scene(path)


def _rounds(fns: dict, repeats: int, warmup: int = 2) -> dict:
    """Interleaved rounds: every function once per round, ``warmup`` rounds untimed.
    name -> list of seconds."""
    for _ in range(warmup):
        for fn in fns.values():
            fn()
    out = {k: [] for k in fns}
    for _ in range(repeats):
        for k, fn in fns.items():
            t = time.perf_counter()
            fn()
            out[k].append(time.perf_counter() - t)
    return out


def renderer_case(scene, shading: str, repeats: int) -> dict:
    """One grid cell: ``render_heuristic`` (geometry from the cache) vs one Mesa frame."""
    from compare.heuristic import render_heuristic
    from compare.scene.meshes import object_mesh
    last, steps = {}, []

    def ours():
        last["r"] = render_heuristic(scene, shading=shading)
        steps.append({k: v for k, v in last["r"].extras.items() if k.endswith("_s")})

    def frame_only():           # what a GL draw gives: framebuffer and ids, no XYZ image
        render_heuristic(scene, shading=shading, xyz=False)

    mesa = MesaDraw(scene, object_mesh(scene, 0), shading)
    try:
        t = _rounds({"heuristic": ours, "frame_only": frame_only, "mesa": mesa.draw}, repeats)
    finally:
        mesa.close()
    r = last["r"]
    h, m, f = (statistics.median(t[k]) for k in ("heuristic", "mesa", "frame_only"))
    timed = steps[-len(t["heuristic"]):]                  # the rounds, not the warm-up calls
    step_ms = {k: 1e3 * statistics.median(s[k] for s in timed) for k in timed[0]}
    inside = sum(step_ms.get(k, 0.0) for k in ("vertex_s", "lighting_s", "raster_s", "shade_s"))
    step_ms["rest_s"] = 1e3 * h - inside - step_ms.get("prepare_s", 0.0)
    return {"heuristic_ms": 1e3 * h, "mesa_ms": 1e3 * m, "ratio": h / m,
            "paired_ratio": statistics.median(a / b for a, b in zip(t["heuristic"], t["mesa"])),
            "frame_only_ms": 1e3 * f, "frame_only_ratio": f / m,
            "frame_only_paired_ratio": statistics.median(a / b for a, b in zip(t["frame_only"], t["mesa"])),
            "coverage_fraction": float((r.object_id >= 0).mean()),
            "steps_ms": step_ms, "load": os.getloadavg()[0]}


def renderer_grid(args) -> list[dict]:
    rows = []
    print(f"renderers, load average before: {_load()}", flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.triangles:
            for cov in args.coverage:
                scene = _ply_scene(Path(tmp), n, args.size, cov)
                for shading in args.shading:
                    row = renderer_case(scene, shading, args.repeats)
                    row.update(triangles=n, coverage=cov, shading=shading)
                    rows.append(row)
                    st = row["steps_ms"]
                    print(f"{n:>7,} tris {cov:7s} ({row['coverage_fraction']:4.0%}) {shading:7s} "
                          f"heuristic {row['heuristic_ms']:6.1f} ms  Mesa {row['mesa_ms']:6.1f} ms  "
                          f"ratio {row['ratio']:.2f} (per round {row['paired_ratio']:.2f}), without XYZ "
                          f"{row['frame_only_ms']:.1f} ms ratio {row['frame_only_ratio']:.2f}  steps ms: "
                          + " ".join(f"{k[:-2]} {st.get(k, 0.0):.1f}" for k in STEPS)
                          + f"  load {row['load']:.1f}", flush=True)
    print(f"renderers, load average after: {_load()}", flush=True)
    return rows


def comparison_case(width: int, height: int, repeats: int, with_flip: bool) -> dict:
    """compare_images vs colour-science (and FLIP) on one render-like pair, interleaved."""
    import colour
    from bench_metrics import make_pair

    from compare.core.colour import D65_XYZ
    from compare.metrics import compare_images
    ref, test, ids = make_pair(max(width, height))
    ref, test, ids = ref[:height, :width], test[:height, :width], ids[:height, :width]
    white = colour.XYZ_to_xy(D65_XYZ)

    def colour_science():
        colour.delta_E(colour.XYZ_to_Lab(ref, white), colour.XYZ_to_Lab(test, white), method="CIE 2000")

    kw = {"reference_object_id": ids, "test_object_id": ids, "noise_floor": 0.3, "flip": False}
    fns = {"colour": colour_science,
           "compare_images": lambda: compare_images(ref, test, **kw),
           "compare_images_no_banding": lambda: compare_images(ref, test, banding=False, **kw)}
    if with_flip:
        import flip_evaluator

        from compare.core.colour import xyz_to_linear_srgb
        rgb = [np.ascontiguousarray(np.clip(xyz_to_linear_srgb(x.astype(np.float64)), 0, 1), dtype=np.float32)
               for x in (ref, test)]
        # as compare.metrics.flip calls it: linear inputs, no colour map, the mean computed
        fns["flip_package"] = lambda: flip_evaluator.evaluate(*rgb, "LDR", inputsRGB=False, applyMagma=False,
                                                              computeMeanError=True)
        fns["compare_images_with_flip"] = lambda: compare_images(ref, test, **{**kw, "flip": True})
    t = _rounds(fns, repeats, warmup=1)
    med = {k: statistics.median(v) for k, v in t.items()}
    return {"size": f"{width}x{height}", "median_s": med,
            "vs_colour": {k: v / med["colour"] for k, v in med.items()},
            "paired_vs_colour": {k: statistics.median(a / b for a, b in zip(v, t["colour"]))
                                 for k, v in t.items()},
            "load": os.getloadavg()[0]}


def comparison_sizes(args) -> list[dict]:
    rows = []
    print(f"comparison, load average before: {_load()}", flush=True)
    for s in args.sizes:
        w, h = (int(v) for v in s.split("x"))
        row = comparison_case(w, h, args.comparison_repeats, not args.no_flip)
        rows.append(row)
        cells = "  ".join(f"{k} {1e3 * v:.0f} ms ({row['vs_colour'][k]:.2f}x)" for k, v in row["median_s"].items())
        print(f"{row['size']:>9s}  {cells}  load {row['load']:.1f}", flush=True)
    print(f"comparison, load average after: {_load()}", flush=True)
    return rows


def markdown(out: dict) -> str:
    """The run's tables in Markdown (renderers with the heuristic's steps; comparison vs colour-science)."""
    lines = []
    if out.get("renderers"):
        lines += ["| triangles | coverage | shading | heuristic ms | Mesa ms | ratio (per round) | "
                  "without XYZ ms | ratio (per round) | " + " | ".join(k[:-2] for k in STEPS) + " | load |",
                  "|---" * (9 + len(STEPS)) + "|"]
        for r in out["renderers"]:
            st = r["steps_ms"]
            lines.append(f"| {r['triangles']:,} | {r['coverage']} ({r['coverage_fraction']:.0%}) | {r['shading']} | "
                         f"{r['heuristic_ms']:.1f} | {r['mesa_ms']:.1f} | **{r['ratio']:.2f}** ({r['paired_ratio']:.2f}) | "
                         f"{r['frame_only_ms']:.1f} | **{r['frame_only_ratio']:.2f}** ({r['frame_only_paired_ratio']:.2f}) | "
                         + " | ".join(f"{st.get(k, 0.0):.1f}" for k in STEPS) + f" | {r['load']:.1f} |")
    if out.get("comparison"):
        keys = list(out["comparison"][0]["median_s"])
        lines += ["", "| size | " + " | ".join(f"{k} ms (× colour)" for k in keys) + " | load |",
                  "|---" * (len(keys) + 2) + "|"]
        for r in out["comparison"]:
            lines.append(f"| {r['size']} | " + " | ".join(
                f"{1e3 * r['median_s'][k]:.0f} ({r['vs_colour'][k]:.2f})" for k in keys) + f" | {r['load']:.1f} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true",
                    help="5 rounds, Gouraud and Phong at partial and full coverage, one image size")
    ap.add_argument("--size", type=int, default=1024)
    ap.add_argument("--repeats", type=int, default=9, help="interleaved rounds per renderer case")
    ap.add_argument("--comparison-repeats", type=int, default=5, help="interleaved rounds per image size")
    ap.add_argument("--triangles", type=int, nargs="+", default=[4096, 65536, 262144])
    ap.add_argument("--coverage", nargs="+", default=list(COVERAGES), choices=list(COVERAGES))
    ap.add_argument("--shading", nargs="+", default=["flat", "gouraud", "phong"])
    ap.add_argument("--sizes", nargs="+", default=["512x384", "1024x768", "2048x1536"])
    ap.add_argument("--no-flip", action="store_true", help="leave out the FLIP package and FLIP in compare_images")
    ap.add_argument("--only", choices=("renderers", "comparison"), default=None)
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    if args.quick:
        args.repeats = 5
        args.comparison_repeats = 3
        args.coverage = ["partial", "full"]
        args.triangles = [4096, 262144]
        args.shading = ["gouraud", "phong"]
        args.sizes = ["1024x768"]
    print(f"machine: {os.cpu_count()} cores, {os.uname().machine}; uptime: {os.popen('uptime').read().strip()}",
          flush=True)
    out = {}
    if args.only != "comparison":
        out["renderers"] = renderer_grid(args)
    if args.only != "renderers":
        out["comparison"] = comparison_sizes(args)
    print(f"uptime: {os.popen('uptime').read().strip()}")
    print()
    print(markdown(out))
    loads = [r["load"] for part in out.values() for r in part]
    if loads and max(loads) > QUIET_LOAD:
        print(f"\nNOT a quiet machine: load average up to {max(loads):.1f} (> {QUIET_LOAD}) during the run")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
