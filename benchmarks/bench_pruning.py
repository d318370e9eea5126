"""What "leave out what a scene does not need" saves, on every suite scene
(docs/design.md §7).

Two savings, each measured with and without the pruning in one run:

1.  **Sweep axes** (:func:`compare.scene.features.sweep_axes`): the full sweep is the product of the
    generic sweep a user writes without looking at the scene (:data:`GENERIC_SWEEP`: shading x
    tessellation x specular model x workflow, 36 variants; ``--own-sweep`` uses each scene's
    ``[sweep]`` instead, which the suite's authors already trimmed); the pruned one drops the
    axes that cannot change the image. Both
    are rendered (heuristic, each variant timed: 1 warm-up, ``--repeats`` rounds, median), and
    every variant the pruning removed is compared with the variant that stands for it: the
    images must be the same (max ΔE00 reported; 0 up to float32 rounding).
2.  **Reference integrator**: where the scene cannot show interreflection the reference uses
    ``direct``; the unpruned alternative is ``path`` (``volpath`` with fog). Both are rendered at
    the same spp and seed, and the mean ΔE00 between them is compared with the noise floor: the
    images agree *within noise* when it is no larger than the mean floor (two independent
    estimates differ by about floor/√2, since the floor is measured between half-sample images).

Run::

    .venv/bin/python benchmarks/bench_pruning.py [--quick] [--width 64] [--spp 64] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

#: The sweep of a user who does not prune by hand: every axis, a few values each.
GENERIC_SWEEP = {"shading": ("flat", "gouraud", "phong"), "tessellation": (8, 16, 32),
                 "specular": ("blinn", "phong"), "workflow": ("legacy", "linear")}


def _full_axes(scene) -> dict[str, tuple]:
    sw = scene.sweep
    return {"shading": tuple(sw.shading), "tessellation": tuple(sw.tessellation),
            "specular": tuple(sw.specular), "workflow": tuple(sw.workflow)}


def _representative(v, pruned_variants, full_axes, pruned_axes):
    """The pruned variant that stands for full variant ``v``: equal on every axis the pruning kept."""
    cut = {k for k, vals in full_axes.items() if len(pruned_axes.get(k) or ()) < len(vals)}
    for p in pruned_variants:
        if all(p.settings.get(k) == val or k in cut for k, val in v.settings.items()):
            return p
    return None


def sweep_saving(scene, repeats: int) -> dict:
    """Render the full and the pruned sweep; time both; compare every removed variant's image."""
    from compare.core.timing import time_call
    from compare.experiment.plan import plan_variants
    from compare.heuristic import render_heuristic
    from compare.scene.features import scene_features, sweep_axes
    from compare.stability.study import delta_e00_map

    full_axes = _full_axes(scene)
    pruned_axes = sweep_axes(scene)
    full = plan_variants(scene, full_axes)
    pruned = plan_variants(scene, pruned_axes)
    pruned_ids = {p.id for p in pruned}
    from compare.core.errors import CompareError

    times, images, errors = {}, {}, {}
    for v in full + [p for p in pruned if p.id not in {f.id for f in full}]:
        try:
            t = time_call(lambda v=v: render_heuristic(scene, **v.settings), warmup=1, repeats=repeats)
        except CompareError as exc:          # reported, and left out of both totals
            errors[v.id] = f"{type(exc).__name__}: {exc}"
            continue
        times[v.id], images[v.id] = t.median_s, t.result
    full = [v for v in full if v.id not in errors]
    pruned = [p for p in pruned if p.id not in errors]
    pruned_ids = {p.id for p in pruned}
    worst = 0.0
    for v in full:
        if v.id in pruned_ids:
            continue
        rep = _representative(v, pruned, full_axes, pruned_axes)
        if rep is None:
            raise RuntimeError(f"{scene.name}: no pruned variant stands for {v.id}")
        a, b = images[rep.id], images[v.id]
        fin = np.isfinite(a.xyz).all(-1) & np.isfinite(b.xyz).all(-1)
        de = delta_e00_map(np.where(fin[..., None], a.xyz, 0), np.where(fin[..., None], b.xyz, 0))
        worst = max(worst, float(de[fin].max()) if fin.any() else 0.0)
    left = {k: r for k, r in scene_features(scene).left_out.items() if k.startswith("sweep.")}
    return {"variants_full": len(full), "variants_pruned": len(pruned),
            "time_full_s": sum(times[v.id] for v in full), "time_pruned_s": sum(times[p.id] for p in pruned),
            "max_de_removed_vs_kept": worst, "left_out": left, "errors": errors}


def integrator_saving(scene, spp: int, seed: int) -> dict | None:
    """``direct`` (pruned) against ``path``/``volpath`` (unpruned) for the reference, same spp/seed."""
    from compare.reference import render_reference
    from compare.scene.features import scene_features
    from compare.stability.study import delta_e00_map

    if scene_features(scene).needs_interreflection:
        return None
    alt = "volpath" if scene.fog.enabled else "path"
    out = {}
    res = {}
    for name, sc in (("auto", scene), (alt, replace(scene, reference=replace(scene.reference, integrator=alt)))):
        t0 = time.perf_counter()
        r = render_reference(sc, spp=spp, seed=seed, noise_target_p95=None, cache=False, progress=False)
        passes = r.extras.get("pass_times_s") if isinstance(r.extras, dict) else None
        out[name] = {"integrator": r.integrator, "spp": r.spp, "wall_s": time.perf_counter() - t0,
                     "render_s": float(sum(passes)) if passes else float(r.wall_s),
                     "noise_floor_mean": float(r.noise_floor.mean) if r.noise_floor else None}
        res[name] = r
    de = delta_e00_map(res["auto"].xyz, res[alt].xyz)
    floor = max(v["noise_floor_mean"] or 0.0 for v in out.values())
    out["mean_de_between"] = float(np.mean(de))
    out["within_noise"] = bool(out["mean_de_between"] <= floor)
    out["alternative"] = alt
    return out


