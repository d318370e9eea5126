"""On-disk cache of reference renders: float32 EXR + JSON sidecar, keyed by a content hash.

The key is the SHA-256 of a canonical JSON of everything that changes the image: the scene
(every field of the dataclass, including file contents of meshes via the translated plan's
array hashes), :data:`~compare.reference.translate.TRANSLATION_VERSION`, the variant, the
requested spp / noise target / budgets, the seed, the Mitsuba and Dr.Jit versions.

An entry is ``<key>.exr`` (channels X, Y, Z of the estimate, A.X.. and B.X.. of the halves,
object_id, noise) plus ``<key>.json`` (metadata and the SHA-256 of the EXR bytes). Both are
written atomically (temporary file + rename, :mod:`compare.imageio`), the JSON last, so an entry
without its JSON, with a JSON that does not parse, with an EXR whose bytes do not match the
recorded hash, or with an unreadable EXR is **corrupt**: :func:`load` raises
:class:`~compare.errors.CacheError` and the caller re-renders (and overwrites it).
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from compare.errors import CacheError
from compare.jsonutil import content_hash, jsonable
from compare.result import NoiseFloor, RenderResult

CACHE_FORMAT = 1


def default_cache_dir() -> Path:
    """``$COMPARE_CACHE_DIR`` or ``~/.cache/compare-shading``."""
    env = os.environ.get("COMPARE_CACHE_DIR")
    return Path(env) if env else Path.home() / ".cache" / "compare-shading"


def cache_key(parts: dict[str, Any]) -> str:
    """SHA-256 hex of the canonical JSON of ``parts`` (dataclasses, paths, arrays allowed)."""
    return content_hash(parts)


def _paths(cache_dir: Path, key: str) -> tuple[Path, Path]:
    return cache_dir / f"{key}.exr", cache_dir / f"{key}.json"


def store(cache_dir: Path, key: str, result: RenderResult) -> None:
    """Write ``result`` atomically (EXR first, then the JSON that vouches for it)."""
    from compare.imageio import atomic_write_text, write_exr
    exr, side = _paths(Path(cache_dir), key)
    ch = {c: result.xyz[..., i] for i, c in enumerate("XYZ")}
    for name in ("half_a_xyz", "half_b_xyz"):
        h = result.extras.get(name)
        if h is not None:
            pre = "A" if name == "half_a_xyz" else "B"
            ch.update({f"{pre}.{c}": h[..., i] for i, c in enumerate("XYZ")})
    ch["object_id"] = result.object_id.astype(np.float32)
    if result.noise_floor is not None and result.noise_floor.map is not None:
        ch["noise"] = result.noise_floor.map
    write_exr(exr, ch, {"compare_key": key})
    digest = hashlib.sha256(exr.read_bytes()).hexdigest()
    extras = {k: v for k, v in result.extras.items() if k not in ("half_a_xyz", "half_b_xyz")}
    meta = {
        "format": CACHE_FORMAT, "key": key, "exr_sha256": digest,
        "wall_s": result.wall_s, "settings": jsonable(result.settings, arrays="list", nonfinite="keep"), "spp": result.spp,
        "variant": result.variant, "integrator": result.integrator,
        "left_out": result.left_out, "extras": jsonable(extras, arrays="list", nonfinite="keep"),
        "noise_floor": None if result.noise_floor is None else
        {"mean": result.noise_floor.mean, "p95": result.noise_floor.p95},
    }
    atomic_write_text(side, json.dumps(meta, indent=1, allow_nan=True))


def load(cache_dir: Path, key: str) -> RenderResult | None:
    """The cached result, None if absent; :class:`CacheError` if the entry is corrupt."""
    from compare.colour import xyz_to_linear_srgb
    from compare.imageio import read_exr
    exr, side = _paths(Path(cache_dir), key)
    if not exr.exists() and not side.exists():
        return None
    if not side.exists():
        raise CacheError(f"{exr}: cache entry has no sidecar {side.name} (interrupted write)")
    try:
        meta = json.loads(side.read_text())
    except (OSError, ValueError) as exc:
        raise CacheError(f"{side}: unreadable cache sidecar ({exc})") from exc
    if not isinstance(meta, dict) or meta.get("format") != CACHE_FORMAT or meta.get("key") != key:
        raise CacheError(f"{side}: cache sidecar has the wrong format or key")
    try:
        data = exr.read_bytes()
    except OSError as exc:
        raise CacheError(f"{exr}: missing cache image ({exc})") from exc
    if hashlib.sha256(data).hexdigest() != meta.get("exr_sha256"):
        raise CacheError(f"{exr}: cache image does not match its recorded SHA-256 (truncated or altered)")
    ch, _ = read_exr(exr)
    try:
        xyz = np.stack([ch[c] for c in "XYZ"], axis=-1)
        oid = ch["object_id"]
    except KeyError as exc:
        raise CacheError(f"{exr}: cache image lacks channel {exc}") from exc
    if not np.all(np.isfinite(oid)) or np.any(oid != np.round(oid)):
        raise CacheError(f"{exr}: object_id channel is not integral")
    extras = dict(meta.get("extras") or {})
    for pre, name in (("A", "half_a_xyz"), ("B", "half_b_xyz")):
        if f"{pre}.X" in ch:
            extras[name] = np.stack([ch[f"{pre}.{c}"] for c in "XYZ"], axis=-1)
    extras["cache"] = {"hit": True, "key": key, "path": str(exr)}
    nf = meta.get("noise_floor")
    noise = None if nf is None else NoiseFloor(float(nf["mean"]), float(nf["p95"]), ch.get("noise"))
    return RenderResult(
        framebuffer=xyz_to_linear_srgb(xyz).astype(np.float32), object_id=oid.astype(np.int32),
        xyz=xyz.astype(np.float32), wall_s=float(meta["wall_s"]), settings=meta["settings"],
        renderer="reference", spp=meta["spp"], noise_floor=noise, variant=meta["variant"],
        integrator=meta["integrator"], left_out=dict(meta["left_out"]), extras=extras)
