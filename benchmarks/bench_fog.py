"""The fog scenes' headline (``scattering``) at equal wall time: ``fog_path`` against stock ``volpath``.

A benchmark, not a test. For each fog scene, in one run, each integrator gets the same wall time T
through the same engine (``render_plan``: passes of two independent halves, adaptive passes, the
time budget, compositing, the noise rule):

* **fog_path**: the ``scattering`` step as shipped (compare/reference/fog_path.py: closed-form
  transmittance, surface and medium events on every segment);
* **choice**: the same with the camera segment continued by a one-sample choice between its
  medium and surface events (``split_depth`` 0), as every segment was before the split;
* **volpath**: the same step's stock plan (compare/reference/steps.py ``plan_scattering_stock``:
  Mitsuba's ``volpath``, the medium the interior of a null-BSDF box, what the XML export
  writes), rendered by the same engine.

Each reports the p95 (and mean) ΔE00 between its two halves over the covered pixels (the noise
floor), its spp and wall time. The noise target is set far below reach (0.05) so that both use
the whole budget. "Time to 0.5" is extrapolated from the p95 at T with the Monte Carlo rate,
T·(p95/0.5)², and labelled so. Both are timed warm (a 2-second render of each first pays the
kernel compiles).

With ``--repeats N`` the two are run N times, interleaved, and the run with the median p95 is
shown (the shared machine's load drifts; a column also gives the p95 ratio scaled to equal spp,
p95 ∝ spp^(−1/2), which depends less on the load).

Usage: ``python benchmarks/bench_fog.py [--size 128] [--time 15] [--repeats 1]
[--scenes fog_exp,...] [--json out.json]``
"""

from __future__ import annotations

import argparse
import os
import platform
from pathlib import Path

from common import sized_scene, write_rows

REPO = Path(__file__).resolve().parents[1]
DEFAULT_SCENES = ("fog_exp", "fog_exp2", "fog_linear")
#: Far below what either reaches in the budget: both renders use the whole time.
UNREACHED_TARGET = 0.05



def _one_sample_choice(plan):
    """The shipped plan with ``fog_path``'s camera segment continued by a one-sample choice."""
    from dataclasses import replace
    d = dict(plan.scene_dict)
    d["integrator"] = dict(d["integrator"], split_depth=0)
    return replace(plan, scene_dict=d)


def run(scene, seconds, kind: str) -> dict:
    """Render the ``scattering`` step for ``seconds`` with ``fog_path`` as shipped (``kind``
    "fog_path"), with its camera segment's one-sample choice ("choice") or stock ``volpath``."""
    from compare.reference import render as engine
    from compare.reference.steps import plan_scattering_stock
    shipped = engine.plan_step
    if kind == "volpath":
        engine.plan_step = lambda sc, step, tessellation=None: plan_scattering_stock(sc, tessellation=tessellation)
    elif kind == "choice":
        engine.plan_step = lambda sc, step, tessellation=None: _one_sample_choice(shipped(sc, step, tessellation=tessellation))
    try:
        engine.render_plan(scene, "scattering", cache=False, max_time_s=2.0)      # warm-up
        r = engine.render_plan(scene, "scattering", cache=False, max_time_s=seconds,
                               noise_target_p95=UNREACHED_TARGET)
    finally:
        engine.plan_step = shipped
    return {"integrator": r.integrator, "p95": r.noise_floor.p95, "mean": r.noise_floor.mean,
            "spp": int(r.spp), "wall_s": r.wall_s, "stop_reason": r.extras["stop_reason"],
            "mean_Y": float(r.xyz[..., 1].mean())}


def _median_run(runs: list[dict]) -> dict:
    """The run with the median p95 (the lower middle one of an even count)."""
    return sorted(runs, key=lambda r: r["p95"])[(len(runs) - 1) // 2]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--size", type=int, default=128, help="image width in pixels (height keeps the aspect)")
    ap.add_argument("--time", type=float, default=15.0, help="wall seconds each render gets")
    ap.add_argument("--scenes", default=",".join(DEFAULT_SCENES))
    ap.add_argument("--repeats", type=int, default=1, help="interleaved runs of each; the median p95 is shown")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    from compare.scene.load import load_scene
    rows = []
    print(f"load average at start: {os.getloadavg()}; {platform.processor() or platform.machine()}, "
          f"{os.cpu_count()} cores")
    print("\n| scene | size | T s | fog_path p95 (mean) | one-sample choice p95 (mean) | volpath p95 (mean) "
          "| fog_path / choice / volpath spp | volpath / fog_path p95 | the same at equal spp "
          "| choice / fog_path p95 | mean Y fog_path / volpath "
          "| time to 0.5, extrapolated: fog_path / choice / volpath s |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for name in args.scenes.split(","):
        sc = sized_scene(load_scene(REPO / "scenes" / f"{name}.toml"), args.size)
        kinds = ("fog_path", "choice", "volpath")
        runs = {k: [] for k in kinds}
        for _ in range(args.repeats):          # interleaved: all see the same drift of the load
            for k in kinds:
                runs[k].append(run(sc, args.time, k))
        ours, choice, stock = (_median_run(runs[k]) for k in kinds)
        rows.append({"scene": name, "size": [sc.image.width, sc.image.height], "time_s": args.time,
                     "fog_path": ours, "choice": choice, "volpath": stock, "runs": runs})
        ext = [args.time * (r["p95"] / 0.5) ** 2 for r in (ours, choice, stock)]
        # p95 ∝ spp^(−1/2) (Monte Carlo): the ratio the two would have at the same sample count
        per_sample = stock["p95"] / ours["p95"] * (stock["spp"] / ours["spp"]) ** 0.5
        print(f"| {name} | {sc.image.width}×{sc.image.height} | {args.time:g} | {ours['p95']:.2f} "
              f"({ours['mean']:.2f}) | {choice['p95']:.2f} ({choice['mean']:.2f}) | {stock['p95']:.2f} "
              f"({stock['mean']:.2f}) | {ours['spp']} / {choice['spp']} / {stock['spp']} | "
              f"{stock['p95'] / ours['p95']:.2f} | {per_sample:.2f} | {choice['p95'] / ours['p95']:.2f} | "
              f"{ours['mean_Y'] / stock['mean_Y']:.4f} | {ext[0]:.0f} / {ext[1]:.0f} / {ext[2]:.0f} |", flush=True)
    print(f"\nload average at end: {os.getloadavg()}")
    if args.json:
        write_rows(args.json, rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
