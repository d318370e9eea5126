"""``run_scenes``: the only orchestrator of a report run (DESIGN.md §7-§8).

For each scene: load and validate (all scenes first, so a bad file fails before any render), the
converged reference (cached on disk by :mod:`compare.reference`), the reference at increasing spp
(its convergence curve, each level with its own seed), every heuristic variant of the sweep
timed with warm-up and repeats and compared with the converged reference, the optional OpenGL
variant, and the encoding study. Everything is written into a staging directory next to
``out_dir`` which replaces ``out_dir`` only when the whole run has succeeded
(:func:`publish_dir`); an exception or Ctrl-C removes the staging directory and leaves the
previous report untouched.
"""

from __future__ import annotations

import json
import os
import shutil
import sys
import time
import uuid
from collections.abc import Iterable
from dataclasses import asdict, is_dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from compare.errors import CompareError, InputError
from compare.experiment import record
from compare.experiment.plan import ExperimentSettings, plan_scene, quick_scene, reference_levels
from compare.timing import time_call

#: Prefixes of the sibling directories used by :func:`publish_dir` (hidden, never a report).
STAGING_PREFIX = ".staging-"
OLD_PREFIX = ".old-"


# --------------------------------------------------------------------- directory swap

def staging_dir(out_dir: Path) -> Path:
    """A fresh, empty sibling of ``out_dir`` (same file system, so renames are atomic)."""
    out_dir = Path(out_dir)
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    tmp = out_dir.parent / f"{STAGING_PREFIX}{out_dir.name}-{os.getpid()}-{uuid.uuid4().hex[:8]}"
    tmp.mkdir()
    return tmp


def publish_dir(tmp: Path, out_dir: Path) -> None:
    """Swap the finished ``tmp`` in as ``out_dir``.

    ``os.replace`` cannot replace a non-empty directory, so: rename the old report to a hidden
    sibling, rename ``tmp`` to ``out_dir``, then delete the old one. Each rename is atomic; a
    reader sees either the old report or the new one, except in the instant between the two
    renames, where ``out_dir`` is absent (never half written). :func:`recover_dir` puts the old
    report back if a crash happened in that instant.
    """
    tmp, out_dir = Path(tmp), Path(out_dir)
    old = None
    if out_dir.exists() or out_dir.is_symlink():
        old = out_dir.parent / f"{OLD_PREFIX}{out_dir.name}-{os.getpid()}-{uuid.uuid4().hex[:8]}"
        os.rename(out_dir, old)
    try:
        os.rename(tmp, out_dir)
    except BaseException:
        if old is not None:
            os.rename(old, out_dir)
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def recover_dir(out_dir: Path) -> None:
    """Restore ``out_dir`` from a hidden old copy left by a crash inside :func:`publish_dir`,
    and remove stale staging directories of dead runs."""
    out_dir = Path(out_dir)
    parent = out_dir.parent
    if not parent.is_dir():
        return
    olds = sorted(parent.glob(f"{OLD_PREFIX}{out_dir.name}-*"), key=lambda p: p.stat().st_mtime)
    if not out_dir.exists() and olds:
        os.rename(olds.pop(), out_dir)
    for p in olds:
        shutil.rmtree(p, ignore_errors=True)
    for p in parent.glob(f"{STAGING_PREFIX}{out_dir.name}-*"):
        pid = p.name[len(STAGING_PREFIX) + len(out_dir.name) + 1:].split("-")[0]
        if pid.isdigit() and not _alive(int(pid)):
            shutil.rmtree(p, ignore_errors=True)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


# --------------------------------------------------------------------- JSON helpers

def jsonable(x: Any) -> Any:
    """Plain-JSON form of stats/banding records: numpy scalars to Python, arrays dropped.

    Non-finite floats become ``None`` (JSON has no NaN); they are never silently turned into
    numbers.
    """
    if hasattr(x, "as_dict") and not isinstance(x, type):
        x = x.as_dict()
    elif is_dataclass(x) and not isinstance(x, type):
        x = {k: v for k, v in asdict(x).items()}
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items() if not isinstance(v, np.ndarray)}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return None
    if isinstance(x, (np.bool_, bool)):
        return bool(x)
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        v = float(x)
        return v if np.isfinite(v) else None
    if isinstance(x, Path):
        return str(x)
    return x


