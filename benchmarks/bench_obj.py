"""Time the OBJ reader on 1,000,000-triangle files, against the line-by-line reader it replaced.

Three files of one 708 x 707 height-field grid (500,556 vertices; its 499,142 quads, repeated
where needed to reach exactly 1,000,000 triangles), written the ways exporters write them:

* ``tri_smooth``: triangles ``f a b c`` inside ``s 1`` (no normals: one smoothing group);
* ``tri_normals``: triangles ``f a//a b//b c//c`` with one ``vn`` per vertex;
* ``quads_flat``: quads ``f a b c d`` with no ``s`` (flat: every face gets its own vertices,
  2,000,000 vertices).

Timed: :func:`compare.scene.meshfile.read_mesh_file` (read from disk, parse, split the vertices,
fan-triangulate, check indices and finiteness), one warm-up call, then the median and min-max of
``--repeats`` calls; and, once per file, the pure-Python line loop of the previous reader
(``--old``, kept here as ``old_read_obj`` so the ratio is measured in the same run). The load
average is printed: the machine is shared, so wall times are upper bounds.

Usage: ``python benchmarks/bench_obj.py [--repeats 5] [--old] [--json out.json]``
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from compare.scene.meshfile import read_mesh_file

NX, NY = 708, 707          # 707 x 706 quads: just under 1,000,000 triangles, topped up in write_files


def _grid(nx: int, ny: int) -> tuple[np.ndarray, np.ndarray]:
    """Positions (nx*ny, 3) of a height field and its quads (Q, 4), 1-based, counter-clockwise."""
    x, y = np.meshgrid(np.linspace(-1, 1, nx), np.linspace(-1, 1, ny))
    z = 0.1 * np.sin(4 * x) * np.cos(3 * y)
    pos = np.stack([x.ravel(), y.ravel(), z.ravel()], 1)
    i = np.arange(nx * ny).reshape(ny, nx)
    quads = np.stack([i[:-1, :-1], i[:-1, 1:], i[1:, 1:], i[1:, :-1]], -1).reshape(-1, 4) + 1
    return pos, quads


def _lines(prefix: str, rows: np.ndarray, fmt: str) -> str:
    return "\n".join(prefix + " " + (fmt % tuple(r)) for r in rows.tolist()) + "\n"


def write_files(folder: Path) -> dict[str, Path]:
    """The three test files (see the module notes); 1,000,000 triangles each."""
    pos, quads = _grid(NX, NY)
    # 707 x 706 quads = 499,142 quads; pad with triangles to exactly 1,000,000 triangles
    tris = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
    tris = np.concatenate([tris, tris[: 1_000_000 - len(tris)]])
    v = _lines("v", pos, "%.6f %.6f %.6f")
    out = {}
    out["tri_smooth"] = folder / "tri_smooth.obj"
    out["tri_smooth"].write_text(v + "s 1\n" + _lines("f", tris, "%d %d %d"))
    n = np.tile([0.0, 0.0, 1.0], (len(pos), 1))
    out["tri_normals"] = folder / "tri_normals.obj"
    out["tri_normals"].write_text(v + _lines("vn", n, "%.3f %.3f %.3f")
                                  + _lines("f", np.repeat(tris, 2, axis=1), "%d//%d %d//%d %d//%d"))
    q = np.concatenate([quads, quads[: 500_000 - len(quads)]])
    out["quads_flat"] = folder / "quads_flat.obj"
    out["quads_flat"].write_text(v + _lines("f", q, "%d %d %d %d"))
    return out


def old_read_obj(data: bytes):
    """The previous reader: one Python loop over the lines (kept for the ratio)."""
    text = data.decode("utf-8")
    vs, vns, corners = [], [], []
    for line in text.splitlines():
        parts = line.split("#", 1)[0].split()
        if not parts:
            continue
        if parts[0] == "v":
            vs.append([float(x) for x in parts[1:4]])
        elif parts[0] == "vn":
            vns.append([float(x) for x in parts[1:4]])
        elif parts[0] == "f":
            poly = []
            for tok in parts[1:]:
                fields = tok.split("/")
                vi = int(fields[0])
                ni = int(fields[2]) if len(fields) >= 3 and fields[2] else None
                vi = vi - 1 if vi > 0 else len(vs) + vi
                if ni is not None:
                    ni = ni - 1 if ni > 0 else len(vns) + ni
                poly.append((vi, ni))
            corners.append(poly)
    return np.asarray(vs), [len(p) for p in corners]


def _time(fn, repeats: int) -> list[float]:
    fn()                                              # warm-up
    out = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--old", action="store_true", help="also time the previous line-loop reader once")
    ap.add_argument("--json", type=Path)
    a = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, path in write_files(Path(tmp)).items():
            md = read_mesh_file(path)
            times = _time(lambda p=path: read_mesh_file(p), a.repeats)
            row = {"file": name, "triangles": len(md.faces), "vertices": len(md.positions),
                   "mb": path.stat().st_size / 1e6, "median_s": statistics.median(times),
                   "min_s": min(times), "max_s": max(times), "load": os.getloadavg()[0]}
            if a.old:
                t = time.perf_counter()
                old_read_obj(path.read_bytes())
                row["old_s"] = time.perf_counter() - t
            rows.append(row)
    print("| file | triangles | vertices | MB | median s (min-max) | old line loop s | load avg |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        old = f"{r['old_s']:.2f}" if "old_s" in r else "-"
        print(f"| {r['file']} | {r['triangles']:,} | {r['vertices']:,} | {r['mb']:.1f} | "
              f"{r['median_s']:.2f} ({r['min_s']:.2f}-{r['max_s']:.2f}) | {old} | {r['load']:.1f} |")
    if a.json:
        a.json.write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
