"""On-disk cache of measured variants: a variant's record and its two EXRs, keyed by content.

A variant whose scene, settings, reference pixels, code, packages and machine are unchanged
gives the same record, so a warm run copies it instead of re-rendering and re-timing it. An
entry is a directory ``<key>/`` holding ``record.json``, ``image.exr`` and ``maps.exr``, written
into a temporary sibling and renamed, so an entry is complete or absent.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import uuid
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from compare.jsonutil import canonical_json
from compare.provenance import machine, package_versions
from compare.records import VariantRecord, to_json


def code_fingerprint() -> str:
    """sha256 of every ``compare/**/*.py`` source file (path and content), computed per call.

    Part of the variant cache key: any change to the renderers, metrics or this runner
    invalidates every cached variant result.
    """
    from compare.fingerprint import source_fingerprint
    return source_fingerprint()


def variant_cache_key(item: dict[str, Any]) -> str:
    """Content hash of everything that determines a variant's record: the scene, the variant's
    settings, the timing rounds, the reference's pixels and noise floor, the source code, the
    package versions and the machine (timings are only valid on the machine that measured them)."""
    ref = item["reference"]
    h = hashlib.sha256()
    parts = {"scene": repr(replace(item["scene"], source=None)), "variant": item["variant"].id,
             "settings": item["variant"].settings, "renderer": item["variant"].renderer,
             "warmup": item["warmup"], "repeats": item["repeats"], "code": item["code"],
             "packages": package_versions(), "machine": machine()}
    h.update(canonical_json(parts).encode())
    h.update(np.ascontiguousarray(ref.xyz, dtype=np.float32).tobytes())
    if ref.noise_floor is not None and ref.noise_floor.map is not None:
        h.update(np.ascontiguousarray(ref.noise_floor.map, dtype=np.float32).tobytes())
    return h.hexdigest()[:32]


def load(cdir: Path, vdir: Path) -> VariantRecord | None:
    """Copy a cached variant's files into ``vdir`` and return its record, or None if absent or
    damaged (a damaged entry is re-measured and overwritten, never trusted)."""
    from compare.errors import CacheError
    from compare.imageio import read_exr
    try:
        rec = VariantRecord(**json.loads((cdir / "record.json").read_text()))
        for name in ("image.exr", "maps.exr"):
            read_exr(cdir / name)               # raises CacheError when truncated or corrupt
    except (OSError, ValueError, TypeError, CacheError):
        # TypeError: a record.json whose keys are not VariantRecord's fields
        return None
    vdir.mkdir(parents=True, exist_ok=True)
    for name in ("image.exr", "maps.exr"):
        shutil.copyfile(cdir / name, vdir / name)
    return rec


def store(cdir: Path, vdir: Path, rec: VariantRecord) -> None:
    """Store a variant's record and files under ``cdir`` atomically (a complete entry or none)."""
    tmp = cdir.parent / f".tmp-{cdir.name}-{os.getpid()}-{uuid.uuid4().hex[:8]}"
    try:
        tmp.mkdir(parents=True)
        for name in ("image.exr", "maps.exr"):
            shutil.copyfile(vdir / name, tmp / name)
        (tmp / "record.json").write_text(json.dumps(to_json(rec), allow_nan=False))
        if cdir.exists():
            shutil.rmtree(cdir, ignore_errors=True)
        os.rename(tmp, cdir)
    except OSError:
        shutil.rmtree(tmp, ignore_errors=True)   # the cache is an optimisation: never fatal
