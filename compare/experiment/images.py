"""The EXR files of a run: the metadata every image carries, and the two writers.

Each image of a report is an EXR with its linear sRGB as channels ``R, G, B`` and the standard
``chromaticities`` attribute (BT.709 primaries, D65 white), so any EXR viewer shows the right
colours (or its per-pixel maps), and ``compare:*`` header attributes naming the scene, what the
image is and the schema version, so a file taken out of its report still says where it came from.
The report writes a PNG beside each (:func:`compare.report.page.write_report`).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from compare.core.colour import xyz_to_linear_srgb
from compare.core.imageio import SRGB_CHROMATICITIES, write_exr
from compare.core.jsonutil import jsonable
from compare.experiment.summary_file import SCHEMA_VERSION


def image_meta(scene_name: str, what: str, **extra: Any) -> dict[str, str]:
    m = {"compare:scene": scene_name, "compare:image": what,
         "compare:schema_version": str(SCHEMA_VERSION)}
    m.update({f"compare:{k}": v if isinstance(v, str) else json.dumps(jsonable(v)) for k, v in extra.items()})
    return m


def write_image(path: Path, result, meta: dict[str, str], with_id: bool = False) -> None:
    """``result``'s image as an EXR at ``path``: linear sRGB, unclamped float32 (out-of-gamut
    values stay negative, highlights above 1), converted from its XYZ with the colour seam's matrix."""
    xyz = np.asarray(result.xyz, dtype=np.float64)
    rgb = xyz_to_linear_srgb(xyz).astype(np.float32)
    ch = {"R": rgb[..., 0], "G": rgb[..., 1], "B": rgb[..., 2]}
    if with_id:
        ch["object_id"] = np.asarray(result.object_id, dtype=np.float32)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_exr(path, ch, {**meta, "chromaticities": SRGB_CHROMATICITIES})


def write_maps(path: Path, maps: dict[str, np.ndarray], meta: dict[str, str]) -> None:
    from compare.core.imageio import write_exr
    ch = {k: np.asarray(v, dtype=np.float32) for k, v in maps.items()
          if isinstance(v, np.ndarray) and v.ndim == 2}
    path.parent.mkdir(parents=True, exist_ok=True)
    write_exr(path, ch, meta)
