"""The stability study: each stiff case through both renderers, a verdict and its reason.

For every case of :mod:`compare.stability.cases` (docs/design.md §7, docs/stability.md):

1.  The case is written as a scene file and loaded; a :class:`compare.core.errors.SceneError` gives
    the verdict ``"rejected (invalid input)"`` with the loader's message.
2.  Heuristic renderer, per shading mode: non-finite pixel count at float32 and float64, and
    ΔE00 between the float32 and float64 images (rounding).
3.  The ΔE00 response of the float64 image to a 1e-6 relative perturbation of every float of
    the scene file (:func:`compare.stability.cases.perturb_document`): a smooth model responds
    with ΔE ~ 1e-4 (κ · 1e-6 · ~100 L* units for condition numbers κ ~ 1); a jump flags an
    instability or an ill-conditioned input.
4.  Reference renderer at increasing spp (independent seeds): non-finite count and the noise
    floor (ΔE00 between the two halves of the samples); the slope of log(noise) against
    log(spp) is −½ for plain Monte Carlo and steeper for low-discrepancy samplers.

Pixels whose pixel-centre coverage (``object_id``) differs between the two images of a pair are
a discrete rasterisation effect (an edge moved across a pixel centre), not a shading
instability; they are excluded from the ΔE statistics of that pair and counted separately.
Non-finite pixels are counted, excluded explicitly from the ΔE statistics, and decide the
verdict; they are never replaced in any image that is stored.
"""

from __future__ import annotations

import re
import tempfile
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from compare.core.bounds import STABILITY_SHADINGS, STABILITY_SPP
from compare.core.distributed import map_tasks
from compare.core.errors import CompareError, InputError, ReferenceUnavailableError, SceneError
from compare.core.provenance import provenance
from compare.core.records import (
    GLCheck,
    HeuristicCheck,
    PairStats,
    ReferenceCheck,
    ReferenceLevel,
    StabilityCaseRecord,
    StabilityStudyRecord,
    to_json,
)
from compare.heuristic import render_heuristic
from compare.metrics.delta_e import delta_E_CIE2000_XYZ
from compare.reference import render_reference
from compare.scene.load import load_scene
from compare.scene.meshes import scene_meshes
from compare.stability.cases import CASES, StabilityCase, get_case, perturb_document, write_case

#: 2: explicit ``outcome``/``reason`` fields instead of marker keys (compare.core.records).
SCHEMA_VERSION = 2

#: Relative size of the input perturbation: 16x float32's epsilon (6e-8), so the
#: perturbation is not lost in the float32 rounding of the inputs, yet far below any change a
#: user would make on purpose.
PERTURBATION_REL = 1e-6
#: A response above this (max ΔE00 over pixels with unchanged coverage) is a jump. A smooth,
#: well-conditioned pipeline responds with ~1e-4 (1e-6 relative change x ~100 L* units); 0.05
#: allows condition numbers up to ~500 and is still 20x below the JND of ΔE00 = 1.
JUMP_DE = 0.05
#: float32 vs float64 max ΔE00 above this is a precision problem: float32's epsilon 6e-8 through
#: ~100 operations gives ~1e-5 relative, i.e. ~1e-3 ΔE00 for well-conditioned pixels; 0.1 is 100x
#: that and 10x below the JND, so it only trips on real cancellation or an ill-conditioned term.
F32_DE = 0.1
#: A reference whose noise floor falls slower than spp^-0.35 is not converging (plain Monte
#: Carlo gives -0.5; a bias or fireflies flatten the curve towards 0). The margin below -0.5
#: covers the scatter of a 3-point fit on a 40 x 40 image (~±0.1 measured on the control case).
MIN_SLOPE = -0.35
#: Mesa (the heuristic renderer's oracle) vs heuristic max ΔE00 above this is a disagreement: 1/255
#: of an 8-bit step is ~0.4 ΔE00 at mid grey, the oracle tests' tolerance; 1.0 is a visible step.
#: Reported as a fact; it does not change the stability verdict (fidelity, not stability).
MESA_DE = 1.0
#: A scaled scene's reference may differ from its unit-scale control by more than 5 ΔE00 (a
#: visible difference) on at most this fraction of the pixels: both are rendered with the same
#: spp and seed, so noise alone stays far below it; a vanished contact shadow exceeds it.
SCALE_FRAC_ABOVE_5 = 0.01
#: A clamped framebuffer is a convex combination of values in [0, 1], computed in float32: its
#: rounding may step past 1 by a few ulps (2^-23 each); 1e-6 allows ~8 of them.
FB_ROUNDING = 1e-6
#: Noise floors below this (mean ΔE00) count as noise-free: no slope is fitted.
NOISE_FREE_DE = 1e-4

