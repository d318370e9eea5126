"""The fog scenes' headline (``scattering``) at equal wall time: ``fog_path`` against stock ``volpath``.

A benchmark, not a test. For each fog scene, in one run, each integrator gets the same wall time T
through the same engine (``render_plan``: passes of two independent halves, adaptive passes, the
time budget, compositing, the noise rule):

* **fog_path**: the ``scattering`` step as shipped (compare/reference/fog_path.py: closed-form
  transmittance, surface and medium events on every segment);
* **one set**: the same with one wavelength set per path (``wavelength_sets`` 1: the camera
  ray's four wavelengths), as before the fog step had two;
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



#: The shipped plan's variants: integrator properties changed in it (None: stock volpath's plan).
VARIANTS = {"fog_path": {}, "one set": {"wavelength_sets": 1}, "choice": {"split_depth": 0}, "volpath": None}


def _changed(plan, props: dict):
    """The shipped plan with ``props`` set on its ``fog_path`` integrator."""
    from dataclasses import replace
    d = dict(plan.scene_dict)
    d["integrator"] = dict(d["integrator"], **props)
    return replace(plan, scene_dict=d)


def run(scene, seconds, kind: str) -> dict:
    """Render the ``scattering`` step for ``seconds`` with the plan variant ``kind`` of
    :data:`VARIANTS`."""
    from compare.reference import render as engine
    from compare.reference.steps import plan_scattering_stock
    shipped = engine.plan_step
    props = VARIANTS[kind]
    if props is None:
        engine.plan_step = lambda sc, step, tessellation=None: plan_scattering_stock(sc, tessellation=tessellation)
    elif props:
        engine.plan_step = lambda sc, step, tessellation=None: _changed(shipped(sc, step, tessellation=tessellation), props)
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
    kinds = tuple(VARIANTS)
    print("\n| scene | size | T s | " + " | ".join(f"{k} p95 (mean)" for k in kinds)
          + " | spp (" + " / ".join(kinds) + ") | volpath / fog_path p95 | the same at equal spp "
          "| one set / fog_path p95 | choice / fog_path p95 | mean Y fog_path / volpath "
          "| time to 0.5, extrapolated (" + " / ".join(kinds) + ") s |")
    print("|" + "---|" * (10 + len(kinds)))
    for name in args.scenes.split(","):
        sc = sized_scene(load_scene(REPO / "scenes" / f"{name}.toml"), args.size)
        runs = {k: [] for k in kinds}
        for _ in range(args.repeats):          # interleaved: all see the same drift of the load
            for k in kinds:
                runs[k].append(run(sc, args.time, k))
        med = {k: _median_run(runs[k]) for k in kinds}
        ours, stock = med["fog_path"], med["volpath"]
        rows.append({"scene": name, "size": [sc.image.width, sc.image.height], "time_s": args.time,
                     **med, "runs": runs})
        ext = [args.time * (med[k]["p95"] / 0.5) ** 2 for k in kinds]
        # p95 ∝ spp^(−1/2) (Monte Carlo): the ratio the two would have at the same sample count
        per_sample = stock["p95"] / ours["p95"] * (stock["spp"] / ours["spp"]) ** 0.5
        cells = " | ".join(f"{med[k]['p95']:.2f} ({med[k]['mean']:.2f})" for k in kinds)
        print(f"| {name} | {sc.image.width}×{sc.image.height} | {args.time:g} | {cells} | "
              + " / ".join(str(med[k]["spp"]) for k in kinds) + " | "
              f"{stock['p95'] / ours['p95']:.2f} | {per_sample:.2f} | {med['one set']['p95'] / ours['p95']:.2f} | "
              f"{med['choice']['p95'] / ours['p95']:.2f} | {ours['mean_Y'] / stock['mean_Y']:.4f} | "
              + " / ".join(f"{e:.0f}" for e in ext) + " |", flush=True)
    print(f"\nload average at end: {os.getloadavg()}")
    if args.json:
        write_rows(args.json, rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
