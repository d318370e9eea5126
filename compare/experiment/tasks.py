"""The units of work of a run: one heuristic/GL variant, and the encoding study of a scene.

:func:`variant_task` is module level and takes one picklable dict, so the orchestrator can run
it serially or hand it to Dask (:mod:`compare.core.distributed`).
"""

from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from compare.core.colour import xyz_to_linear_srgb
from compare.core.errors import CompareError, InputError
from compare.core.jsonutil import jsonable
from compare.core.records import EncodingRecord, EncodingStudyRecord, VariantOutcome, VariantRecord
from compare.core.timing import time_call
from compare.experiment import variant_cache
from compare.experiment.images import image_meta, write_image, write_maps
from compare.experiment.ladder_run import variant_budget
from compare.experiment.stats_records import comparison_record, normalise_stats
from compare.heuristic import render_heuristic
from compare.metrics import compare_images, encoding_study
from compare.metrics.cambi import cambi
from compare.metrics.encoding import get_encoding


def _render_s(result) -> float:
    """The render alone (vertex stage to framebuffer), as the renderer measured it: the time axis
    of the report compares renders, not the geometry preparation or I/O around them."""
    return float(result.wall_s)


def variant_task(item: dict[str, Any]) -> VariantOutcome:
    """Render, time and compare one variant; write its EXRs. Module level: picklable for Dask.

    ``item`` holds ``scene``, ``variant`` (:class:`Variant`), ``reference`` (RenderResult),
    ``warmup``, ``repeats``, ``dir`` (the scene's output directory), ``rel`` (its path
    relative to the report root), ``cache_dir`` (variant cache root, or None) and ``code``
    (:func:`compare.experiment.variant_cache.code_fingerprint`), and for the error budget
    ``model`` (the ladder's ``model`` step; None: no budget link) and ``step_delta_e_sum``
    (the scene's links' summed ΔE00 map, or None; :mod:`compare.experiment.ladder_run`), and
    optionally ``chain_cache`` (the scene's :class:`compare.analysis.heuristic_chain.ChainCache`,
    shared by its variants in one process). Returns the outcome: ``ok``
    with the variant's record, ``unavailable`` when the GL stack is missing, ``refused`` when
    the renderer rejects the settings (with the renderer's message as ``reason``).
    """

    scene, v, reference = item["scene"], item["variant"], item["reference"]
    vdir, rel = Path(item["dir"]) / v.id, f"{item['rel']}/{v.id}"
    files = {"image": f"{rel}/image.exr", "delta_e": f"{rel}/maps.exr"}
    key = cache_note = None
    if item.get("cache_dir"):
        key = variant_cache.variant_cache_key(item)
        cached, cache_note = variant_cache.load(Path(item["cache_dir"]), key, vdir)
        if cached is not None:
            return VariantOutcome(id=v.id, renderer=v.renderer, outcome="ok",
                                  record=replace(cached, cached=True, files=files))
    if v.renderer == "gl":
        try:
            from compare.gl import render_gl
            fn = lambda: render_gl(scene, **v.settings)
            timing = time_call(fn, warmup=item["warmup"], repeats=item["repeats"], duration=_render_s)
        except (ImportError, CompareError, OSError) as exc:
            return VariantOutcome(id=v.id, renderer=v.renderer, outcome="unavailable",
                                  reason=f"{type(exc).__name__}: {exc}")
    else:
        calls = []

        def fn():
            # the first call (a warm-up) records the kernel history for compile_s; the timed
            # calls do not, since recording makes every kernel launch wait
            calls.append(1)
            return render_heuristic(scene, **v.settings, kernel_timing=len(calls) == 1)
        try:
            timing = time_call(fn, warmup=item["warmup"], repeats=item["repeats"], duration=_render_s)
        except CompareError as exc:
            # a setting the renderer rejects (e.g. a sweep value outside its range): the
            # variant is reported as refused with the renderer's message; the run goes on
            return VariantOutcome(id=v.id, renderer=v.renderer, outcome="refused",
                                  reason=f"{type(exc).__name__}: {exc}")
    result = timing.result
    cmp = compare_images(reference, result, noise_floor=reference.noise_floor)
    budget, links, maps = None, None, cmp.maps
    if item.get("model") is not None:
        # the heuristic links re-render the variant with the heuristic itself (noise-free,
        # milliseconds each); the spectral link compares the last of them with the model step
        links, budget, link_maps = variant_budget(scene, v.settings, item["model"], result,
                                                  cmp.maps["delta_e"], item.get("step_delta_e_sum"),
                                                  maps_file=files["delta_e"],
                                                  chain_cache=item.get("chain_cache"))
        maps = {**cmp.maps, **link_maps}
    fields = comparison_record(cmp)
    if fields["banding"] is not None and fields["banding"].get("measurable"):
        fields["banding"]["cambi"] = display_cambi(result.xyz)
    meta = image_meta(scene.name, "variant", variant=v.id, renderer=v.renderer, settings=v.settings,
                      wall_s=timing.median_s)
    write_image(vdir / "image.exr", result, meta)
    write_maps(vdir / "maps.exr", maps, meta)
    # the renderer's own compile time is paid by the first call (later calls hit its kernel cache)
    compile_s = timing.first_result.extras.get("compile_s")
    steady = result.extras.get("compile_s")
    # geometry preparation (mesh files, tessellation, normals): paid by the first call, a cache
    # look-up after; reported apart from the render times above
    prepare_s = timing.first_result.extras.get("prepare_s")
    prepare_last = result.extras.get("prepare_s")
    rec = VariantRecord(
        id=v.id, renderer=v.renderer,
        settings={**v.settings, **{f"effective_{k}": x for k, x in v.label.items()}},
        wall_s=timing.median_s, wall_s_iqr=timing.iqr_s, wall_s_min=timing.min_s,
        wall_s_max=timing.max_s, samples_s=list(timing.samples), first_call_s=timing.first_call_s,
        compile_s=float(compile_s) if compile_s is not None else timing.compile_estimate_s,
        compile_s_source="renderer" if compile_s is not None else "first_call_minus_median",
        compile_s_last_call=float(steady) if steady is not None else None,
        prepare_s=float(prepare_s) if prepare_s is not None else None,
        prepare_s_last_call=float(prepare_last) if prepare_last is not None else None,
        files=files, cached=False, measured_utc=time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        budget=budget, heuristic_links=links, **fields)
    stored = key is not None and variant_cache.store(Path(item["cache_dir"]), key, vdir, rec)
    if cache_note is not None:
        # after the store: the cached record is the measurement, the note is this run's
        what = "replaced" if stored else "could not be replaced (it stays invalid)"
        note = f"{CACHE_NOTE_PREFIX}re-measured; the entry {what}: {cache_note}"
        rec = replace(rec, notes=[*(rec.notes or []), note])
    return VariantOutcome(id=v.id, renderer=v.renderer, outcome="ok", record=rec)


