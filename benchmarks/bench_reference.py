"""Time for the reference to reach its noise target, against Mitsuba with its defaults.

A benchmark, not a test. For each scene, in one run and on the same translated scene:

* **ours**: ``render_reference`` as shipped — ``ldsampler``, the integrator the scene needs
  (``direct`` where later bounces cannot add light), passes of 16, 64, 256 ... spp per half until
  the p95 ΔE00 between the halves is <= the target (default 0.5);
* **defaults**: Mitsuba's defaults — ``independent`` sampler, ``path`` with unlimited depth
  (``max_depth = -1``; ``volpath`` for fog, since ``path`` ignores media) — with the same
  halves/noise-floor rule, doubling from 16 spp per half until the same target or a cap.

Both are timed warm: ours after one identical warm-up call (``ldsampler`` bakes the sample count
into the kernel, so each pass size compiles once, 0.3-1 s here, then Dr.Jit's disk cache keeps
it), the defaults after a 4-spp warm-up (``independent`` does not recompile per spp). "Time to target" sums every pass (what a user waits for without knowing the spp
beforehand); "known spp" is what it costs knowing the spp: the last pass alone where passes
start afresh (ldsampler), all passes where they accumulate (multijitter, and the defaults'
independent sampler, whose passes double the accumulated total). Samples per second = (2 · spp per half · pixels) / time of the last pass.

Target: at least 10x faster on directly lit scenes, and no slower anywhere.

Usage: ``python benchmarks/bench_reference.py [--size 128] [--target 0.5]
[--scenes diffuse_sphere,...] [--cap 4096] [--json out.json]``
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np
from common import sized_scene

REPO = Path(__file__).resolve().parents[1]
DEFAULT_SCENES = ("diffuse_sphere", "point_attenuation", "colorchecker_illuminant_a",
                  "spot_light", "cornell_box", "fog_exp")



def run_ours(scene, target, cap, selector):
    from compare.reference import render_reference
    # Warm-up: the same call once. ldsampler's sample count is baked into the kernel, so every
    # pass size compiles once (0.3-1 s each here); Dr.Jit's disk cache keeps them for later runs.
    render_reference(scene, noise_target_p95=target, spp=cap, cache=False, progress=False,
                     selector=selector)
    t = time.perf_counter()
    r = render_reference(scene, noise_target_p95=target, spp=cap, cache=False, progress=False,
                         selector=selector)
    total = time.perf_counter() - t
    last = r.extras["passes"][-1]
    px = scene.image.width * scene.image.height
    # "Knowing the spp": the last pass alone when passes start afresh (ldsampler), every pass
    # when they accumulate (multijitter).
    known = last["seconds"] if r.settings["sampler"] == "ldsampler" else sum(r.extras["pass_times_s"])
    return {"integrator": r.integrator, "sampler": r.settings["sampler"], "spp": r.spp,
            "p95": r.noise_floor.p95, "mean": r.noise_floor.mean, "time_to_target_s": total,
            "last_pass_s": known, "reached": r.noise_floor.p95 <= target,
            "samples_per_s": (2 * last["spp_per_half"] * px / last["seconds"]
                              if r.settings["sampler"] == "ldsampler" else r.spp * px / known),
            "passes": r.extras["passes"]}


def run_defaults(scene, target, cap, selector):
    """Same translation, Mitsuba defaults: independent sampler, unlimited-depth path."""
    import drjit as dr
    import mitsuba as mi

    from compare.reference.object_ids import coverage_maps, object_id_map
    from compare.reference.passes import noise_floor
    from compare.reference.render import _composite
    from compare.reference.translate import build_scene_dict, plan_scene
    mi.set_variant(selector.choice().variant)
    plan = plan_scene(scene)
    d = build_scene_dict(mi, plan, 16)
    d["sensor"]["sampler"] = {"type": "independent", "sample_count": 16}
    integ = {"type": "volpath" if plan.integrator == "volpath" else "path", "max_depth": -1}
    if "hide_emitters" in d["integrator"]:
        integ["hide_emitters"] = d["integrator"]["hide_emitters"]
    d["integrator"] = integ
    ms = mi.load_dict(d)
    W, H = scene.image.width, scene.image.height
    t0 = time.perf_counter()
    oid = object_id_map(mi, ms, plan.shape_ids, W, H)
    cov = tr = None
    if plan.compositing == "raycast":
        cov, tr = coverage_maps(mi, ms, plan.shape_ids, W, H, (plan.settings.get("fog") or {}).get("sigma_t"))
    setup = time.perf_counter() - t0

    def render(n, seed):
        out = np.array(mi.render(ms, spp=n, seed=seed), dtype=np.float32)
        dr.sync_thread()
        return _composite(out, plan, cov, tr)

    render(4, 12345)                                                    # warm-up (compile)
    # Independent samples average without loss: each pass doubles the total per half.
    total, n, spp, passes, a, b = setup, 16, 0, [], None, None
    while True:
        t = time.perf_counter()
        na, nb = render(n, 2 * spp + 1), render(n, 2 * spp + 2)
        dt = time.perf_counter() - t
        total += dt
        a = na if a is None else (spp * a + n * na) / (spp + n)
        b = nb if b is None else (spp * b + n * nb) / (spp + n)
        spp += n
        nf, _ = noise_floor(a, b, oid >= 0)
        passes.append({"spp_per_half": n, "total_spp_per_half": spp, "seconds": dt,
                       "p95": nf.p95, "mean": nf.mean})
        if nf.p95 <= target or 2 * spp > cap:
            break
        n = spp
    return {"integrator": integ["type"] + " max_depth=-1", "sampler": "independent", "spp": 2 * spp,
            "p95": nf.p95, "mean": nf.mean, "time_to_target_s": total,
            "last_pass_s": sum(p["seconds"] for p in passes),
            "reached": nf.p95 <= target, "samples_per_s": 2 * n * W * H / dt, "passes": passes}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--size", type=int, default=128, help="image width in pixels (height keeps the aspect)")
    ap.add_argument("--target", type=float, default=0.5, help="p95 ΔE00 noise target")
    ap.add_argument("--scenes", default=",".join(DEFAULT_SCENES))
    ap.add_argument("--cap", type=int, default=4096, help="spp per half at which the defaults stop")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    from compare.reference import VariantSelector
    from compare.scene.load import load_scene
    sel = VariantSelector()
    rows = []
    print(f"# {platform.processor() or platform.machine()}, variant {sel.choice().variant}, "
          f"target p95 <= {args.target} ΔE00, width {args.size}")
    print("| scene | ours: integrator, spp, p95, time to target, known spp, Msamples/s | "
          "defaults: spp, p95, time to target, known spp, Msamples/s | speed-up (to target / known spp, equal noise) |")
    print("|---|---|---|---|")
    for name in args.scenes.split(","):
        scene = sized_scene(load_scene(REPO / "scenes" / f"{name}.toml"), args.size)
        ours = run_ours(scene, args.target, 2 * args.cap, sel)
        dflt = run_defaults(scene, args.target, args.cap, sel)
        r1 = dflt["time_to_target_s"] / ours["time_to_target_s"]
        r2 = dflt["last_pass_s"] / ours["last_pass_s"]
        # Where a run stops at its cap, compare at equal noise: Monte Carlo noise falls as
        # n^-1/2, so the defaults need (p95_d / p95_ours)² times their samples (QMC falls faster,
        # so for ldsampler runs this understates our advantage).
        r3 = dflt["last_pass_s"] * (dflt["p95"] / ours["p95"]) ** 2 / ours["last_pass_s"]
        flag = f", equal-noise {r3:.1f}x"
        flag += "" if dflt["reached"] else " (defaults did not reach the target: ≥)"
        flag += "" if ours["reached"] else " (ours did not reach the target)"
        print(f"| {name} {scene.image.width}x{scene.image.height} | {ours['integrator']}, {ours['spp']}, "
              f"{ours['p95']:.3f}, {ours['time_to_target_s']:.2f} s, {ours['last_pass_s']:.2f} s, "
              f"{ours['samples_per_s'] / 1e6:.2f} | {dflt['spp']}, {dflt['p95']:.3f}, "
              f"{dflt['time_to_target_s']:.2f} s, {dflt['last_pass_s']:.2f} s, "
              f"{dflt['samples_per_s'] / 1e6:.2f} | {r1:.1f}x / {r2:.1f}x{flag} |", flush=True)
        rows.append({"scene": name, "width": scene.image.width, "height": scene.image.height,
                     "ours": ours, "defaults": dflt, "speedup_to_target": r1,
                     "speedup_known_spp": r2, "speedup_equal_noise": r3})
    if args.json:
        Path(args.json).write_text(json.dumps({"target_p95": args.target, "rows": rows}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
