"""The EXR files of a run: the metadata every image carries, and the two writers.

Each image of a report is an EXR with its XYZ (or its per-pixel maps) and ``compare:*``
header attributes naming the scene, what the image is and the schema version, so a file taken
out of its report still says where it came from.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from compare.core.jsonutil import jsonable
from compare.experiment.summary_file import SCHEMA_VERSION


def image_meta(scene_name: str, what: str, **extra: Any) -> dict[str, str]:
    m = {"compare:scene": scene_name, "compare:image": what,
         "compare:schema_version": str(SCHEMA_VERSION)}
    m.update({f"compare:{k}": v if isinstance(v, str) else json.dumps(jsonable(v)) for k, v in extra.items()})
    return m


def write_image(path: Path, result, meta: dict[str, str], with_id: bool = False) -> None:
    from compare.core.imageio import write_exr
    xyz = np.asarray(result.xyz, dtype=np.float32)
    ch = {"X": xyz[..., 0], "Y": xyz[..., 1], "Z": xyz[..., 2]}
    if with_id:
        ch["object_id"] = np.asarray(result.object_id, dtype=np.float32)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_exr(path, ch, meta)


def write_maps(path: Path, maps: dict[str, np.ndarray], meta: dict[str, str]) -> None:
    from compare.core.imageio import write_exr
    ch = {k: np.asarray(v, dtype=np.float32) for k, v in maps.items()
          if isinstance(v, np.ndarray) and v.ndim == 2}
    path.parent.mkdir(parents=True, exist_ok=True)
    write_exr(path, ch, meta)