def _meta(scene_name: str, what: str, **extra: Any) -> dict[str, str]:
    m = {"compare:scene": scene_name, "compare:image": what,
         "compare:schema_version": str(record.SCHEMA_VERSION)}
    m.update({f"compare:{k}": v if isinstance(v, str) else json.dumps(jsonable(v)) for k, v in extra.items()})
    return m


def _write_image(path: Path, result, meta: dict[str, str], with_id: bool = False) -> None:
    from compare.imageio import write_exr
    xyz = np.asarray(result.xyz, dtype=np.float32)
    ch = {"X": xyz[..., 0], "Y": xyz[..., 1], "Z": xyz[..., 2]}
    if with_id:
        ch["object_id"] = np.asarray(result.object_id, dtype=np.float32)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_exr(path, ch, meta)


def _write_maps(path: Path, maps: dict[str, np.ndarray], meta: dict[str, str]) -> None:
    from compare.imageio import write_exr
    ch = {k: np.asarray(v, dtype=np.float32) for k, v in maps.items()
          if isinstance(v, np.ndarray) and v.ndim == 2}
    path.parent.mkdir(parents=True, exist_ok=True)
    write_exr(path, ch, meta)


# --------------------------------------------------------------------- comparison record

def normalise_stats(stats: Any) -> dict[str, dict[str, Any]]:
    """Mask -> pooled statistics in the summary's flat form.

    :meth:`compare.metrics.pooling.PooledStats.as_dict` nests the noise floor and the
    "resolved" flags per statistic; the summary keeps them flat (``noise_floor_mean``,
    ``noise_floor_p95``, ``resolved`` = the mean is above its floor) and renames
    ``frac_above_2.3`` to ``frac_above_2_3`` (a dot in a key breaks JSON-path tools).
    """
    out: dict[str, dict[str, Any]] = {}
    for mask, st in (jsonable(stats) or {}).items():
        if not isinstance(st, dict):
            continue
        d = {str(k).replace(".", "_"): v for k, v in st.items() if not isinstance(v, dict)}
        floor = st.get("noise_floor")
        if isinstance(floor, dict):
            d["noise_floor_mean"] = floor.get("mean")
            d["noise_floor_p95"] = floor.get("p95")
        res = st.get("resolved")
        if isinstance(res, dict):
            d["resolved"] = res.get("mean")
            d["resolved_stats"] = {str(k).replace(".", "_"): v for k, v in res.items()}
        out[str(mask)] = d
    return out


def comparison_record(cmp) -> dict[str, Any]:
    """The JSON part of a :class:`compare.metrics.Comparison`: stats per mask, ΔL/ΔC/ΔH split,
    FLIP mean, banding summary (see docs/report.md)."""
    d = cmp.as_dict() if hasattr(cmp, "as_dict") else {}
    maps = cmp.maps
    out: dict[str, Any] = {"stats": normalise_stats(cmp.stats)}
    split = d.get("split")
    st_all = out["stats"].get("all") or {}
    if split is None and "mean_abs_dL" in st_all:
        split = {k: st_all.get(f"mean_abs_{k}") for k in ("dL", "dC", "dH")}
    if split is None:
        # mean absolute lightness/chroma/hue terms over the finite pixels of the whole image
        split = {}
        for k in ("dL", "dC", "dH"):
            if k in maps:
                v = np.abs(np.asarray(maps[k], dtype=np.float64))
                v = v[np.isfinite(v)]
                split[k] = float(v.mean()) if v.size else None
    out["split"] = jsonable(split)
    flip = d.get("flip_mean")
    if flip is None and isinstance(d.get("flip"), dict):
        flip = d["flip"].get("mean")
    if flip is None and "flip" in maps:
        f = np.asarray(maps["flip"], dtype=np.float64)
        f = f[np.isfinite(f)]
        flip = float(f.mean()) if f.size else None
    out["flip_mean"] = jsonable(flip)
    banding = d.get("banding", getattr(cmp, "banding", None))
    out["banding"] = jsonable(banding) if banding is not None else None
    for key in ("gamut", "non_finite", "notes", "referred", "method"):
        if key in d:
            out[key] = jsonable(d[key])
    return out


