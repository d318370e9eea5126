"""Path-traced references at equal wall time: adaptive passes, plain passes, the previous estimator, stock Mitsuba.

A benchmark, not a test. For each path-traced scene, in one run, each given the same wall time T:

* **adaptive**: ``render_reference`` with adaptive passes on, as shipped (``ladder_path`` under
  ``ldsampler``; a 16-spp pilot, then only the tiles whose half-vs-half noise is above the
  target where that is predicted to pay, compare/reference/adaptive.py);
* **plain**: the same with adaptive passes off (every pass renders the whole frame);
* **before**: the reference before ``ladder_path`` (Mitsuba's ``path`` under ``multijitter`` in
  the same passes, adaptive);
* **stock**: Mitsuba's ``mi.load_file`` of the project's own XML export (``python -m compare
  export``: stock ``path``, ``multijitter``, the same scene) and ``mi.render`` of two
  independent halves: 16 spp each to measure the rate, then one call each of the spp that
  fills the rest of T (a user who knows the time: no passes, no stop rule).

Each reports the p95 (and mean) ΔE00 between its two halves over the covered pixels (the noise
floor; the estimate's own error is about half of it), its spp and wall time. "Time to 0.5" is
extrapolated from each render's p95 and its own wall time t with the Monte Carlo rate,
t·(p95/0.5)² (a render that reaches the target stops before T), and labelled so. The four are
timed warm (one short warm-up render of each first, which pays kernel compiles).

Usage: ``python benchmarks/bench_adaptive.py [--size 128] [--time 20]
[--scenes cornell_box,...] [--json out.json]``
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time
from pathlib import Path

import numpy as np
from common import sized_scene, write_rows

REPO = Path(__file__).resolve().parents[1]
DEFAULT_SCENES = ("cornell_box", "shininess_ladder", "emissive_neighbours", "ambient_occlusion")



def run_ours(scene, seconds, adaptive, estimator="ladder_path"):
    """``render_reference`` at ``seconds``; ``estimator="stock path"`` renders the headline as
    the previous round did (Mitsuba's ``path`` under ``multijitter`` in the same passes)."""
    from compare.reference import render as engine
    from compare.reference import steps
    keep = steps._ladder_path_plan
    keep_adaptive = engine.ADAPTIVE_SAMPLING
    engine.ADAPTIVE_SAMPLING = adaptive
    if estimator == "stock path":
        steps._ladder_path_plan = lambda scene, base: base
    try:
        engine.render_reference(scene, cache=False, max_time_s=2.0)            # warm-up
        r = engine.render_reference(scene, cache=False, max_time_s=seconds, noise_target_p95=0.5)
    finally:
        engine.ADAPTIVE_SAMPLING = keep_adaptive
        steps._ladder_path_plan = keep
    m = np.asarray(r.extras["spp_map"])
    return {"p95": r.noise_floor.p95, "mean": r.noise_floor.mean, "spp": int(r.spp),
            "spp_min": int(m.min()), "spp_max": int(m.max()), "wall_s": r.wall_s,
            "stop_reason": r.extras["stop_reason"], "mask": r.object_id >= 0,
            "integrator": r.integrator, "sampler": r.settings.get("sampler")}


def run_stock(scene, seconds, mask):
    """``mi.render`` of the XML export: two halves that fill ``seconds``."""
    import drjit as dr
    import mitsuba as mi

    from compare.reference.export import export_mitsuba_xml
    from compare.reference.passes import noise_floor
    with tempfile.TemporaryDirectory() as tmp:
        ms = mi.load_file(str(export_mitsuba_xml(scene, tmp, spp=16)))

    def render(n, seed):
        out = np.array(mi.render(ms, spp=n, seed=seed), dtype=np.float32)
        dr.sync_thread()
        return out[..., :3]

    render(16, 99999)                                                   # warm-up
    # A user who knows the time: a 16-spp pass of each half measures the rate, then one call
    # per half of the spp that fills the rest (less 1 s for the new count's kernel compile).
    t0 = time.perf_counter()
    a, b = render(16, 1), render(16, 2)
    rate = (time.perf_counter() - t0) / 16
    n = int((seconds - (time.perf_counter() - t0) - 1.0) / rate) // 16 * 16
    spp = 16
    if n >= 16:
        a = (16 * a + n * render(n, 3)) / (16 + n)
        b = (16 * b + n * render(n, 4)) / (16 + n)
        spp += n
    nf, _ = noise_floor(a, b, mask)
    return {"p95": nf.p95, "mean": nf.mean, "spp": 2 * spp, "wall_s": time.perf_counter() - t0}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--size", type=int, default=128, help="image width in pixels (height keeps the aspect)")
    ap.add_argument("--time", type=float, default=20.0, help="wall seconds each render gets")
    ap.add_argument("--scenes", default=",".join(DEFAULT_SCENES))
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    from compare.scene.load import load_scene
    rows = []
    print(f"load average at start: {os.getloadavg()}; {platform.processor() or platform.machine()}")
    print("\n| scene | size | T s | adaptive p95 (mean) | plain p95 (mean) | before p95 (mean) "
          "| stock path p95 (mean) | adaptive spp (min–max) | plain spp | before spp | stock spp "
          "| stock / plain p95 | time to 0.5, extrapolated: adaptive / plain / before / stock s |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for name in args.scenes.split(","):
        sc = sized_scene(load_scene(REPO / "scenes" / f"{name}.toml"), args.size)
        ad = run_ours(sc, args.time, True)
        pl = run_ours(sc, args.time, False)
        bf = run_ours(sc, args.time, True, estimator="stock path")
        st = run_stock(sc, args.time, ad.pop("mask"))
        pl.pop("mask")
        bf.pop("mask")
        row = {"scene": name, "size": [sc.image.width, sc.image.height], "time_s": args.time,
               "adaptive": ad, "plain": pl, "before": bf, "stock": st}
        rows.append(row)
        ext = [r["wall_s"] * (r["p95"] / 0.5) ** 2 for r in (ad, pl, bf, st)]      # each from its own time
        print(f"| {name} | {sc.image.width}×{sc.image.height} | {args.time:g} | {ad['p95']:.2f} "
              f"({ad['mean']:.2f}) | {pl['p95']:.2f} ({pl['mean']:.2f}) | {bf['p95']:.2f} "
              f"({bf['mean']:.2f}) | {st['p95']:.2f} ({st['mean']:.2f}) | {ad['spp']} "
              f"({ad['spp_min']}–{ad['spp_max']}) | {pl['spp']} | {bf['spp']} | {st['spp']} | "
              f"{st['p95'] / pl['p95']:.2f} | {ext[0]:.0f} / {ext[1]:.0f} / {ext[2]:.0f} / {ext[3]:.0f} |",
              flush=True)
        print(f"  wall s: adaptive {ad['wall_s']:.1f}, plain {pl['wall_s']:.1f}, before {bf['wall_s']:.1f}, "
              f"stock {st['wall_s']:.1f}; stop: plain {pl['stop_reason']!r}", flush=True)
    print(f"\nload average at end: {os.getloadavg()}")
    if args.json:
        write_rows(args.json, rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
