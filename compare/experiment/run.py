"""``run_scenes``: the only orchestrator of a report run (docs/report.md).

For each scene: load and validate (all scenes first, so a bad file fails before any render), the
effect ladder whose ``global`` step is the converged reference (cached on disk by
:mod:`compare.reference`; its images and error budget: :mod:`compare.experiment.ladder_run`), the
reference at increasing spp
(its convergence curve, each level with its own seed), every heuristic variant of the sweep
timed with warm-up and repeats and compared with the converged reference, the optional OpenGL
variant, and the encoding study. Everything is written into a staging directory next to
``out_dir`` which replaces ``out_dir`` only when the whole run has succeeded
(:func:`compare.experiment.publish.publish_dir`); an exception or Ctrl-C removes the staging directory and leaves the
previous report untouched.
"""

from __future__ import annotations

import os
import shutil
import sys
import time
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from compare.analysis.heuristic_chain import ChainCache
from compare.core.diskcache import remove_stale_tmp
from compare.core.distributed import map_tasks, scheduler_session
from compare.core.errors import CompareError, InputError, io_operation
from compare.core.jsonutil import jsonable
from compare.core.records import (
    ConvergenceLevel,
    EncodingStudyRecord,
    ImageSize,
    NoiseFloorRecord,
    ReferenceRecord,
    SceneRecord,
    VariantRecord,
    to_json,
)
from compare.experiment import ladder_run as ladder
from compare.experiment import summary_file as record
from compare.experiment import variant_cache
from compare.experiment.images import image_meta, write_image, write_maps
from compare.experiment.memory import check_memory_budget, estimate_scene_peak
from compare.experiment.plan import (
    DEFAULT_SHADING,
    DEFAULT_WORKFLOW,
    ExperimentSettings,
    plan_variants,
    quick_scene,
    reference_levels,
)
from compare.experiment.publish import check_out_dir, publish_dir, recover_dir, staging_dir
from compare.experiment.stats_records import comparison_record
from compare.experiment.tasks import CACHE_NOTE_PREFIX, encoding_study_record, variant_task
from compare.heuristic.render import render_heuristic
from compare.metrics import compare_images
from compare.reference import render_reference
from compare.reference.passes import nearest_power_of_4
from compare.reference.reference_cache import default_cache_dir
from compare.report import write_report
from compare.scene import files
from compare.scene.features import scene_features, sweep_axes
from compare.scene.load import load_scene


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
    passes = r.extras.get("pass_times_s")
    if passes:
        return float(sum(passes))
    return float(r.wall_s)


#: A convergence level has at most 1/LEVEL_SHARE of the reference's samples.
LEVEL_SHARE = 4


def _render_s(r) -> float:
    """A convergence level's render time: its passes less the kernels they compiled (each
    distinct sample count compiles its own kernel, 0.2-1.7 s here, which a longer render
    would not pay again), measured by Dr.Jit's kernel history during the render; a cached
    level keeps the times of the render that made it."""
    return max(_reference_wall_s(r) - float(r.extras.get("compile_s") or 0.0), 0.0)


def _encoding_study(scene, axes, *, seed: int, left_out: dict[str, str]):
    """The encoding study of the scene's default heuristic variant (float32 framebuffer)."""
    shadings = tuple(axes.get("shading") or (DEFAULT_SHADING,))
    shading = DEFAULT_SHADING if DEFAULT_SHADING in shadings else shadings[0]
    source = f"heuristic {shading}/linear float framebuffer"
    try:
        img = render_heuristic(scene, shading=shading, workflow=DEFAULT_WORKFLOW)
    except CompareError as exc:
        left_out["encoding_study"] = f"the heuristic image could not be rendered: {exc}"
        return EncodingStudyRecord(encodings={}, seed=seed, source=source)
    return encoding_study_record(img.framebuffer, seed=seed, left_out=left_out, source=source)


def _write_reference(ref, sdir: Path, rel: str, scene_name: str, seed: int) -> dict[str, str]:
    """The headline reference's image and noise-floor (and samples-per-pixel) maps as EXR."""
    write_image(sdir / "reference" / "image.exr", ref,
                image_meta(scene_name, "reference", spp=ref.spp, seed=seed, variant=ref.variant or "",
                           integrator=ref.integrator or ""), with_id=True)
    ref_files = {"image": f"{rel}/reference/image.exr"}
    nf = ref.noise_floor
    if nf is not None and nf.map is not None:
        maps = {"noise_floor": nf.map}
        if (spp_map := (ref.extras or {}).get("spp_map")) is not None:
            import numpy as np
            maps["spp"] = np.asarray(spp_map, np.float32)        # samples per pixel, both halves
        write_maps(sdir / "reference" / "noise_floor.exr", maps, image_meta(scene_name, "noise_floor", spp=ref.spp))
        ref_files["noise_floor"] = f"{rel}/reference/noise_floor.exr"
    return ref_files