def run_encoding_study(ref, *, seed: int, left_out: dict[str, str]) -> dict[str, Any]:
    """:func:`compare.metrics.encoding_study` of the converged reference, in the summary's form.

    The reference's linear sRGB is quantized by each framebuffer encoding and compared with
    itself: the error and banding the encoding alone causes (DESIGN.md §6).
    """
    from compare.metrics import encoding_study
    try:
        figs = encoding_study(np.asarray(ref.framebuffer, dtype=np.float64), seed=seed)
    except InputError as exc:          # e.g. a non-finite reference: recorded, not repaired
        left_out["encoding_study"] = str(exc)
        return {"encodings": {}, "seed": seed}
    enc = {}
    for name, f in figs.items():
        d = f.as_dict()
        enc[name] = {"bits": d["bits"], "curve": d["curve"], "dither": d["dither"],
                     "stats": normalise_stats({"all": d["delta_e"]}), "banding": jsonable(d["banding"])}
    return {"encodings": enc, "seed": seed}


# --------------------------------------------------------------------- variant result cache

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
    import hashlib
    ref = item["reference"]
    h = hashlib.sha256()
    parts = {"scene": repr(replace(item["scene"], source=None)), "variant": item["variant"].id,
             "settings": item["variant"].settings, "renderer": item["variant"].renderer,
             "warmup": item["warmup"], "repeats": item["repeats"], "code": item["code"],
             "packages": record.package_versions(), "machine": record.machine()}
    h.update(json.dumps(parts, sort_keys=True, default=str).encode())
    h.update(np.ascontiguousarray(ref.xyz, dtype=np.float32).tobytes())
    if ref.noise_floor is not None and ref.noise_floor.map is not None:
        h.update(np.ascontiguousarray(ref.noise_floor.map, dtype=np.float32).tobytes())
    return h.hexdigest()[:32]


def _cache_load(cdir: Path, vdir: Path) -> dict[str, Any] | None:
    """Copy a cached variant's files into ``vdir`` and return its record, or None if absent or
    damaged (a damaged entry is re-measured and overwritten, never trusted)."""
    from compare.errors import CacheError
    from compare.imageio import read_exr
    try:
        rec = json.loads((cdir / "record.json").read_text())
        for name in ("image.exr", "maps.exr"):
            read_exr(cdir / name)               # raises CacheError when truncated or corrupt
    except (OSError, ValueError, CacheError):
        return None
    vdir.mkdir(parents=True, exist_ok=True)
    for name in ("image.exr", "maps.exr"):
        shutil.copyfile(cdir / name, vdir / name)
    return rec


def _cache_store(cdir: Path, vdir: Path, rec: dict[str, Any]) -> None:
    """Store a variant's record and files under ``cdir`` atomically (a complete entry or none)."""
    tmp = cdir.parent / f".tmp-{cdir.name}-{os.getpid()}-{uuid.uuid4().hex[:8]}"
    try:
        tmp.mkdir(parents=True)
        for name in ("image.exr", "maps.exr"):
            shutil.copyfile(vdir / name, tmp / name)
        (tmp / "record.json").write_text(json.dumps(rec, allow_nan=False))
        if cdir.exists():
            shutil.rmtree(cdir, ignore_errors=True)
        os.rename(tmp, cdir)
    except OSError:
        shutil.rmtree(tmp, ignore_errors=True)   # the cache is an optimisation: never fatal


# --------------------------------------------------------------------- per-variant task

