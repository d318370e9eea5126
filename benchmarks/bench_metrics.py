"""Speed of the colour metrics on a 1024×1024 pair (a benchmark, not a test).

Targets:

* the ΔE00 map no slower than 1.2× colour-science's bare
  ``colour.delta_E(Lab_ref, Lab_test, method="CIE 2000")`` on the same arrays;
* the full comparison (Lab of both images, ΔE00 map, split, pooling over all masks, banding)
  under 1.5 s. FLIP is timed separately (flip-evaluator alone takes ~1.4 s on 1024², docs/metrics.md
  §6).

The pair is render-like: a gray gradient background with two objects (a shaded disc and a
square), the test 3 % brighter with a slight hue change on one object, so every mask and the
banding step have work to do. Each figure: one warm-up call, then the median (and IQR) of
``--repeats`` calls (compare.core.timing.time_call).

Also: ``banding_index`` on a 960×270 ramp, the size at which a first numpy prototype of the measure took 0.45 s.

Usage: ``python benchmarks/bench_metrics.py [--size 1024] [--repeats 5] [--json out.json]``
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import colour
import numpy as np

from compare.core.colour import linear_srgb_to_xyz
from compare.core.timing import time_call
from compare.metrics import banding_index, compare_images
from compare.metrics.delta_e import delta_E_CIE2000_split
from compare.metrics.encoding import ENCODINGS
from compare.metrics.lab import XYZ_to_Lab_shared, prepare_xyz


def make_pair(n: int):
    """(reference XYZ, test XYZ, object ids), all (n, n[, 3]), float32 XYZ."""
    yy, xx = np.mgrid[0:n, 0:n] / n
    rgb = np.stack([0.05 + 0.5 * xx, 0.05 + 0.5 * xx, 0.08 + 0.4 * yy], -1)
    ids = np.full((n, n), -1, np.int32)
    disc = (xx - 0.35) ** 2 + (yy - 0.5) ** 2 < 0.2 ** 2
    shade = np.clip(1 - ((xx - 0.3) ** 2 + (yy - 0.45) ** 2) / 0.08, 0.05, 1)
    ids[disc] = 0
    rgb[disc] = np.array([0.7, 0.15, 0.1]) * shade[disc, None]
    box = (xx > 0.6) & (xx < 0.9) & (yy > 0.2) & (yy < 0.8)
    ids[box] = 1
    rgb[box] = np.array([0.1, 0.3, 0.6]) * (0.3 + 0.7 * yy[box, None])
    test = rgb * 1.03
    test[box] *= [1.0, 0.97, 1.02]
    return (linear_srgb_to_xyz(rgb).astype(np.float32), linear_srgb_to_xyz(test).astype(np.float32), ids)


def _cases(repeats: int):
    def cases_for(ref, test, ids, Lab_r, Lab_t):
        L32r, L32t = Lab_r.astype(np.float32), Lab_t.astype(np.float32)
        return {
            "colour_delta_E_CIE2000_float64": (
                lambda: colour.delta_E(Lab_r, Lab_t, method="CIE 2000"), repeats),
            "ours_dE00_split_float64": (lambda: delta_E_CIE2000_split(Lab_r, Lab_t), repeats),
            "ours_dE00_split_float32 (as compare_images)": (
                lambda: delta_E_CIE2000_split(L32r, L32t), repeats),
            "compare_images (no FLIP)": (
                lambda: compare_images(ref, test, reference_object_id=ids, test_object_id=ids,
                                       flip=False, noise_floor=0.3), repeats),
            "compare_images (with FLIP)": (
                lambda: compare_images(ref, test, reference_object_id=ids, test_object_id=ids,
                                       flip=True, noise_floor=0.3), max(3, repeats // 2)),
        }
    return cases_for


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=1024)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--json", default=None)
    a = ap.parse_args()

    ref, test, ids = make_pair(a.size)
    Lab_r = XYZ_to_Lab_shared(prepare_xyz(ref)[0])
    Lab_t = XYZ_to_Lab_shared(prepare_xyz(test)[0])
    cases_for = _cases(a.repeats)
    ramp = np.repeat(np.linspace(0, 0.05, 960)[None, :, None], 270, 0).repeat(3, 2)
    codes, dec = ENCODINGS["srgb8"].quantize(ramp)
    rx, tx = linear_srgb_to_xyz(ramp), linear_srgb_to_xyz(dec)

    # CPU time as well as wall time: on a shared 2-core machine the wall time of one call swings
    # with the other jobs' load, the process's CPU time much less.
    cases = {**cases_for(ref, test, ids, Lab_r, Lab_t), "banding_index 960x270 ramp": (
        lambda: banding_index(rx, tx, test_codes=codes), a.repeats)}
    cpu = {k: time_call(fn, 1, n, clock=time.process_time) for k, (fn, n) in cases.items()}
    wall = {k: time_call(fn, 1, n) for k, (fn, n) in cases.items()}

    base_w = wall["colour_delta_E_CIE2000_float64"].median_s
    base_c = cpu["colour_delta_E_CIE2000_float64"].median_s
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, load "
          f"{os.getloadavg()[0]:.1f}, numpy {np.__version__}, colour {colour.__version__}; "
          f"{a.size}x{a.size}, median of {a.repeats}")
    print(f"{'case':46s} {'wall s':>8s} {'IQR':>6s} {'first':>6s} {'CPU s':>7s} {'ratio wall/CPU':>15s}")
    for k in cases:
        w, c = wall[k], cpu[k]
        ratio = (f"{w.median_s / base_w:6.2f}x/{c.median_s / base_c:5.2f}x"
                 if k.startswith(("ours", "colour")) else "")
        print(f"{k:46s} {w.median_s:8.3f} {w.iqr_s:6.3f} {w.first_call_s:6.3f} {c.median_s:7.3f} "
              f"{ratio:>15s}")
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"wall": {k: v.as_dict() for k, v in wall.items()},
                       "cpu": {k: v.as_dict() for k, v in cpu.items()},
                       "load": os.getloadavg()[0]}, f, indent=1, default=str)


if __name__ == "__main__":
    main()
