"""The heuristic side of the error budget on the suite: link sizes, the spectral link, the order.

For every suite scene (or those named): the ladder's ``model`` step is rendered (cached, like a
run's), then every variant of the scene's sweep gets its heuristic links and its spectral link
(:func:`compare.analysis.budget.heuristic_terms`); the table gives each link's mean ΔE00 over all
pixels, the largest spectral link of the scene and whether its colours are grey and RGB only.
``--order SCENE`` also renders one variant's chain in every order of the links and gives, per
link, its size in the fixed order and its range over all orders (docs/metrics.md §8).

    python benchmarks/bench_budget_chain.py [--scenes a b ...] [--max-time 8] [--order coarse_highlight]
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from compare.analysis.budget import compare_pair, heuristic_terms
from compare.analysis.heuristic_chain import (
    HEURISTIC_LINKS,
    ChainCache,
    chain_settings,
    grey_rgb_only,
    render_chain_image,
    spectral_kind,
)
from compare.experiment.plan import plan_variants
from compare.scene.features import sweep_axes
from compare.scene.load import load_scene


def _mean(cmp) -> float:
    return float(cmp.stats["all"]["mean"])


def scene_row(path: Path, max_time_s: float) -> dict:
    from compare.reference.render import render_step
    scene = load_scene(path)
    model = render_step(scene, "model", seed=int(scene.reference.seed), max_time_s=max_time_s, cache=True)
    variants = plan_variants(scene, sweep_axes(scene))
    rows, cache = [], ChainCache()
    for v in variants:
        from compare.heuristic import render_heuristic
        h = render_heuristic(scene, **v.settings)
        t0 = time.perf_counter()
        terms = heuristic_terms(scene, v.settings, h, model, cache=cache)
        rows.append({"variant": v.id, "links_s": time.perf_counter() - t0,
                     "links": {t.target: _mean(t.comparison) for t in terms[:-1]},
                     "spectral": _mean(terms[-1].comparison),
                     "spectral_resolved": (terms[-1].comparison.stats["all"].get("resolved") or {}).get("mean")})
    return {"scene": scene.name, "grey_rgb_only": grey_rgb_only(scene), "kind": spectral_kind(scene),
            "model_spp": model.spp, "model_floor_mean": model.noise_floor.mean if model.noise_floor else None,
            "variants": rows}


def order_study(path: Path, settings: dict) -> dict:
    """Each link's size in every order of :data:`HEURISTIC_LINKS` (the variant in ``settings``)."""
    scene = load_scene(path)
    sizes: dict[str, list[float]] = {lk.name: [] for lk in HEURISTIC_LINKS}
    fixed = None
    cache: dict[str, object] = {}

    def render(s):
        key = json.dumps(s, sort_keys=True)
        if key not in cache:
            cache[key] = render_chain_image(scene, s)
        return cache[key]
    for perm in itertools.permutations(HEURISTIC_LINKS):
        entries = chain_settings(scene, settings, perm)
        got = {}
        for (_, a), (b, sb) in itertools.pairwise(entries):
            got[b] = _mean(compare_pair(render(sb), render(a)))
        for k, m in got.items():
            sizes[k].append(m)
        if perm == HEURISTIC_LINKS:
            fixed = got
    return {"scene": scene.name, "settings": settings, "fixed": fixed,
            "min": {k: min(v) for k, v in sizes.items() if v}, "max": {k: max(v) for k, v in sizes.items() if v}}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", nargs="*", default=None, help="scene names (default: every suite scene)")
    ap.add_argument("--max-time", type=float, default=8.0, help="model step's time budget, s")
    ap.add_argument("--order", default="coarse_highlight", help="scene of the order study ('' = none)")
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    paths = sorted((ROOT / "scenes").glob("*.toml"))
    if a.scenes:
        paths = [p for p in paths if p.stem in a.scenes]
    out = {"machine": platform.processor() or platform.machine(), "load_before": os.getloadavg(),
           "scenes": [], "order": None}
    names = [lk.name for lk in HEURISTIC_LINKS]
    print("| scene | grey, RGB only | variants | max spectral link | "
          + " | ".join(f"max {n}" for n in names) + " | links time (median, s) |")
    print("|---|---|---|---|" + "---|" * len(names) + "---|")
    for p in paths:
        r = scene_row(p, a.max_time)
        out["scenes"].append(r)
        vs = r["variants"]
        # a link no variant takes is absent: "–", not a zero
        mx = {n: max((v["links"][n] for v in vs if n in v["links"]), default=None) for n in names}
        print(f"| `{r['scene']}` | {'yes' if r['grey_rgb_only'] else 'no'} | {len(vs)} | "
              f"{max(v['spectral'] for v in vs):.3f} | "
              + " | ".join("–" if mx[n] is None else f"{mx[n]:.2f}" for n in names)
              + f" | {np.median([v['links_s'] for v in vs]):.3f} |", flush=True)
    if a.order:
        settings = {"shading": "gouraud", "workflow": "legacy", "specular": None, "tessellation": 8}
        sc = load_scene(ROOT / "scenes" / f"{a.order}.toml")
        settings["specular"] = "phong" if sc.light_model.specular == "blinn" else "blinn"
        o = order_study(ROOT / "scenes" / f"{a.order}.toml", settings)
        out["order"] = o
        print(f"\norder study, {o['scene']} {settings}")
        print("| link | fixed order | min over all orders | max over all orders |\n|---|---|---|---|")
        for n in names:
            if n in o["min"]:
                print(f"| {n} | {o['fixed'][n]:.3f} | {o['min'][n]:.3f} | {o['max'][n]:.3f} |")
    out["load_after"] = os.getloadavg()
    print(f"\nload average before {out['load_before']}, after {out['load_after']}")
    if a.json:
        Path(a.json).write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