def run(width: int, spp: int, repeats: int, seed: int, reference: bool, only: list[str] | None,
        own_sweep: bool = False) -> dict:
    from compare.experiment.plan import ExperimentSettings, quick_scene
    from compare.scene.load import load_scene

    rows = []
    for path in sorted((ROOT / "scenes").glob("*.toml")):
        scene = load_scene(path)
        if only and scene.name not in only:
            continue
        scene = quick_scene(scene, ExperimentSettings(quick=True, quick_width=width, quick_spp=spp))
        if not own_sweep:
            scene = replace(scene, sweep=replace(scene.sweep, **GENERIC_SWEEP))
        row = {"scene": scene.name, "sweep": sweep_saving(scene, repeats)}
        if reference:
            try:
                row["reference"] = integrator_saving(scene, spp, seed)
            except Exception as exc:  # noqa: BLE001 - a benchmark reports a failure and goes on
                row["reference"] = {"error": f"{type(exc).__name__}: {exc}"}
        rows.append(row)
        s = row["sweep"]
        print(f"{scene.name}: {s['variants_full']} -> {s['variants_pruned']} variants, "
              f"{s['time_full_s']:.3f} -> {s['time_pruned_s']:.3f} s, max ΔE {s['max_de_removed_vs_kept']:.2g}",
              file=sys.stderr)
    tot_full = sum(r["sweep"]["time_full_s"] for r in rows)
    tot_pruned = sum(r["sweep"]["time_pruned_s"] for r in rows)
    refs = [r["reference"] for r in rows if r.get("reference") and "error" not in r["reference"]]
    return {"width": width, "spp": spp, "repeats": repeats, "seed": seed,
            "sweep": "own" if own_sweep else {k: list(v) for k, v in GENERIC_SWEEP.items()}, "scenes": rows,
            "sweep_total_full_s": tot_full, "sweep_total_pruned_s": tot_pruned,
            "reference_total_auto_s": sum(r["auto"]["render_s"] for r in refs),
            "reference_total_alternative_s": sum(r[r["alternative"]]["render_s"] for r in refs)}


def markdown(res: dict) -> str:
    lines = [(f"Images at most {res['width']} px wide, reference {res['spp']} spp (seed {res['seed']}), "
             f"heuristic variants timed with 1 warm-up + {res['repeats']} rounds (median); sweep: "
             f"{'each scene' + chr(39) + 's own' if res['sweep'] == 'own' else 'generic ' + ' × '.join(f'{k} {v}' for k, v in res['sweep'].items())}."), "",
             ("| scene | variants full → pruned | sweep s full → pruned | max ΔE00 removed vs kept | "
             "reference s: auto (integrator) vs unpruned | mean ΔE00 between | within noise |"),
             "|---|---:|---:|---:|---:|---:|---|"]
    notes: list[str] = []
    for r in res["scenes"]:
        s = r["sweep"]
        ref = r.get("reference")
        if "reference" not in r:
            rc = "not run | – | –"
        elif ref is None:
            rc = "not pruned (needs path or volpath) | – | –"
        elif "error" in ref:
            rc = f"{ref['error'][:60]} | – | –"
        else:
            alt = ref["alternative"]
            rc = (f"{ref['auto']['render_s']:.2f} ({ref['auto']['integrator']}) vs {ref[alt]['render_s']:.2f} "
                  f"({ref[alt]['integrator']}) | {ref['mean_de_between']:.3f} (floor "
                  f"{max(ref['auto']['noise_floor_mean'] or 0, ref[alt]['noise_floor_mean'] or 0):.3f}) | "
                  f"{'yes' if ref['within_noise'] else 'NO'}")
        if s["errors"]:
            notes.append(f"{r['scene']}: not rendered: " + "; ".join(f"{k} ({e})" for k, e in s["errors"].items()))
        lines.append(f"| {r['scene']} | {s['variants_full']} → {s['variants_pruned']} | "
                     f"{s['time_full_s']:.3f} → {s['time_pruned_s']:.3f} | {s['max_de_removed_vs_kept']:.2g} | {rc} |")
    ratio = res["sweep_total_full_s"] / res["sweep_total_pruned_s"] if res["sweep_total_pruned_s"] else float("nan")
    lines += ["", (f"Sweep total {res['sweep_total_full_s']:.2f} s → {res['sweep_total_pruned_s']:.2f} s "
                  f"(×{ratio:.2f} saved by pruning axes).")]
    if res["reference_total_auto_s"]:
        r2 = res["reference_total_alternative_s"] / res["reference_total_auto_s"]
        lines.append(f"Reference total (scenes without interreflection) {res['reference_total_alternative_s']:.2f} s "
                     f"unpruned → {res['reference_total_auto_s']:.2f} s pruned (×{r2:.2f}).")
    lines += [""] + [f"- {n}" for n in notes] if notes else []
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="32 px, 16 spp, 2 rounds")
    ap.add_argument("--width", type=int, default=64)
    ap.add_argument("--spp", type=int, default=64)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-reference", action="store_true")
    ap.add_argument("--own-sweep", action="store_true", help="each scene's own [sweep] instead of the generic one")
    ap.add_argument("--scene", action="append", help="only this scene (repeatable)")
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    if args.quick:
        args.width, args.spp, args.repeats = 32, 16, 2
    res = run(args.width, args.spp, args.repeats, args.seed, not args.no_reference, args.scene, args.own_sweep)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(res, indent=1) + "\n")
    print(markdown(res))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