DEFAULT_SPP = STABILITY_SPP
DEFAULT_SHADINGS = STABILITY_SHADINGS


# ----------------------------------------------------------------------------- helpers


def nonfinite_pixels(result) -> int:
    """Pixels with any non-finite channel in the framebuffer or the XYZ image of ``result``."""
    bad = ~np.isfinite(np.asarray(result.framebuffer)).all(axis=-1)
    bad |= ~np.isfinite(np.asarray(result.xyz)).all(axis=-1)
    return int(bad.sum())


def pair_stats(a, b, referred: str = "display") -> PairStats:
    """ΔE00 statistics between two renders of the same case, coverage flips and non-finites excluded.

    ``referred``: the colour seam of :func:`compare.metrics.delta_e.delta_E_CIE2000_XYZ`
    (``"scene"`` keeps values above display white). A ΔE00 that is non-finite although both
    renders are finite is counted in ``nonfinite_metric`` (and left out of the statistics).

    Returns
    -------
    PairStats
        ``max``, ``p99``, ``mean`` (ΔE00 units), ``frac_above_5``; ``pixels``, ``coverage_changed``,
        ``nonfinite_excluded``, ``nonfinite_metric`` (counts in pixels).
    """
    xa, xb = np.asarray(a.xyz, np.float64), np.asarray(b.xyz, np.float64)
    finite = np.isfinite(xa).all(-1) & np.isfinite(xb).all(-1)
    same = np.asarray(a.object_id) == np.asarray(b.object_id)
    use = finite & same
    # The excluded pixels are zeroed in these private copies only so that the metric is
    # computable; they are masked out of every statistic below and counted.
    de = delta_E_CIE2000_XYZ(np.where(use[..., None], xa, 0.0), np.where(use[..., None], xb, 0.0),
                             referred=referred)
    bad_metric = use & ~np.isfinite(de)
    v = de[use & ~bad_metric]
    counts = {"coverage_changed": int((~same).sum()), "nonfinite_excluded": int((~finite).sum()),
              "nonfinite_metric": int(bad_metric.sum())}
    if v.size == 0:
        return PairStats(pixels=0, **counts)
    return PairStats(max=float(v.max()), p99=float(np.percentile(v, 99)), mean=float(v.mean()),
                     frac_above_5=float(np.mean(v > 5.0)), pixels=int(v.size), **counts)


def framebuffer_range(result) -> tuple[float | None, float | None]:
    """(min, max) over the finite framebuffer values of ``result`` (None, None if there are none)."""
    fb = np.asarray(result.framebuffer)
    fin = fb[np.isfinite(fb)]
    if fin.size == 0:
        return None, None
    return float(fin.min()), float(fin.max())


