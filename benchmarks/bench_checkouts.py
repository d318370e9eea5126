"""``render_heuristic`` of two checkouts of this repository, side by side in interleaved rounds.

Each checkout runs in its own long-lived worker process (its ``compare`` package first on the
path), which builds the benchmark scenes of :mod:`bench_speed` (the lat-long sphere from a binary
PLY through ``load_scene``) once and then renders one case per request, so that both sides of a
ratio see the same machine load. Per case: two warm-up calls on each side, then ``--repeats``
rounds of one call on each side; reported are the medians, the ratio of the medians and the
median of the per-round ratios (new / old), and the load average.

Usage: ``python benchmarks/bench_checkouts.py OLD_CHECKOUT [--new .] [--repeats 9] [--json out.json]``
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

from common import write_rows

HERE = Path(__file__).resolve().parent

WORKER = r"""
import sys, tempfile, time, json
from pathlib import Path
sys.path[:0] = [sys.argv[1], sys.argv[2]]
import compare                      # this checkout's package, before bench_speed puts its own first
assert Path(compare.__file__).resolve().is_relative_to(Path(sys.argv[1]).resolve()), compare.__file__
from bench_speed import _ply_scene
from compare.heuristic import render_heuristic
tmp, scenes = Path(tempfile.mkdtemp()), {}
for line in sys.stdin:
    n, cov, shading, size = line.split()
    key = (n, cov, size)
    if key not in scenes:
        scenes[key] = _ply_scene(tmp, int(n), int(size), cov)
    t = time.perf_counter()
    render_heuristic(scenes[key], shading=shading)
    print(json.dumps(time.perf_counter() - t), flush=True)
"""


class Worker:
    """A process rendering with the ``compare`` package of one checkout."""

    def __init__(self, checkout: Path):
        self.proc = subprocess.Popen([sys.executable, "-c", WORKER, str(checkout), str(HERE)],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                                     env={**os.environ, "PYTHONPATH": str(checkout)})

    def render(self, case: tuple) -> float:
        self.proc.stdin.write(" ".join(map(str, case)) + "\n")
        self.proc.stdin.flush()
        line = self.proc.stdout.readline()
        if not line:
            raise RuntimeError(f"worker for case {case} exited (rc {self.proc.poll()})")
        return json.loads(line)

    def close(self):
        self.proc.stdin.close()
        self.proc.wait()


def compare_case(old: Worker, new: Worker, case: tuple, repeats: int) -> dict:
    for _ in range(2):
        old.render(case)
        new.render(case)
    t_old, t_new = [], []
    for _ in range(repeats):
        t_old.append(old.render(case))
        t_new.append(new.render(case))
    mo, mn = statistics.median(t_old), statistics.median(t_new)
    return {"case": case, "old_ms": 1e3 * mo, "new_ms": 1e3 * mn, "ratio": mn / mo,
            "paired_ratio": statistics.median(b / a for a, b in zip(t_old, t_new)), "load": os.getloadavg()[0]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("old", type=Path, help="the other checkout (its repository root)")
    ap.add_argument("--new", type=Path, default=HERE.parent)
    ap.add_argument("--repeats", type=int, default=9)
    ap.add_argument("--size", type=int, default=1024)
    ap.add_argument("--triangles", type=int, nargs="+", default=[4096, 65536, 262144])
    ap.add_argument("--coverage", nargs="+", default=["small", "partial", "full"])
    ap.add_argument("--shading", nargs="+", default=["flat", "gouraud", "phong"])
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    print(f"old {args.old.resolve()}, new {args.new.resolve()}; uptime: {os.popen('uptime').read().strip()}",
          flush=True)
    old, new = Worker(args.old.resolve()), Worker(args.new.resolve())
    rows = []
    try:
        for n in args.triangles:
            for cov in args.coverage:
                for shading in args.shading:
                    r = compare_case(old, new, (n, cov, shading, args.size), args.repeats)
                    rows.append(r)
                    print(f"{n:>7,} {cov:7s} {shading:7s} old {r['old_ms']:6.1f} ms  new {r['new_ms']:6.1f} ms  "
                          f"new/old {r['ratio']:.2f} (per round {r['paired_ratio']:.2f})  load {r['load']:.1f}",
                          flush=True)
    finally:
        old.close()
        new.close()
    print(f"uptime: {os.popen('uptime').read().strip()}")
    if args.json:
        write_rows(args.json, rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
