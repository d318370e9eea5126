"""Device check: ``cuda_ad_spectral`` against ``llvm_ad_spectral`` on the suite's path-traced scenes.

Run on a machine with a CUDA GPU (it exits with status 3 and says why where none is usable):

    python benchmarks/device_check.py [--size 256] [--spp 256] [--scenes cornell_box,...] [--json out.json]

For each scene and each variant, in one run: the variant the probe picks by default (it must be
``cuda_ad_spectral`` on such a machine), then one warm-up render and one timed render of the
headline step (``ladder_path``; ``fog_path`` for the fog scene, both Python plugins) at
``--spp`` total spp (two halves), no cache. It prints the wall time of each,
the speed-up, and whether the two variants agree within noise: the p95 ΔE00 between the two
variants' images must not exceed the larger of their own half-vs-half p95 floors by more than
half again (two independent estimates differ by about the noise floor: each floor compares
halves of half the samples, the images are the full estimates; 1.5x covers the spread of one
p95 over a few thousand pixels). Exit status 0 if every scene agrees, 1 otherwise.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
SCENES = ("cornell_box", "shininess_ladder", "emissive_neighbours", "ambient_occlusion",
          "phong_vs_blinn", "spot_light", "fog_exp")


def _render(scene, variant: str, spp: int):
    from compare.reference import VariantSelector, render_reference
    sel = VariantSelector(prefer=variant)
    render_reference(scene, spp=16, cache=False, selector=sel)                 # warm-up: compile
    t = time.perf_counter()
    r = render_reference(scene, spp=spp, cache=False, selector=sel)
    return r, time.perf_counter() - t


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--size", type=int, default=256)
    ap.add_argument("--spp", type=int, default=256)
    ap.add_argument("--scenes", default=",".join(SCENES))
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    from compare.metrics.delta_e import delta_E_CIE2000_XYZ
    from compare.reference.variant import VariantSelector
    from compare.scene.load import load_scene
    choice = VariantSelector().choice()
    print(f"default variant: {choice.variant} ({choice.reason}); load {os.getloadavg()}")
    if not choice.probe.cuda:
        print(f"no usable CUDA device: {choice.probe.detail.get('cuda')}")
        return 3
    rows, ok = [], True
    print("| scene | size | spp | llvm s | cuda s | speed-up | p95 ΔE00 cuda vs llvm | floors llvm / cuda | agree |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name in args.scenes.split(","):
        sc = load_scene(REPO / "scenes" / f"{name}.toml")
        h = max(8, round(args.size * sc.image.height / sc.image.width))
        sc = replace(sc, image=replace(sc.image, width=args.size, height=h))
        rl, tl = _render(sc, "llvm_ad_spectral", args.spp)
        rc, tc = _render(sc, "cuda_ad_spectral", args.spp)
        mask = rl.object_id >= 0
        de = delta_E_CIE2000_XYZ(rl.xyz, rc.xyz)[mask]
        p95 = float(np.percentile(de[np.isfinite(de)], 95))
        floor = max(rl.noise_floor.p95, rc.noise_floor.p95)
        agree = p95 <= 1.5 * floor
        ok &= agree
        rows.append({"scene": name, "llvm_s": tl, "cuda_s": tc, "p95_between": p95,
                     "floor_llvm": rl.noise_floor.p95, "floor_cuda": rc.noise_floor.p95, "agree": agree})
        print(f"| {name} | {sc.image.width}×{h} | {args.spp} | {tl:.2f} | {tc:.2f} | {tl / tc:.1f}× | "
              f"{p95:.2f} | {rl.noise_floor.p95:.2f} / {rc.noise_floor.p95:.2f} | {'yes' if agree else 'NO'} |",
              flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