def variant_task(item: dict[str, Any]) -> dict[str, Any]:
    """Render, time and compare one variant; write its EXRs. Module level: picklable for Dask.

    ``item`` holds ``scene``, ``variant`` (:class:`Variant`), ``reference`` (RenderResult),
    ``warmup``, ``repeats``, ``dir`` (the scene's output directory), ``rel`` (its path
    relative to the report root), ``cache_dir`` (variant cache root, or None) and ``code``
    (:func:`code_fingerprint`). Returns the variant's ``summary.json`` record, or
    ``{"id", "renderer", "unavailable": reason}`` when the GL stack is missing, or
    ``{"id", "renderer", "failed": message}`` when the renderer refuses the settings.
    """
    from compare.metrics import compare_images

    scene, v, reference = item["scene"], item["variant"], item["reference"]
    vdir, rel = Path(item["dir"]) / v.id, f"{item['rel']}/{v.id}"
    cdir = None
    if item.get("cache_dir"):
        cdir = Path(item["cache_dir"]) / variant_cache_key(item)
        rec = _cache_load(cdir, vdir)
        if rec is not None:
            rec["cached"] = True
            rec["files"] = {"image": f"{rel}/image.exr", "delta_e": f"{rel}/maps.exr"}
            return rec
    if v.renderer == "gl":
        try:
            from compare.gl import render_gl
            fn = lambda: render_gl(scene, **v.settings)
            timing = time_call(fn, warmup=item["warmup"], repeats=item["repeats"])
        except (ImportError, CompareError, OSError) as exc:
            return {"id": v.id, "renderer": v.renderer, "unavailable": f"{type(exc).__name__}: {exc}"}
    else:
        from compare.heuristic import render_heuristic
        fn = lambda: render_heuristic(scene, **v.settings)
        try:
            timing = time_call(fn, warmup=item["warmup"], repeats=item["repeats"])
        except CompareError as exc:
            # a setting the renderer rejects (e.g. a sweep value outside its range): the
            # variant is reported as failed with the renderer's message; the run goes on
            return {"id": v.id, "renderer": v.renderer, "failed": f"{type(exc).__name__}: {exc}"}
    result = timing.result
    cmp = compare_images(reference, result, noise_floor=reference.noise_floor)
    meta = _meta(scene.name, "variant", variant=v.id, renderer=v.renderer, settings=v.settings,
                 wall_s=timing.median_s)
    _write_image(vdir / "image.exr", result, meta)
    _write_maps(vdir / "maps.exr", cmp.maps, meta)
    # the renderer's own compile time is paid by the first call (later calls hit its kernel cache)
    first = timing.first_result
    compile_s = first.extras.get("compile_s") if isinstance(getattr(first, "extras", None), dict) else None
    steady = result.extras.get("compile_s") if isinstance(result.extras, dict) else None
    rec = {"id": v.id, "renderer": v.renderer, "settings": {**v.settings, **{f"effective_{k}": x
                                                                              for k, x in v.label.items()}},
           "wall_s": timing.median_s, "wall_s_iqr": timing.iqr_s, "wall_s_min": timing.min_s,
           "wall_s_max": timing.max_s, "samples_s": list(timing.samples),
           "first_call_s": timing.first_call_s,
           "compile_s": float(compile_s) if compile_s is not None else timing.compile_estimate_s,
           "compile_s_source": "renderer" if compile_s is not None else "first_call_minus_median",
           "compile_s_last_call": float(steady) if steady is not None else None,
           "files": {"image": f"{rel}/image.exr", "delta_e": f"{rel}/maps.exr"},
           "cached": False, "measured_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
    rec.update(comparison_record(cmp))
    if cdir is not None:
        _cache_store(cdir, vdir, rec)
    return rec


# --------------------------------------------------------------------- per-scene run

def checkpoint(cancel) -> None:
    """Raise KeyboardInterrupt if ``cancel()`` says the run was asked to stop.

    A signal handler's KeyboardInterrupt can be swallowed when it lands inside an extension's
    callback (the extension wraps it, and a caller's ``except Exception`` treats it as, say, a
    cache miss); the flag behind ``cancel`` survives that, and is checked between steps and
    before the report is published.
    """
    if cancel is not None and cancel():
        raise KeyboardInterrupt("run cancelled")


def _progress(iterable, total: int, desc: str, enabled: bool, *, unit: str = "variant",
              leave: bool = False):
    """A tqdm bar with ETA on stderr (or ``iterable`` itself when disabled)."""
    if not enabled:
        return iterable
    from tqdm import tqdm
    return tqdm(iterable, total=total, desc=desc, file=sys.stderr, unit=unit, leave=leave)


def _reference_wall_s(r) -> float:
    passes = r.extras.get("pass_times_s") if isinstance(r.extras, dict) else None
    if passes:
        return float(sum(passes))
    return float(r.wall_s)


def _run_scene(scene, file: str, exp: ExperimentSettings, root: Path, *, cache: bool,
               scheduler: str | None, progress: bool, cancel=None) -> dict[str, Any]:
    from compare.features import scene_features, sweep_axes
    from compare.metrics import compare_images
    from compare.reference import render_reference

    stage: dict[str, float] = {}
    scene = quick_scene(scene, exp)
    feats = scene_features(scene)
    axes = sweep_axes(scene)
    sdir, rel = root / scene.name, scene.name
    left_out = dict(feats.left_out)

    # --- converged reference ---
    t0 = time.perf_counter()
    seed = int(scene.reference.seed) + int(exp.seed)
    ref_budget_s = exp.reference_time_budget(scene.reference.max_time_s)
    ref = render_reference(scene, seed=seed, max_time_s=ref_budget_s, cache=cache, progress=progress)
    stage["reference_s"] = time.perf_counter() - t0
    checkpoint(cancel)
    left_out.update({f"reference.{k}": v for k, v in (ref.left_out or {}).items()})
    _write_image(sdir / "reference" / "image.exr", ref,
                 _meta(scene.name, "reference", spp=ref.spp, seed=seed, variant=ref.variant or "",
                       integrator=ref.integrator or ""), with_id=True)
    ref_files = {"image": f"{rel}/reference/image.exr"}
    nf = ref.noise_floor
    if nf is not None and nf.map is not None:
        _write_maps(sdir / "reference" / "noise_floor.exr", {"noise_floor": nf.map},
                    _meta(scene.name, "noise_floor", spp=ref.spp))
        ref_files["noise_floor"] = f"{rel}/reference/noise_floor.exr"

    # --- reference convergence: independent renders at increasing spp ---
    t0 = time.perf_counter()
    convergence = []
    levels = [s for s in reference_levels(scene) if ref.spp is None or s < ref.spp]
    seen_spp: set[int] = set()
    for i, spp in enumerate(levels):
        lseed = seed + 1 + i
        checkpoint(cancel)
        r = render_reference(scene, spp=spp, seed=lseed, cache=cache, progress=False)
        # Each distinct sample count compiles its own Mitsuba kernel (0.2-1.3 s here), and a
        # cached result carries the pass times of its first, compiling, render. So the level is
        # timed on a second, uncached render with the same seed (the same image), whose kernel
        # the first call has compiled in this process.
        checkpoint(cancel)
        timed = render_reference(scene, spp=spp, seed=lseed, cache=False, progress=False)
        # the renderer rounds spp (e.g. to 2 x a power of 4): keep distinct levels below the
        # converged reference only
        if (ref.spp is not None and r.spp is not None and r.spp >= ref.spp) or r.spp in seen_spp:
            continue
        seen_spp.add(r.spp)
        spp = int(r.spp or spp)
        cmp = compare_images(ref, r, noise_floor=nf, banding=False, flip=False)
        lrel = f"{rel}/reference/spp{spp}"
        meta = _meta(scene.name, "reference_level", spp=spp, seed=lseed)
        _write_image(sdir / "reference" / f"spp{spp}" / "image.exr", r, meta)
        _write_maps(sdir / "reference" / f"spp{spp}" / "maps.exr", cmp.maps, meta)
        rec = comparison_record(cmp)
        convergence.append({"spp": spp, "seed": lseed, "wall_s": _reference_wall_s(timed),
                            "wall_s_total": float(timed.wall_s), "stats": rec["stats"], "split": rec["split"],
                            "files": {"image": f"{lrel}/image.exr", "delta_e": f"{lrel}/maps.exr"}})
    stage["convergence_s"] = time.perf_counter() - t0

    # --- heuristic (and GL) variants ---
    t0 = time.perf_counter()
    variants = plan_scene(scene, axes, include_gl=exp.include_gl)
    vcache = None
    if cache:
        from compare.reference.cache import default_cache_dir
        vcache = str(default_cache_dir() / "variants")
    code = code_fingerprint()
    items = [{"scene": scene, "variant": v, "reference": ref, "warmup": exp.warmup,
              "repeats": exp.repeats, "dir": str(sdir), "rel": rel, "cache_dir": vcache,
              "code": code} for v in variants]
    from compare.distributed import map_tasks
    if scheduler is None:
        records = []
        for it in _progress(items, len(items), f"{scene.name}: variants", progress):
            checkpoint(cancel)
            records.append(map_tasks(variant_task, [it])[0])
    else:
        records = map_tasks(variant_task, items, scheduler=scheduler)
    stage["variants_s"] = time.perf_counter() - t0
    checkpoint(cancel)
    out_variants = []
    for r in records:
        if "unavailable" in r:
            left_out[f"variant.{r['id']}"] = f"{r['renderer']} renderer unavailable: {r['unavailable']}"
        elif "failed" in r:
            left_out[f"variant.{r['id']}"] = f"{r['renderer']} renderer refused these settings: {r['failed']}"
        else:
            out_variants.append(r)
    for c in convergence:
        out_variants.append({"id": f"reference-spp{c['spp']}", "renderer": "reference",
                             "settings": {"spp": c["spp"], "seed": c["seed"]},
                             "wall_s": c["wall_s"], "wall_s_iqr": None, "compile_s": None,
                             "stats": c["stats"], "split": c["split"], "flip_mean": None,
                             "banding": None, "files": c["files"]})

    # --- encoding study ---
    t0 = time.perf_counter()
    enc = run_encoding_study(ref, seed=seed, left_out=left_out)
    stage["encoding_s"] = time.perf_counter() - t0

    stop = str((ref.extras or {}).get("stop_reason") or "")
    if stop.startswith("time budget"):
        left_out["reference.converged"] = (f"the reference stopped at {ref.spp} spp before its noise "
                                           f"target ({stop}); its noise floor is in every table")
    return {
        "name": scene.name, "file": file, "description": scene.description,
        "image": {"width": scene.image.width, "height": scene.image.height},
        "objects": [o.name or f"{o.shape}{i}" for i, o in enumerate(scene.objects)],
        "features": {k: v for k, v in feats.as_dict().items() if k != "left_out"},
        "sweep_axes": {k: list(v) for k, v in axes.items()},
        "left_out": left_out,
        "reference": {"spp": ref.spp, "seed": seed, "max_time_s": ref_budget_s,
                      "stop_reason": (ref.extras or {}).get("stop_reason"), "variant": ref.variant, "integrator": ref.integrator,
                      "wall_s": _reference_wall_s(ref), "wall_s_total": float(ref.wall_s),
                      "noise_floor": {"mean": jsonable(nf.mean) if nf else None,
                                      "p95": jsonable(nf.p95) if nf else None},
                      "settings": jsonable(ref.settings), "cached": bool((ref.extras.get("cache") or {}).get("hit", False))
                      if isinstance(ref.extras, dict) else False,
                      "pass_times_s": jsonable(ref.extras.get("pass_times_s")) if isinstance(ref.extras, dict) else None,
                      "convergence": convergence, "files": ref_files},
        "variants": out_variants,
        "encoding_study": enc,
        "stage_s": stage,
    }


# --------------------------------------------------------------------- entry point

def run_scenes(paths: Iterable[str | os.PathLike], *, quick: bool = False, out_dir: str | os.PathLike,
               cache: bool = True, scheduler: str | None = None, progress: bool = True,
               settings: ExperimentSettings | None = None, cancel=None) -> dict[str, Any]:
    """Run every scene's sweep and write the report directory ``out_dir`` atomically.

    Parameters
    ----------
    paths
        Scene files (TOML). All are loaded and validated before anything is rendered.
    quick
        Small images (<= 64 px wide) and a small reference budget (<= 64 spp): demos and CI.
    out_dir
        The report directory; replaced as a whole only when the run succeeds.
    cache
        Reuse (and fill) the reference cache (``$COMPARE_CACHE_DIR`` or ``~/.cache/compare-shading``).
    scheduler
        Passed to :func:`compare.distributed.map_tasks` for the per-variant work (None: serial).
        Timings under a parallel scheduler include contention between workers.
    progress
        Progress bars with ETA on stderr.
    settings
        Full control over sizing (overrides ``quick``).
    cancel
        Optional ``() -> bool``; when it returns True the run stops at the next step with
        KeyboardInterrupt and publishes nothing (the CLI sets it from SIGINT/SIGTERM).

    Returns
    -------
    dict
        The summary (the content of ``summary.json``, see docs/report.md).
    """
    from compare.report import write_report
    from compare.scene.load import load_scene

    exp = settings or ExperimentSettings(quick=quick)
    paths = [Path(p) for p in paths]
    if not paths:
        raise InputError("run: no scene files given")
    for p in paths:
        if not p.is_file():
            raise InputError(f"{p}: scene file not found")
    scenes = [load_scene(p) for p in paths]
    names = [s.name for s in scenes]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise InputError(f"scene names must be unique (they name the output folders): {dup}")
    out_dir = Path(out_dir)
    recover_dir(out_dir)
    started = time.time()
    t0 = time.perf_counter()
    tmp = staging_dir(out_dir)
    try:
        records = []
        bar = _progress(None, len(scenes), "scenes", progress, unit="scene", leave=True)
        for s, p in zip(scenes, paths):
            if bar is not None:
                bar.set_postfix_str(s.name)
            checkpoint(cancel)
            records.append(_run_scene(s, str(p), exp, tmp, cache=cache, scheduler=scheduler,
                                      progress=progress, cancel=cancel))
            if bar is not None:
                bar.update(1)
        if bar is not None:
            bar.close()
        summary = record.build_summary(records, settings={**exp.as_dict(), "cache": cache,
                                                          "scheduler": scheduler},
                                       started=started, wall_s=time.perf_counter() - t0)
        checkpoint(cancel)
        record.write_summary(tmp, summary)
        write_report(summary, tmp)
        checkpoint(cancel)                 # last chance: never publish a cancelled run
        publish_dir(tmp, out_dir)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return summary