def _convergence(scene, ref, seed: int, sdir: Path, rel: str, *, cache: bool, cancel
                 ) -> tuple[list[ConvergenceLevel], list]:
    """The reference at increasing spp (independent renders), each compared with the converged one.

    Returns the levels and their render results (for the cache notes).
    """

    convergence: list[ConvergenceLevel] = []
    # a level's ΔE against the reference measures the level's own error only where the
    # reference has several times its samples (at a quarter, the reference's noise is a fifth
    # of the difference's variance); levels closer to it are not rendered
    levels = [s for s in reference_levels(scene)
              if ref.spp is None or LEVEL_SHARE * 2 * nearest_power_of_4(s / 2) <= ref.spp]
    seen_spp: set[int] = set()
    level_results = []
    for i, spp in enumerate(levels):
        lseed = seed + 1 + i
        checkpoint(cancel)
        r = render_reference(scene, spp=spp, seed=lseed, cache=cache, progress=False)
        level_results.append(r)
        # the renderer rounds spp (e.g. to 2 x a power of 4): keep distinct levels below the
        # converged reference only
        if (ref.spp is not None and r.spp is not None and r.spp >= ref.spp) or r.spp in seen_spp:
            continue
        seen_spp.add(r.spp)
        spp = int(r.spp or spp)
        cmp = compare_images(ref, r, noise_floor=ref.noise_floor, banding=False, flip=False)
        lrel = f"{rel}/reference/spp{spp}"
        meta = image_meta(scene.name, "reference_level", spp=spp, seed=lseed)
        write_image(sdir / "reference" / f"spp{spp}" / "image.exr", r, meta)
        write_maps(sdir / "reference" / f"spp{spp}" / "maps.exr", cmp.maps, meta)
        rec = comparison_record(cmp)
        convergence.append(ConvergenceLevel(
            spp=spp, seed=lseed, wall_s=_render_s(r), wall_s_total=float(r.wall_s),
            stats=rec["stats"], split=rec["split"],
            files={"image": f"{lrel}/image.exr", "delta_e": f"{lrel}/maps.exr"}))
    return convergence, level_results


def _variants(scene, axes, ref, exp: ExperimentSettings, sdir: Path, rel: str, *, model, step_sum,
              cache: bool, scheduler: str | None, progress: bool, cancel, left_out: dict[str, str]
              ) -> list[VariantRecord]:
    """Every heuristic (and GL) variant of the sweep, rendered, timed and compared (cached on
    disk); a variant that could not run is recorded in ``left_out``."""
    variants = plan_variants(scene, axes, include_gl=exp.include_gl)
    vcache = None
    if cache:
        vcache = str(default_cache_dir() / "variants")
    code = variant_cache.code_fingerprint()
    # the budget's heuristic chain: images and links the scene's variants share, made once
    chain_cache = ChainCache()
    items = [{"scene": scene, "variant": v, "reference": ref, "warmup": exp.warmup,
              "repeats": exp.repeats, "dir": str(sdir), "rel": rel, "cache_dir": vcache,
              "code": code, "model": model, "step_delta_e_sum": step_sum,
              "chain_cache": chain_cache} for v in variants]
    if scheduler is None:
        outcomes = []
        for it in _progress(items, len(items), f"{scene.name}: variants", progress):
            checkpoint(cancel)
            outcomes.append(map_tasks(variant_task, [it])[0])
    else:
        outcomes = map_tasks(variant_task, items, scheduler=scheduler)
    out: list[VariantRecord] = []
    for o in outcomes:
        if o.outcome == "ok":
            out.append(o.record)
        else:
            what = {"unavailable": "unavailable", "refused": "refused these settings"}[o.outcome]
            left_out[f"variant.{o.id}"] = f"{o.renderer} renderer {what}: {o.reason}"
    return out


def _reference_record(ref, seed: int, budget_s, convergence, files) -> ReferenceRecord:
    extras, nf = ref.extras, ref.noise_floor
    return ReferenceRecord(
        spp=ref.spp, seed=seed, max_time_s=budget_s, stop_reason=extras.get("stop_reason"),
        variant=ref.variant, integrator=ref.integrator, wall_s=_reference_wall_s(ref),
        wall_s_total=float(ref.wall_s),
        noise_floor=NoiseFloorRecord(mean=nf.mean if nf else None, p95=nf.p95 if nf else None),
        settings=jsonable(ref.settings), cached=bool((extras.get("cache") or {}).get("hit", False)),
        pass_times_s=jsonable(extras.get("pass_times_s")), convergence=convergence, files=files)