#: How a variant note about its cache entry starts (the runner lifts these onto the scene's notes).
CACHE_NOTE_PREFIX = "invalid cache entry "


#: CAMBI's max_log_contrast in the study: 5 also sees coarse (6-bit, linear 8-bit) steps, which
#: libvmaf's default 2 counts as edges; the banding measure is calibrated against it
#: (docs/metrics.md §4).
STUDY_CAMBI_MLC = 5


def display_cambi(xyz) -> dict[str, Any]:
    """CAMBI (max_log_contrast :data:`STUDY_CAMBI_MLC`) of an image's 8-bit sRGB display
    encoding, as ``{"score", "unavailable", "settings"}``; no score for non-finite pixels."""
    lin = xyz_to_linear_srgb(np.asarray(xyz, dtype=np.float64))
    if not np.isfinite(lin).all():
        return {"score": None, "unavailable": "the image has non-finite pixels", "settings": {}}
    _, decoded = get_encoding("srgb8").quantize(np.clip(lin, 0.0, 1.0))
    return jsonable(cambi(decoded, enc_bitdepth=8, max_log_contrast=STUDY_CAMBI_MLC).as_dict())


def encoding_study_record(linear_rgb, *, seed: int, left_out: dict[str, str], source: str,
                          with_cambi: bool = True) -> EncodingStudyRecord:
    """:func:`compare.metrics.encoding_study` of a converged float image, in the summary's form.

    The image's linear sRGB is quantized by each framebuffer encoding and compared with itself:
    the error and banding the encoding alone causes (docs/report.md, `encoding_study`), with
    CAMBI of each decoded image beside the ΔE banding measure.

    Parameters
    ----------
    linear_rgb
        (H, W, 3) linear sRGB of a **converged** image (the heuristic's float framebuffer): a
        Monte Carlo image's noise would dither away the plateaus the study looks for.
    source
        What the image is, for the record (e.g. ``"heuristic gouraud/linear"``).
    with_cambi
        Score each encoding with CAMBI (:mod:`compare.metrics.cambi`); when ffmpeg's libvmaf is
        missing the score is null and the reason is kept.
    """
    rgb = np.asarray(linear_rgb, dtype=np.float64)
    try:
        figs = encoding_study(rgb, seed=seed)
    except InputError as exc:          # e.g. a non-finite image: recorded, not repaired
        left_out["encoding_study"] = str(exc)
        return EncodingStudyRecord(encodings={}, seed=seed, source=source)
    enc = {}
    for name, f in figs.items():
        d = f.as_dict()
        score = None
        if with_cambi:
            e = get_encoding(name)
            _, decoded = e.quantize(np.clip(rgb, 0.0, 1.0), np.random.default_rng(seed) if e.dither else None)
            score = cambi(decoded, enc_bitdepth=e.bits, max_log_contrast=STUDY_CAMBI_MLC).as_dict()
            if score["unavailable"]:
                left_out["encoding_study.cambi"] = score["unavailable"]
        enc[name] = EncodingRecord(bits=d["bits"], curve=d["curve"], dither=d["dither"],
                                   stats=normalise_stats({"all": d["delta_e"]}),
                                   banding=jsonable(d["banding"]), cambi=jsonable(score))
    return EncodingStudyRecord(encodings=enc, seed=seed, source=source)
