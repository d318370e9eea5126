"""The effect ladder in a run: render it once per scene, write its images, record the budget.

The runner asks :func:`compare.reference.render.reference_ladder` for a scene's steps (cached on
disk like every reference render); the ``global`` step is the headline reference of every other
figure. Each rendered step's image is written as EXR, and the error budget
(:mod:`compare.analysis.budget`) is recorded in two parts: the terms between steps, a property of
the scene (``scenes[].budget``), and the heuristic → ``model`` term of each variant
(``variants[].budget``, computed in :func:`compare.experiment.tasks.variant_task`). Field
meanings: docs/report.md.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from compare.analysis.budget import heuristic_terms, link_group, step_terms, triangle_excess
from compare.core.jsonutil import jsonable
from compare.core.records import (
    BudgetRecord,
    BudgetTermRecord,
    LadderStepRecord,
    NoiseFloorRecord,
    TriangleRecord,
)
from compare.experiment.images import image_meta, write_image, write_maps
from compare.experiment.stats_records import normalise_stats
from compare.reference.ladder import HEADLINE_STEP
from compare.reference.render import reference_ladder


def render_ladder(scene, **kwargs) -> tuple:
    """Every step of ``scene``'s ladder (:func:`compare.reference.render.reference_ladder`,
    keyword arguments as :func:`compare.render_reference`), each rendered step cached on disk."""
    return tuple(reference_ladder(scene, **kwargs))


def headline_result(steps) -> Any:
    """The headline step's result (:data:`~compare.reference.ladder.HEADLINE_STEP`, or the
    image standing for it): the reference of the headline comparisons."""
    for s in steps:
        if s.name == HEADLINE_STEP:
            return s.result
    raise ValueError(f"the ladder has no {HEADLINE_STEP!r} step: {[s.name for s in steps]}")


#: The extras of a ladder step that a variant's budget link uses (the two halves of its samples:
#: :func:`compare.metrics.compare_images` corrects for the step's noise with them).
KEPT_EXTRAS = ("half_a_xyz", "half_b_xyz")


def slim(result):
    """``result`` without the renderer extras a variant task does not need (pass logs, cache
    records): its pixels, object ids, noise floor and halves, to ship to a Dask worker."""
    if result is None:
        return None
    extras = result.extras if isinstance(result.extras, dict) else {}
    return replace(result, extras={k: extras[k] for k in KEPT_EXTRAS if k in extras}, settings={})


def _wall_s(r) -> float:
    passes = r.extras.get("pass_times_s") if isinstance(r.extras, dict) else None
    return float(sum(passes)) if passes else float(r.wall_s)


def step_records(steps, sdir: Path, rel: str, scene_name: str, *,
                 headline_files: dict[str, str]) -> list[LadderStepRecord]:
    """Write each rendered step's image (and noise floor) as EXR; the steps' summary records.

    The headline image's step's files are the reference's (``headline_files``), not written twice. A
    step that is not rendered has no files and ``same_as`` names the step whose image it is.
    """
    out, last_rendered = [], None
    # the rendered step whose image is the headline (the headline step, or the one standing for it)
    head = headline_result(steps) if any(s.name == HEADLINE_STEP for s in steps) else None
    for s in steps:
        if not s.rendered:
            out.append(LadderStepRecord(name=s.name, rendered=False, reason=s.reason,
                                        path_traced=bool(s.path_traced), same_as=last_rendered,
                                        spp=None, integrator=None, noise_floor=None, stop_reason=None,
                                        wall_s=None, cached=None, files=None))
            continue
        last_rendered = s.name
        r, nf = s.result, s.result.noise_floor
        extras = r.extras if isinstance(r.extras, dict) else {}
        if s.result is head:
            files = dict(headline_files)
        else:
            base = sdir / "ladder" / s.name
            meta = image_meta(scene_name, "ladder_step", step=s.name, spp=r.spp,
                              integrator=r.integrator or "")
            write_image(base / "image.exr", r, meta, with_id=True)
            files = {"image": f"{rel}/ladder/{s.name}/image.exr"}
            if nf is not None and nf.map is not None:
                write_maps(base / "noise_floor.exr", {"noise_floor": nf.map},
                           image_meta(scene_name, "noise_floor", step=s.name, spp=r.spp))
                files["noise_floor"] = f"{rel}/ladder/{s.name}/noise_floor.exr"
        out.append(LadderStepRecord(
            name=s.name, rendered=True, reason=s.reason, path_traced=bool(s.path_traced),
            same_as=None, spp=r.spp, integrator=r.integrator,
            noise_floor=NoiseFloorRecord(mean=nf.mean if nf else None, p95=nf.p95 if nf else None),
            stop_reason=extras.get("stop_reason"), wall_s=_wall_s(r),
            cached=bool((extras.get("cache") or {}).get("hit", False)), files=files))
    return out


def term_record(term, triangle: TriangleRecord | None = None, *,
                files: dict[str, str] | None = None) -> BudgetTermRecord:
    """The record of a :class:`compare.analysis.budget.BudgetTerm`: pair, effect, group, statistics."""
    cmp = term.comparison
    st = normalise_stats(cmp.stats)
    split = {k: (st.get("all") or {}).get(f"mean_abs_{k}") for k in ("dL", "dC", "dH")}
    return BudgetTermRecord(key=term.key, source=term.source, target=term.target, effect=term.effect,
                            skipped=list(term.skipped), stats=st, split=jsonable(split),
                            non_finite=dict(cmp.non_finite), triangle=triangle,
                            group=link_group(term.target), files=files)


def scene_budget(steps, *, sdir: Path | None = None, rel: str | None = None,
                 scene_name: str = "") -> tuple[BudgetRecord, np.ndarray | None]:
    """The scene's links between steps, and the per-pixel sum of their ΔE00 maps ((H, W)
    float32, for each variant's triangle check; None when the ladder has one rendered step).

    With ``sdir`` (the scene's output directory) and ``rel`` (its path in the report), each
    link's ΔE00 map is written to ``ladder/<key>/delta_e.exr`` and named in its record's ``files``.
    """
    terms = step_terms(steps)
    total, records = None, []
    for t in terms:
        m = np.asarray(t.comparison.maps["delta_e"], dtype=np.float32)
        total = m.copy() if total is None else total + m
        files = None
        if sdir is not None:
            write_maps(sdir / "ladder" / t.key / "delta_e.exr", {"delta_e": m},
                       image_meta(scene_name, "budget_link", link=t.key))
            files = {"delta_e": f"{rel}/ladder/{t.key}/delta_e.exr"}
        records.append(term_record(t, files=files))
    return BudgetRecord(terms=records), total


def link_channel(target: str) -> str:
    """The channel of a variant's maps EXR holding the ΔE00 map of its link ending at ``target``."""
    return f"budget_{target}_delta_e"


def variant_budget(scene, settings: dict, model, heuristic, headline_delta_e: np.ndarray,
                   step_sum: np.ndarray | None, maps_file: str | None = None, chain_cache=None
                   ) -> tuple[list[BudgetTermRecord], BudgetTermRecord, dict[str, np.ndarray]]:
    """A variant's heuristic links and spectral link, with the triangle check of its whole chain.

    Parameters
    ----------
    scene
        The scene as the variant was rendered (its image size).
    settings
        The variant's renderer settings.
    model
        The ``model`` step's RenderResult (its ``noise_floor`` and halves are the spectral link's).
    heuristic
        The variant's RenderResult.
    headline_delta_e
        (H, W) ΔE00 of the variant against the headline reference.
    step_sum
        (H, W) sum of the scene's links' ΔE00 maps (:func:`scene_budget`), or None.
    maps_file
        The variant's maps EXR in the report (the records name their channel in it).
    chain_cache
        The scene's :class:`compare.analysis.heuristic_chain.ChainCache` (None: a fresh one).

    Returns
    -------
    (heuristic_links, spectral, maps)
        The heuristic links' records in chain order; the spectral link's record with the
        ``triangle`` of the whole chain (:func:`compare.analysis.budget.triangle_excess`); and
        each link's (H, W) ΔE00 map by channel name (:func:`link_channel`), written beside the
        variant's other maps.
    """
    terms = heuristic_terms(scene, settings, heuristic, model, cache=chain_cache)
    maps = {link_channel(t.target): t.comparison.maps["delta_e"] for t in terms}
    chain = list(maps.values()) + ([] if step_sum is None else [step_sum])
    tri = TriangleRecord(**triangle_excess(headline_delta_e, chain))

    def files(t):
        return None if maps_file is None else {"delta_e": maps_file, "channel": link_channel(t.target)}
    links = [term_record(t, files=files(t)) for t in terms[:-1]]
    return links, term_record(terms[-1], tri, files=files(terms[-1])), maps
