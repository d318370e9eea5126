"""How the heuristic renderer's time scales with pixels and with triangles.

Two sweeps of one scene (scenes/diffuse_sphere.toml with a specular highlight added so that
every lighting term runs), each point timed with :func:`compare.core.timing.time_call` (warm-up, then
``--repeats`` rounds; median and IQR):

-   pixels: image side 32 ... 1024 at fixed tessellation 32 (the sphere covers the same fraction);
-   triangles: tessellation 8 ... 512 (about t² triangles for a sphere) at a fixed 64 x 64.

The exponent is the least-squares slope of log(median time) against log(pixels) or
log(triangles) over the upper half of each sweep, where fixed per-call costs no longer dominate
(the full-range slope is printed too). Run::

    .venv/bin/python benchmarks/bench_scaling.py [--quick] [--shading gouraud] [--json out.json]
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def _scene():
    from compare.scene.load import load_scene

    s = load_scene(ROOT / "scenes" / "diffuse_sphere.toml")
    mats = tuple(replace(m, specular=(0.5, 0.5, 0.5), shininess=32.0) for m in s.materials)
    lights = tuple(replace(li, specular=(1.0, 1.0, 1.0)) for li in s.lights)
    return replace(s, materials=mats, lights=lights)


def slope(x: list[float], y: list[float]) -> float:
    """Least-squares slope of log(y) on log(x) (the scaling exponent)."""
    return float(np.polyfit(np.log(x), np.log(y), 1)[0])


def local(rows: list[dict], key: str) -> list[float]:
    """Slopes between consecutive points: where the fixed cost stops dominating."""
    return [slope([a[key], b[key]], [a["median_s"], b["median_s"]]) for a, b in itertools.pairwise(rows)]


def run(quick: bool, shading: str, repeats: int) -> dict:
    from compare.core.timing import time_call
    from compare.heuristic import render_heuristic
    from compare.scene.model import ImageSpec

    base = _scene()
    sides = (32, 64, 128) if quick else (32, 64, 128, 256, 512, 1024)
    tess = (8, 16, 32) if quick else (8, 16, 32, 64, 128, 256, 512)
    pix, tri = [], []
    for n in sides:
        sc = replace(base, image=ImageSpec(width=n, height=n))
        t = time_call(lambda sc=sc: render_heuristic(sc, shading=shading, tessellation=32), warmup=1,
                      repeats=repeats)
        pix.append({"side": n, "pixels": n * n, **t.as_dict()})
        print(f"pixels {n * n:7d}: median {t.median_s * 1e3:8.2f} ms  IQR {t.iqr_s * 1e3:6.2f} ms", file=sys.stderr)
    sc64 = replace(base, image=ImageSpec(width=64, height=64))
    for t_ in tess:
        from compare.scene.meshes import scene_meshes
        ntri = int(sum(len(m.faces) for m in scene_meshes(sc64, t_)))
        t = time_call(lambda t_=t_: render_heuristic(sc64, shading=shading, tessellation=t_), warmup=1,
                      repeats=repeats)
        tri.append({"tessellation": t_, "triangles": ntri, **t.as_dict()})
        print(f"triangles {ntri:7d}: median {t.median_s * 1e3:8.2f} ms  IQR {t.iqr_s * 1e3:6.2f} ms", file=sys.stderr)
    half = lambda rows: rows[len(rows) // 2 - (1 if len(rows) % 2 == 0 else 0):]
    out = {
        "shading": shading, "repeats": repeats,
        "pixels": pix, "triangles": tri,
        "exponent_pixels": slope([r["pixels"] for r in half(pix)], [r["median_s"] for r in half(pix)]),
        "exponent_pixels_full": slope([r["pixels"] for r in pix], [r["median_s"] for r in pix]),
        "exponent_triangles": slope([r["triangles"] for r in half(tri)], [r["median_s"] for r in half(tri)]),
        "exponent_triangles_full": slope([r["triangles"] for r in tri], [r["median_s"] for r in tri]),
        "local_exponents_pixels": local(pix, "pixels"),
        "local_exponents_triangles": local(tri, "triangles"),
    }
    return out


def markdown(res: dict) -> str:
    lines = [f"Shading `{res['shading']}`, {res['repeats']} timed rounds after 1 warm-up per point.", "",
             "| pixels | median ms | IQR ms |", "|---:|---:|---:|"]
    lines += [f"| {r['pixels']} | {r['median_s'] * 1e3:.2f} | {r['iqr_s'] * 1e3:.2f} |" for r in res["pixels"]]
    lines += ["", "| triangles (tessellation) | median ms | IQR ms |", "|---:|---:|---:|"]
    lines += [f"| {r['triangles']} ({r['tessellation']}) | {r['median_s'] * 1e3:.2f} | {r['iqr_s'] * 1e3:.2f} |"
              for r in res["triangles"]]
    lines += ["", f"Exponent (upper half of each sweep): time ∝ pixels^{res['exponent_pixels']:.2f}, "
                  f"time ∝ triangles^{res['exponent_triangles']:.2f} "
                  f"(full range: {res['exponent_pixels_full']:.2f} and {res['exponent_triangles_full']:.2f}); "
                  "between consecutive points: pixels "
                  + ", ".join(f"{e:.2f}" for e in res["local_exponents_pixels"]) + "; triangles "
                  + ", ".join(f"{e:.2f}" for e in res["local_exponents_triangles"]) + "."]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="three points per sweep")
    ap.add_argument("--shading", default="gouraud", choices=("flat", "gouraud", "phong"))
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--json", type=Path, help="write the results here")
    args = ap.parse_args(argv)
    res = run(args.quick, args.shading, args.repeats)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(res, indent=1) + "\n")
    print(markdown(res))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
