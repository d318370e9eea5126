"""The measured variants' entries in the shared cache (:mod:`compare.core.diskcache`).

A variant whose scene, settings, reference pixels, code, packages and machine are unchanged
gives the same record, so a warm run copies it instead of re-rendering and re-timing it. An
entry holds ``image.exr``, ``maps.exr`` and the variant's ``summary.json`` record, which must
match the summary schema's ``variant`` definition (``compare/report/schema/summary.schema.json``)
to be trusted: a record that parses but is wrong (``{}``, a missing statistic) is re-measured
and replaced, and the new record says so in its ``notes``.
"""

from __future__ import annotations

import shutil
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from compare.core import diskcache as store_
from compare.core.errors import CacheError
from compare.core.fingerprint import closure_fingerprint
from compare.core.imageio import read_exr
from compare.core.provenance import machine, package_versions
from compare.core.records import BudgetTermRecord, VariantRecord, to_json
from compare.experiment.summary_file import load_schema

FILES = ("image.exr", "maps.exr")


#: The modules that measure a variant and shape its record: the variant cache key holds the
#: hash of their import closure (the renderers, the metrics, the record types, this module).
VARIANT_SOURCES = ("compare.experiment.tasks", "compare.experiment.variant_cache")


def code_fingerprint(root: Path | None = None) -> str:
    """sha256 of the import closure of :data:`VARIANT_SOURCES`, computed per call.

    Part of the variant cache key: any change to the code a variant's measurement runs
    invalidates every cached variant result (:func:`compare.core.fingerprint.closure_fingerprint`).
    """
    return closure_fingerprint(VARIANT_SOURCES, root)


def variant_cache_key(item: dict[str, Any]) -> str:
    """Content hash of everything that determines a variant's record: the scene, the variant's
    settings, the timing rounds, the reference's pixels and noise floor, the error budget's
    inputs (the ladder's ``model`` step and the scene's step terms), the source code, the
    package versions and the machine (timings are only valid on the machine that measured them)."""
    ref = item["reference"]
    parts = {"scene": repr(replace(item["scene"], source=None)), "variant": item["variant"].id,
             "settings": item["variant"].settings, "renderer": item["variant"].renderer,
             "warmup": item["warmup"], "repeats": item["repeats"], "code": item["code"],
             "packages": package_versions(), "machine": machine()}
    arrays = [np.asarray(ref.xyz, dtype=np.float32)]
    if ref.noise_floor is not None and ref.noise_floor.map is not None:
        arrays.append(np.asarray(ref.noise_floor.map, dtype=np.float32))
    # the error budget's inputs: the ladder's model step and the scene's links between steps
    model = item.get("model")
    parts["budget_inputs"] = {"model": model is not None,
                              "model_floor": model is not None and model.noise_floor is not None
                              and model.noise_floor.map is not None,
                              "step_sum": item.get("step_delta_e_sum") is not None}
    if model is not None:
        arrays.append(np.asarray(model.xyz, dtype=np.float32))
        if parts["budget_inputs"]["model_floor"]:
            arrays.append(np.asarray(model.noise_floor.map, dtype=np.float32))
        halves = [model.extras.get(k) for k in ("half_a_xyz", "half_b_xyz")]
        parts["budget_inputs"]["model_halves"] = all(h is not None for h in halves)
        if parts["budget_inputs"]["model_halves"]:
            arrays.extend(np.asarray(h, dtype=np.float32) for h in halves)
    if item.get("step_delta_e_sum") is not None:
        arrays.append(np.asarray(item["step_delta_e_sum"], dtype=np.float32))
    return store_.cache_key(parts, *arrays)


def record_schema() -> dict[str, Any]:
    """The summary schema's ``variant`` definition, as a schema of its own."""
    summary = load_schema()
    return {"$schema": summary.get("$schema"), "$defs": summary["$defs"], "$ref": "#/$defs/variant"}


def load(root: Path, key: str, vdir: Path) -> tuple[VariantRecord | None, str | None]:
    """Copy a cached variant's files into ``vdir`` and return ``(record, None)``.

    ``(None, None)`` when there is no entry; ``(None, why)`` when the entry cannot be trusted
    (:func:`compare.core.diskcache.read_entry`'s checks, or an EXR that does not read back): the caller
    re-measures and the new entry replaces it.
    """
    try:
        entry = store_.read_entry(Path(root), key, record_schema(), required_files=FILES)
        if entry is None:
            return None, None
        for name in FILES:
            read_exr(entry.files[name])           # raises CacheError when truncated or corrupt
        rec = VariantRecord(**entry.record)
        if isinstance(rec.budget, dict):
            rec = replace(rec, budget=BudgetTermRecord.from_json(rec.budget))
        if rec.heuristic_links is not None:
            rec = replace(rec, heuristic_links=[BudgetTermRecord.from_json(t) if isinstance(t, dict) else t
                                                for t in rec.heuristic_links])
    except CacheError as exc:
        return None, str(exc)
    except TypeError as exc:                      # the schema and the dataclass disagree: not trusted
        return None, f"{root}/{key}: record does not build a VariantRecord ({exc})"
    vdir.mkdir(parents=True, exist_ok=True)
    for name in FILES:
        shutil.copyfile(entry.files[name], vdir / name)
    return rec, None


def store(root: Path, key: str, vdir: Path, rec: VariantRecord) -> bool:
    """Store a variant's record and files as entry ``key`` (a complete entry or none)."""
    return store_.write_entry(Path(root), key, {name: vdir / name for name in FILES}, to_json(rec))
