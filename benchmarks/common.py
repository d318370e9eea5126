"""Pieces the benchmark scripts share (imported by name: each script's folder is on sys.path)."""

from __future__ import annotations

import json
import os
from dataclasses import replace
from pathlib import Path


def sized_scene(scene, width: int):
    """``scene`` at ``width`` px, its height in proportion (at least 8 px)."""
    h = max(8, round(width * scene.image.height / scene.image.width))
    return replace(scene, image=replace(scene.image, width=width, height=h))


def write_rows(path: str | Path, rows: list) -> None:
    """The benchmark's rows and the load average at its end, as JSON."""
    Path(path).write_text(json.dumps({"rows": rows, "load_end": os.getloadavg()}, indent=1, default=float))