def _run_scene(scene, file: str, exp: ExperimentSettings, root: Path, *, cache: bool,
               scheduler: str | None, progress: bool, cancel=None) -> SceneRecord:
    """One scene of a run: its ladder (the headline reference on top), the reference's
    convergence, every variant of its sweep, the encoding study, and their record."""

    stage: dict[str, float] = {}
    scene = quick_scene(scene, exp)
    feats = scene_features(scene)
    axes = sweep_axes(scene)
    sdir, rel = root / scene.name, scene.name
    left_out = dict(feats.left_out)

    # --- the effect ladder, rendered once (cached); its global step is the converged reference ---
    t0 = time.perf_counter()
    seed = int(scene.reference.seed) + int(exp.seed)
    ref_budget_s = exp.reference_time_budget(scene.reference.max_time_s)
    # the reference passes go to the scheduler too (the same image bit for bit)
    steps = ladder.render_ladder(scene, seed=seed, max_time_s=ref_budget_s, cache=cache, progress=progress,
                                 scheduler=scheduler,
                                 step_max_time_s=exp.step_time_budget(scene.reference.max_time_s))
    ref = ladder.headline_result(steps)
    stage["reference_s"] = time.perf_counter() - t0
    checkpoint(cancel)
    left_out.update({f"reference.{k}": v for k, v in (ref.left_out or {}).items()})
    ref_files = _write_reference(ref, sdir, rel, scene.name, seed)

    # --- the ladder's images and the error budget between its steps ---
    t0 = time.perf_counter()
    ladder_rec = ladder.step_records(steps, sdir, rel, scene.name, headline_files=ref_files)
    budget_rec, step_sum = ladder.scene_budget(steps, sdir=sdir, rel=rel, scene_name=scene.name)
    model = ladder.slim(steps[0].result)
    left_out.update({f"ladder.{s.name}": s.reason for s in steps if not s.rendered})
    stage["ladder_s"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    convergence, level_results = _convergence(scene, ref, seed, sdir, rel, cache=cache, cancel=cancel)
    stage["convergence_s"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    out_variants = _variants(scene, axes, ref, exp, sdir, rel, model=model, step_sum=step_sum, cache=cache,
                             scheduler=scheduler, progress=progress, cancel=cancel, left_out=left_out)
    stage["variants_s"] = time.perf_counter() - t0
    checkpoint(cancel)
    for c in convergence:
        out_variants.append(VariantRecord(id=f"reference-spp{c.spp}", renderer="reference",
                                          settings={"spp": c.spp, "seed": c.seed}, wall_s=c.wall_s,
                                          stats=c.stats, split=c.split, files=c.files))

    # --- encoding study, on a converged image: the heuristic's own float framebuffer (a Monte
    # Carlo reference's noise would dither away the very plateaus the study looks for) ---
    t0 = time.perf_counter()
    enc = _encoding_study(scene, axes, seed=seed, left_out=left_out)
    stage["encoding_s"] = time.perf_counter() - t0

    stop = str(ref.extras.get("stop_reason") or "")
    if stop.startswith("time budget"):
        left_out["reference.converged"] = (f"the reference stopped at {ref.spp} spp before its noise "
                                           f"target ({stop}); its noise floor is in every table")
    notes = cache_notes([s.result for s in steps if s.rendered and s.result is not None] + level_results,
                        out_variants)
    return SceneRecord(
        name=scene.name, file=file, description=scene.description,
        image=ImageSize(width=scene.image.width, height=scene.image.height),
        objects=[o.name or f"{o.shape}{i}" for i, o in enumerate(scene.objects)],
        features={k: v for k, v in feats.as_dict().items() if k != "left_out"},
        sweep_axes={k: list(v) for k, v in axes.items()},
        left_out=left_out,
        reference=_reference_record(ref, seed, ref_budget_s, convergence, ref_files),
        variants=out_variants,
        encoding_study=enc,
        stage_s=stage,
        ladder=ladder_rec,
        budget=budget_rec,
        notes=notes or None,
    )


def cache_notes(results, variants) -> list[str]:
    """One line per invalid cache entry this scene met (each said once): the reference renders'
    (``extras["cache"]``) and the variants' (their notes), for the page's notes."""

    notes: list[str] = []
    for r in results:
        c = (r.extras or {}).get("cache") if isinstance(r.extras, dict) else None
        if isinstance(c, dict) and c.get("corrupt"):
            what = "could not be replaced (it stays invalid)" if c.get("not_replaced") else "was replaced"
            step = (r.extras or {}).get("ladder_step") or "reference"
            notes.append(f"reference ({step}, {r.spp} spp): invalid cache entry re-rendered; the entry "
                         f"{what}: {c['corrupt']}")
    for v in variants:
        notes.extend(f"variant {v.id}: {n}" for n in (v.notes or []) if n.startswith(CACHE_NOTE_PREFIX))
    return list(dict.fromkeys(notes))


def _run_all(scenes, paths, exp, tmp, *, cache, scheduler, progress, cancel) -> list:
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
    return records


def _sweep_cache_temporaries() -> None:
    """Remove the ``.tmp-*`` leftovers of killed cache writes at the start of a run.

    A write sweeps its own directory too, but a fully warm run writes nothing: without this the
    leftovers of a killed run would stay until some later miss.
    """
    root = default_cache_dir()
    for d in (root, root / "variants"):
        remove_stale_tmp(d)


def _memory_estimate(scene, exp: ExperimentSettings):
    """The estimated peak of ``scene``'s run as it will run (after ``--quick``)."""
    from compare.scene.features import sweep_axes

    scene = quick_scene(scene, exp)
    axes = sweep_axes(scene)
    n = len(plan_variants(scene, axes, include_gl=exp.include_gl))
    tess = tuple(int(t) for t in (axes.get("tessellation") or ()) if t is not None)
    return estimate_scene_peak(scene, n, tess)


def run_scenes(paths: Iterable[str | os.PathLike], *, quick: bool = False, out_dir: str | os.PathLike,
               cache: bool = True, scheduler: str | None = None, progress: bool = False,
               settings: ExperimentSettings | None = None, cancel=None, publishing=None,
               memory_budget: int | None = None) -> dict[str, Any]:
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
        None (serial), ``"local"`` (one loopback Dask cluster for the whole run, not one per
        scene) or a Dask scheduler address: the per-variant work and the reference passes run
        there. Timings under a parallel scheduler include contention between workers.
    progress
        Progress bars with ETA on stderr (default off; the CLI turns them on for a terminal).
    settings
        Full control over sizing (overrides ``quick``).
    cancel
        Optional ``() -> bool``; when it returns True the run stops at the next step with
        KeyboardInterrupt and publishes nothing (the CLI sets it from SIGINT/SIGTERM).
    memory_budget
        Bytes the run may use at its peak (None: :func:`compare.experiment.memory.default_budget_bytes`,
        three quarters of the machine's memory). A run whose estimated peak is larger is refused
        with :class:`InputError` before anything is rendered.
    publishing
        Optional ``() -> None``, called after the last ``cancel`` check, just before the swap:
        from then on a stop request no longer stops the run (the CLI stops interrupting; a signal
        then ends in the new report and exit 0, never in a half-published one).

    Returns
    -------
    dict
        The summary (the content of ``summary.json``, see docs/report.md).
    """

    exp = settings or ExperimentSettings(quick=quick)
    paths = [Path(p) for p in paths]
    if not paths:
        raise InputError("run: no scene files given")
    out_dir = Path(out_dir)
    check_out_dir(out_dir)
    for p in paths:              # every path before any scene is parsed: says what a bad one is
        files.regular_file(p, what="scene file", max_bytes=files.MAX_SCENE_BYTES)
    scenes = [load_scene(p) for p in paths]
    names = [s.name for s in scenes]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise InputError(f"scene names must be unique (they name the output folders): {dup}")
    check_memory_budget([_memory_estimate(s, exp) for s in scenes], memory_budget)
    with io_operation("recover the report folder's leftovers"):
        recover_dir(out_dir)
    if cache:
        _sweep_cache_temporaries()
    started = time.time()
    t0 = time.perf_counter()
    with io_operation("create the staging folder beside --out"):
        tmp = staging_dir(out_dir)
    try:
        with scheduler_session(scheduler) as address, \
                io_operation("render the scenes and write their images into the staging folder"):
            records = _run_all(scenes, paths, exp, tmp, cache=cache, scheduler=address,
                               progress=progress, cancel=cancel)
        summary = to_json(record.build_summary(records, settings={**exp.as_dict(), "cache": cache,
                                                                  "scheduler": scheduler},
                                               started=started, wall_s=time.perf_counter() - t0))
        checkpoint(cancel)
        with io_operation("write the report into the staging folder"):
            record.write_summary(tmp, summary)
            write_report(summary, tmp)
        checkpoint(cancel)                 # last chance: never publish a cancelled run
        if publishing is not None:         # from here on, a stop request no longer stops it
            publishing()
        with io_operation("publish the report (swap it in as --out)"):
            publish_dir(tmp, out_dir)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return summary