def _raised(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {exc}"


def convergence_slope(spp: list[int], noise: list[float]) -> float | None:
    """Least-squares slope of log(noise) against log(spp); None when noise-free or < 2 points."""
    pts = [(s, n) for s, n in zip(spp, noise) if n is not None and n > NOISE_FREE_DE]
    if len(pts) < 2:
        return None
    x = np.log([p[0] for p in pts])
    y = np.log([p[1] for p in pts])
    return float(np.polyfit(x, y, 1)[0])


def _skip_perturbation(path: tuple[str, ...]) -> bool:
    # A spot cutoff of exactly 90 or 180 sits on the boundary of its valid range ([0, 90] or the
    # sentinel 180): moving it by 1e-6 would make the input invalid, not perturbed. Fog start and
    # end are an ordered pair (end >= start): independent signs can invert an equal pair.
    if not path:
        return False
    return path[-1] == "spot_cutoff_deg" or path in (("fog", "start"), ("fog", "end"))


#: The study's temporary case directories (``tempfile.TemporaryDirectory(prefix="stability-<case>-")``):
#: left out of recorded messages, which then do not depend on where or when the case ran.
_CASE_DIR = re.compile(r"\S*/stability-[^/\s]+/")


def _record_warnings(caught: list[warnings.WarningMessage]) -> list[str]:
    return sorted({_CASE_DIR.sub("", f"{w.category.__name__}: {w.message}") for w in caught})


def _load(path: Path):

    return load_scene(path)


# ----------------------------------------------------------------------------- one case


def _dropped_faces(scene) -> int:
    """Faces of zero float64 area the mesh builder leaves out of ``scene`` (0 if it cannot build)."""

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")      # a cache miss repeats a warning the renders recorded
        try:
            return sum(m.dropped_faces for m in scene_meshes(scene))
        except CompareError:
            return 0


def _heuristic(scene, perturbed, control, shadings: tuple[str, ...],
               referred: str = "display") -> dict[str, HeuristicCheck]:

    out: dict[str, HeuristicCheck] = {}
    for shading in shadings:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                r32 = render_heuristic(scene, shading=shading, dtype="float32")
                r64 = render_heuristic(scene, shading=shading, dtype="float64")
            except CompareError as exc:
                out[shading] = HeuristicCheck(outcome="error", reason=_raised(exc))
                continue
            lo, hi = framebuffer_range(r32)
            rec: dict[str, Any] = {"nonfinite_f32": nonfinite_pixels(r32), "nonfinite_f64": nonfinite_pixels(r64),
                                   "framebuffer_min": lo, "framebuffer_max": hi,
                                   "f32_vs_f64": pair_stats(r64, r32, referred)}
            if perturbed is not None:
                try:
                    rp = render_heuristic(perturbed, shading=shading, dtype="float64")
                    rec["nonfinite_perturbed"] = nonfinite_pixels(rp)
                    rec["perturbation"] = pair_stats(r64, rp, referred)
                except CompareError as exc:
                    rec["perturbation"] = PairStats(outcome="error", reason=_raised(exc))
            if control is not None:
                try:
                    rc = render_heuristic(control, shading=shading, dtype="float64")
                    rec["vs_control"] = pair_stats(rc, r64, referred)
                except CompareError as exc:
                    rec["vs_control"] = PairStats(outcome="error", reason=_raised(exc))
        out[shading] = HeuristicCheck(**rec, warnings=_record_warnings(caught))
    return out


def _gl(scene) -> GLCheck:
    """Mesa's own answer (OSMesa llvmpipe, Gouraud, float32): its non-finite count and its ΔE00
    against the heuristic renderer, which is meant to compute exactly what Mesa computes."""
    try:
        from compare.gl import render_gl
        from compare.heuristic import render_heuristic
    except ImportError as exc:
        return GLCheck(outcome="unavailable", reason=_raised(exc))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            g = render_gl(scene, shading="gouraud")
        except (CompareError, OSError) as exc:
            return GLCheck(outcome="unavailable", reason=_raised(exc))
        try:
            h = render_heuristic(scene, shading="gouraud", dtype="float32")
        except CompareError as exc:
            return GLCheck(nonfinite=nonfinite_pixels(g), vs_heuristic=PairStats(outcome="error", reason=_raised(exc)))
    return GLCheck(nonfinite=nonfinite_pixels(g), vs_heuristic=pair_stats(g, h),
                   path=(g.extras or {}).get("path"), warnings=_record_warnings(caught))


def _reference_vs_control(scene, control, spp: int, seed: int, cache: bool,
                          cache_dir: str | None) -> PairStats:
    """The reference of ``scene`` against the reference of its ``control`` (same spp and seed)."""

    kw = {"spp": spp, "seed": seed, "noise_target_p95": None, "cache": cache, "cache_dir": cache_dir,
          "progress": False}
    try:
        a = render_reference(control, **kw)
        b = render_reference(scene, **kw)
    except ReferenceUnavailableError as exc:
        return PairStats(outcome="unavailable", reason=str(exc))
    except CompareError as exc:
        return PairStats(outcome="error", reason=_raised(exc))
    return pair_stats(a, b)


def _reference(scene, spp_levels: tuple[int, ...], seed: int, cache: bool,
               cache_dir: str | None) -> ReferenceCheck:

    levels: list[ReferenceLevel] = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for i, spp in enumerate(spp_levels):
            try:
                r = render_reference(scene, spp=spp, seed=seed + i, noise_target_p95=None, cache=cache,
                                     cache_dir=cache_dir, progress=False)
            except ReferenceUnavailableError as exc:
                return ReferenceCheck(outcome="unavailable", reason=str(exc))
            except CompareError as exc:
                return ReferenceCheck(outcome="error", reason=_raised(exc), levels=levels)
            nf = r.noise_floor
            levels.append(ReferenceLevel(spp=int(r.spp or spp), seed=seed + i, nonfinite=nonfinite_pixels(r),
                                         noise_floor_mean=None if nf is None else float(nf.mean),
                                         noise_floor_p95=None if nf is None else float(nf.p95),
                                         variant=r.variant, integrator=r.integrator))
    slope = convergence_slope([lv.spp for lv in levels], [lv.noise_floor_mean for lv in levels])
    return ReferenceCheck(levels=levels, slope=slope, nonfinite=sum(lv.nonfinite for lv in levels),
                          warnings=_record_warnings(caught))


def _heuristic_bounds(shading: str, h: dict[str, Any]) -> list[str]:
    """Problems of one shading mode's bounds: a clamped framebuffer outside [0, 1], a metric NaN."""
    out = []
    lo, hi = h.get("framebuffer_min"), h.get("framebuffer_max")
    if lo is not None and (lo < -FB_ROUNDING or hi > 1.0 + FB_ROUNDING):
        out.append(f"{shading}: clamped framebuffer spans [{lo:.4g}, {hi:.4g}], outside [0, 1]")
    for what in ("f32_vs_f64", "perturbation", "vs_control"):
        n = (h.get(what) or {}).get("nonfinite_metric")
        if n:
            out.append(f"{shading}: {n} non-finite ΔE00 between finite renders ({what})")
    return out


@dataclass
class _Findings:
    """What :func:`verdict` gathers from a case's record: problems (make it unstable) and facts."""

    problems: list[str] = field(default_factory=list)
    facts: list[str] = field(default_factory=list)
    nonfinite: int = 0
    f32_max: float = 0.0
    pert_max: float = 0.0
    control_max: float | None = None


def _heuristic_findings(case: StabilityCase, rec: dict[str, Any], out: _Findings) -> None:
    """Each shading's non-finite count, float32-vs-float64 ΔE, perturbation and control response."""
    for shading, h in rec["heuristic"].items():
        if h["outcome"] != "ok":
            out.problems.append(f"heuristic {shading} raised {h['reason']}")
            continue
        out.nonfinite += h["nonfinite_f32"] + h["nonfinite_f64"] + (h["nonfinite_perturbed"] or 0)
        out.problems += _heuristic_bounds(shading, h)
        m = h["f32_vs_f64"]["max"]
        if m is not None:
            out.f32_max = max(out.f32_max, m)
            if m > F32_DE:
                out.problems.append(f"{shading}: f32 vs f64 ΔE00 max {m:.3g} > {F32_DE}")
        p = h["perturbation"] or {}
        if p and p["outcome"] != "ok":
            out.problems.append(f"{shading}: perturbed input failed: {p['reason']}")
        elif p.get("max") is not None:
            out.pert_max = max(out.pert_max, p["max"])
            if p["max"] > JUMP_DE:
                out.problems.append(f"{shading}: 1e-6 perturbation moves ΔE00 by {p['max']:.3g} (jump)")
        c = h["vs_control"] or {}
        if c.get("max") is not None:
            out.control_max = max(out.control_max or 0.0, c["max"])
            if c["max"] > F32_DE:
                out.problems.append(f"{shading}: ΔE00 max {c['max']:.3g} against the control case {case.control}")


def _scale_findings(case: StabilityCase, rec: dict[str, Any], out: _Findings) -> None:
    """Dropped faces, and the reference against its control case (a scaled scene)."""
    if rec.get("dropped_faces"):
        out.facts.append(f"{rec['dropped_faces']} zero-area faces dropped at load")
    rvc = rec.get("reference_vs_control") or {}
    if rvc.get("frac_above_5") is not None:
        out.facts.append(f"reference vs {case.control}: {100 * rvc['frac_above_5']:.2f} % of pixels above "
                         f"5 ΔE00 (max {rvc['max']:.3g})")
        if rvc["frac_above_5"] > SCALE_FRAC_ABOVE_5:
            out.problems.append(f"reference differs from {case.control} by > 5 ΔE00 on "
                                f"{100 * rvc['frac_above_5']:.2f} % of pixels (allowed "
                                f"{100 * SCALE_FRAC_ABOVE_5:g} %)")
    elif rvc and rvc.get("outcome") not in (None, "ok", "unavailable"):
        out.problems.append(f"reference vs control failed: {rvc['reason']}")


def _mesa_facts(rec: dict[str, Any], out: _Findings) -> None:
    gl = rec["gl"]
    if gl["nonfinite"] is None:
        return
    vs = gl["vs_heuristic"] or {}
    if vs.get("max") is not None:
        out.facts.append(f"Mesa: {gl['nonfinite']} non-finite, vs heuristic ΔE00 max {vs['max']:.3g}"
                         + (" (differs from the oracle)" if vs["max"] > MESA_DE else ""))
    else:
        out.facts.append(f"Mesa: {gl['nonfinite']} non-finite")


def _reference_findings(ref: dict[str, Any], out: _Findings) -> None:
    """The reference's outcome and the slope of its noise against spp."""
    if ref["outcome"] == "not_run":
        out.facts.append("reference not run")
    elif ref["outcome"] == "unavailable":
        out.facts.append(f"reference unavailable ({ref['reason']})")
    elif ref["outcome"] != "ok":
        out.problems.append(f"reference raised {ref['reason']}")
    elif ref["slope"] is None:
        out.facts.append("reference noise-free (no slope)")
    else:
        slope = ref["slope"]
        out.facts.append(f"reference slope {slope:.2f}")
        if slope > MIN_SLOPE:
            out.problems.append(f"reference noise falls as spp^{slope:.2f}, slower than spp^{MIN_SLOPE}")


def _diagnosis(out: _Findings) -> None:
    """Why an unstable case is unstable: the model's own discontinuity, or precision loss."""
    if out.pert_max > JUMP_DE and out.f32_max <= F32_DE:
        # float32 and float64 agree, yet a 1e-6 change of the input moves the image: the lighting
        # model itself is discontinuous or singular at this input (e.g. the n·l > 0 gate of a
        # specular term that is 1 for shininess 0), which no precision can fix.
        out.problems.append("float32 = float64 here, so the jump is the model's own discontinuity at this input")
    elif out.f32_max > F32_DE:
        out.problems.append("float32 and float64 disagree: precision loss at this input")


def verdict(case: StabilityCase, rec: dict[str, Any]) -> tuple[str, str]:
    """The case's verdict (``"stable"``, ``"unstable"``, ``"rejected (invalid input)"``) and reason.

    ``rec`` is the case's record in its JSON form (:class:`compare.core.records.StabilityCaseRecord`
    through :func:`compare.core.records.to_json`), as in ``stability.json``.
    """
    if not rec["loaded"]:
        if case.expect_valid is True:
            return "rejected (invalid input)", f"UNEXPECTED: a valid case was rejected: {rec['load_error']}"
        return "rejected (invalid input)", rec["load_error"]
    if case.expect_valid is False:
        return "unstable", "invalid input was accepted by the loader (it must be rejected with a clear error)"
    out = _Findings()
    _heuristic_findings(case, rec, out)
    ref = rec["reference"]
    if ref["outcome"] == "ok":
        out.nonfinite += ref["nonfinite"]
    _scale_findings(case, rec, out)
    if out.nonfinite:
        out.problems.insert(0, f"{out.nonfinite} non-finite pixels")
    out.facts.append(f"{out.nonfinite} non-finite")
    out.facts.append(f"f32 vs f64 ΔE00 max {out.f32_max:.3g}")
    out.facts.append(f"perturbation response {out.pert_max:.3g} ({'jump' if out.pert_max > JUMP_DE else 'smooth'})")
    _mesa_facts(rec, out)
    if rec["perturbation_load_error"]:
        out.facts.append(f"perturbed file rejected by the loader, no perturbation response "
                         f"({rec['perturbation_load_error']})")
    if out.control_max is not None:
        out.facts.append(f"vs {case.control} ΔE00 max {out.control_max:.3g}")
    _reference_findings(ref, out)
    _diagnosis(out)
    reason = "; ".join(out.facts)
    if out.problems:
        return "unstable", "; ".join(out.problems) + " — " + reason
    return "stable", reason


def run_case(item: dict[str, Any]) -> dict[str, Any]:
    """Study one case. Module level and driven by a plain dict: picklable for Dask.

    ``item``: ``name`` (a case name), ``spp`` (tuple of reference spp levels, empty: no
    reference), ``seed``, ``shadings``, ``cache`` and ``cache_dir`` (reference cache), ``gl``
    (also draw it through Mesa, default True).
    """
    case = get_case(item["name"])
    t0 = time.perf_counter()
    rec: dict[str, Any] = {"name": case.name, "description": case.description,
                           "expect_valid": case.expect_valid}
    rng = np.random.default_rng(int(item.get("seed", 0)) + 1)
    with tempfile.TemporaryDirectory(prefix=f"stability-{case.name}-") as tmp:
        tmp_path = Path(tmp)
        try:
            scene = _load(write_case(case, tmp_path))
        except SceneError as exc:
            rec.update(loaded=False, load_error=str(exc).replace(str(tmp_path) + "/", ""))
        else:
            rec.update(loaded=True, load_error=None)
            try:
                pdoc = perturb_document(case.document, PERTURBATION_REL, rng, skip=_skip_perturbation)
                perturbed = _load(write_case(case, tmp_path / "perturbed", pdoc))
            except SceneError as exc:
                perturbed = None
                rec["perturbation_load_error"] = str(exc).replace(str(tmp_path) + "/", "")
            control = None
            if case.control:
                control = _load(write_case(get_case(case.control), tmp_path / "control"))
            rec["heuristic"] = _heuristic(scene, perturbed, control, tuple(item["shadings"]), case.referred)
            # after the renders: they built the meshes and recorded the builder's warnings
            rec["dropped_faces"] = _dropped_faces(scene)
            rec["gl"] = _gl(scene) if item.get("gl", True) else GLCheck(outcome="not_run")
            spp = tuple(item.get("spp", ()))
            seed, cache, cache_dir = int(item.get("seed", 0)), bool(item.get("cache", True)), item.get("cache_dir")
            rec["reference"] = (_reference(scene, spp, seed, cache, cache_dir)
                                if spp else ReferenceCheck(outcome="not_run"))
            if spp and control is not None and case.reference_control:
                rec["reference_vs_control"] = _reference_vs_control(scene, control, spp[-1], seed, cache,
                                                                    cache_dir)
    rec.setdefault("perturbation_load_error", None)
    rec.setdefault("heuristic", {})
    rec.setdefault("gl", GLCheck(outcome="not_run"))
    rec.setdefault("reference", ReferenceCheck(outcome="not_run"))
    verdict_, reason = verdict(case, to_json(rec))
    return to_json(StabilityCaseRecord(**rec, verdict=verdict_, reason=reason, wall_s=time.perf_counter() - t0))


# ----------------------------------------------------------------------------- the study


def run_stability(names: list[str] | tuple[str, ...] | None = None, *, spp: tuple[int, ...] = DEFAULT_SPP,
                  seed: int = 0, shadings: tuple[str, ...] = DEFAULT_SHADINGS, cache: bool = True,
                  cache_dir: str | None = None, scheduler: str | None = None, gl: bool = True,
                  progress: bool = False) -> dict[str, Any]:
    """Run the stability study.

    Parameters
    ----------
    names
        Case names (default: all of :data:`compare.stability.cases.CASES`, in that order).
    spp
        Reference spp levels (increasing, each >= 2 so that it has two halves); empty: no reference.
    seed
        Base seed of the reference levels (level i uses ``seed + i``) and of the perturbation signs.
    shadings
        Heuristic shading modes studied.
    cache, cache_dir
        The reference's render cache.
    scheduler
        :func:`compare.core.distributed.map_tasks` scheduler (None: serial). Results do not depend on it.
    gl
        Also draw each case through Mesa (OSMesa llvmpipe) when it is available.
    progress
        A progress bar over the cases on stderr (serial runs only; default off).

    Returns
    -------
    dict
        ``{"schema_version", "provenance", "settings", "thresholds", "cases": [...], "counts"}``;
        each case has ``verdict`` and ``reason``.
    """

    selected = [c.name for c in CASES] if not names else [get_case(n).name for n in names]
    spp = tuple(int(s) for s in spp)
    if any(s < 2 for s in spp) or list(spp) != sorted(set(spp)):
        raise InputError(f"--spp levels must be strictly increasing integers >= 2, got {list(spp)}")
    items = [{"name": n, "spp": spp, "seed": seed, "shadings": tuple(shadings), "cache": cache,
              "cache_dir": cache_dir, "gl": gl} for n in selected]

    started = time.time()
    t0 = time.perf_counter()
    if progress and scheduler is None:
        import sys

        from tqdm import tqdm
        cases = [run_case(it) for it in tqdm(items, desc="stability", unit="case", file=sys.stderr, leave=False)]
    else:
        cases = map_tasks(run_case, items, scheduler=scheduler)
    counts: dict[str, int] = {}
    for c in cases:
        counts[c["verdict"]] = counts.get(c["verdict"], 0) + 1
    return to_json(StabilityStudyRecord(
        schema_version=SCHEMA_VERSION, provenance=provenance(started),
        settings={"cases": selected, "spp": list(spp), "seed": seed, "shadings": list(shadings),
                  "perturbation_rel": PERTURBATION_REL, "scheduler": scheduler, "gl": gl},
        thresholds={"jump_de": JUMP_DE, "f32_de": F32_DE, "min_slope": MIN_SLOPE, "mesa_de": MESA_DE,
                    "noise_free_de": NOISE_FREE_DE},
        cases=cases, counts=counts, wall_s=time.perf_counter() - t0))

