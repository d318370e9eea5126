"""The reference renders' entries in the shared cache (:mod:`compare.core.diskcache`).

The key (:func:`cache_key`) is built by :func:`compare.reference.render_reference` from
everything that changes the image: the scene (every field of the dataclass, mesh contents via
the translated plan's array hashes), ``TRANSLATION_VERSION``, the source of the code that makes
the image, the variant, the requested spp / noise target / budgets, the seed, the Mitsuba and
Dr.Jit versions.

An entry holds ``image.exr`` (channels X, Y, Z of the estimate, A.X.. and B.X.. of the halves,
object_id, noise) and a record (:data:`RECORD_SCHEMA`: wall time, settings, spp, variant,
integrator, left-out features, extras, noise floor). :func:`load` raises
:class:`~compare.core.errors.CacheError` for an entry that fails any check of
:func:`compare.core.diskcache.read_entry` or whose image lacks a channel or has a non-integral
object_id; the caller re-renders and overwrites it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from compare.core import diskcache as store_
from compare.core.colour import xyz_to_linear_srgb
from compare.core.diskcache import default_cache_dir
from compare.core.errors import CacheError
from compare.core.imageio import read_exr, write_exr
from compare.core.jsonutil import jsonable
from compare.core.result import NoiseFloor, RenderResult

__all__ = ["RECORD_SCHEMA", "cache_key", "default_cache_dir", "load", "store"]

IMAGE = "image.exr"

_NUMBER = {"type": "number"}
RECORD_SCHEMA: dict[str, Any] = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "type": "object",
    "required": ["wall_s", "settings", "spp", "variant", "integrator", "left_out", "extras", "noise_floor"],
    "properties": {
        "wall_s": {"type": "number", "minimum": 0},
        "settings": {"type": "object"},
        "spp": {"type": "integer", "minimum": 1},
        "variant": {"type": "string", "minLength": 1},
        "integrator": {"type": "string", "minLength": 1},
        "left_out": {"type": "object", "additionalProperties": {"type": "string"}},
        "extras": {"type": "object"},
        "noise_floor": {"oneOf": [{"type": "null"},
                                  {"type": "object", "required": ["mean", "p95"],
                                   "properties": {"mean": _NUMBER, "p95": _NUMBER}}]},
    },
}


def cache_key(parts: dict[str, Any]) -> str:
    """SHA-256 hex of the canonical JSON of ``parts`` (:func:`compare.core.diskcache.cache_key`)."""
    return store_.cache_key(parts)


def store(cache_dir: Path, key: str, result: RenderResult) -> bool:
    """Write ``result`` as entry ``key`` (atomically: a complete entry or none)."""

    ch = {c: result.xyz[..., i] for i, c in enumerate("XYZ")}
    for name, pre in (("half_a_xyz", "A"), ("half_b_xyz", "B")):
        h = result.extras.get(name)
        if h is not None:
            ch.update({f"{pre}.{c}": h[..., i] for i, c in enumerate("XYZ")})
    ch["object_id"] = result.object_id.astype(np.float32)
    if result.noise_floor is not None and result.noise_floor.map is not None:
        ch["noise"] = result.noise_floor.map
    extras = {k: v for k, v in result.extras.items() if k not in ("half_a_xyz", "half_b_xyz")}
    record = {
        "wall_s": result.wall_s, "settings": jsonable(result.settings, arrays="list", nonfinite="keep"), "spp": result.spp,
        "variant": result.variant, "integrator": result.integrator, "left_out": result.left_out,
        "extras": jsonable(extras, arrays="list", nonfinite="keep"),
        "noise_floor": None if result.noise_floor is None else
        {"mean": result.noise_floor.mean, "p95": result.noise_floor.p95},
    }
    return store_.write_entry(Path(cache_dir), key, {IMAGE: lambda p: write_exr(p, ch, {"compare_key": key})},
                              record)


def load(cache_dir: Path, key: str) -> RenderResult | None:
    """The cached result, None if absent; :class:`CacheError` if the entry cannot be trusted."""

    entry = store_.read_entry(Path(cache_dir), key, RECORD_SCHEMA, required_files=(IMAGE,))
    if entry is None:
        return None
    exr, meta = entry.files[IMAGE], entry.record
    ch, _ = read_exr(exr)
    try:
        xyz = np.stack([ch[c] for c in "XYZ"], axis=-1)
        oid = ch["object_id"]
    except KeyError as exc:
        raise CacheError(f"{exr}: cache image lacks channel {exc}") from exc
    if not np.all(np.isfinite(oid)) or np.any(oid != np.round(oid)):
        raise CacheError(f"{exr}: object_id channel is not integral")
    extras = dict(meta["extras"])
    for pre, name in (("A", "half_a_xyz"), ("B", "half_b_xyz")):
        if f"{pre}.X" in ch:
            extras[name] = np.stack([ch[f"{pre}.{c}"] for c in "XYZ"], axis=-1)
    extras["cache"] = {"hit": True, "key": key, "path": str(exr)}
    nf = meta["noise_floor"]
    noise = None if nf is None else NoiseFloor(float(nf["mean"]), float(nf["p95"]), ch.get("noise"))
    return RenderResult(
        framebuffer=xyz_to_linear_srgb(xyz).astype(np.float32), object_id=oid.astype(np.int32),
        xyz=xyz.astype(np.float32), wall_s=float(meta["wall_s"]), settings=meta["settings"],
        renderer="reference", spp=meta["spp"], noise_floor=noise, variant=meta["variant"],
        integrator=meta["integrator"], left_out=dict(meta["left_out"]), extras=extras)
