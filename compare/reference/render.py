"""Rendering a reference: one step of the effect ladder, or the whole ladder (docs/reference.md).

Translate (:mod:`.steps`, :mod:`.translate`), pick the variant (:mod:`.variant`), render passes of
two independent halves until the noise target or the budget (:mod:`.passes`), cast pixel-centre
rays for object ids (:mod:`.object_ids`), cache (:mod:`.reference_cache`).
"""


from __future__ import annotations

import time
import warnings
from pathlib import Path

import numpy as np

from compare.core.bounds import MIN_REFERENCE_SPP
from compare.core.colour import linear_srgb_to_xyz, xyz_to_linear_srgb
from compare.core.distributed import task_mapper
from compare.core.errors import CacheError, InputError, NumericalWarning, RenderError
from compare.core.fingerprint import closure_fingerprint
from compare.core.result import RenderResult
from compare.reference import reference_cache as rcache
from compare.reference.ladder import HEADLINE_STEP, STEP_NAMES, LadderStep, check_step
from compare.reference.object_ids import coverage_maps, object_id_map
from compare.reference.pass_tasks import SceneJob, remote_render_calls, remote_render_pixel_calls
from compare.reference.passes import (
    DEFAULT_MAX_SPP,
    DEFAULT_NOISE_TARGET_P95,
    chunk_spp_for,
    power_of_4_at_most,
    run_passes,
)
from compare.reference.pixel_render import make_pixel_renderer
from compare.reference.steps import PATH_TRACED_STEPS, for_variant, plan_step, step_skip_reasons
from compare.reference.translate import TRANSLATION_VERSION, build_scene_dict, plan_fingerprint
from compare.reference.variant import VariantSelector
from compare.scene.model import Scene

__all__ = ["REFERENCE_SOURCES", "default_selector", "reference_ladder", "render_plan", "render_reference",
           "render_step", "rendered_step"]

_SELECTOR_HOLDER: dict[str, VariantSelector] = {}


def default_selector() -> VariantSelector:
    """The selector the public entry point uses: one probe per process, created on first use."""
    # A holder dict rather than a rebindable global keeps the per-process probe cache explicit.
    if "default" not in _SELECTOR_HOLDER:
        _SELECTOR_HOLDER["default"] = VariantSelector()
    return _SELECTOR_HOLDER["default"]


#: The modules that render a reference and decide when it stops (the noise rule's ΔE included):
#: the cache key holds the hash of their import closure
#: (:func:`compare.core.fingerprint.closure_fingerprint`), computed from the code, not listed.
REFERENCE_SOURCES = ("compare.reference.render",)


def reference_code_fingerprint(root: Path | None = None) -> str:
    """The hash of the code that makes a reference image or ladder step (64 hex digits)."""
    return closure_fingerprint(REFERENCE_SOURCES, root)


def _versions() -> dict[str, str]:
    import drjit as dr
    import mitsuba as mi
    return {"mitsuba": mi.__version__, "drjit": dr.__version__}


def _composite(film: np.ndarray, plan, coverage, miss_tr) -> np.ndarray:
    """Film (H, W, 4) XYZA -> (H, W, 3) XYZ with the background colour behind the objects.

    ``film_alpha``: the environment was hidden, alpha is the coverage; ``raycast``: the
    environment is visible where rays miss and is replaced by the background using the ray-grid
    coverage and the fog transmittance of the missing rays.
    """
    xyz = film[..., :3].astype(np.float64)
    bg = linear_srgb_to_xyz(np.asarray(plan.background_rgb, dtype=np.float64))
    if plan.compositing == "film_alpha":
        xyz = xyz + (1.0 - film[..., 3:4]) * bg
    elif plan.compositing == "raycast":
        env = linear_srgb_to_xyz(np.asarray(plan.environment_rgb, dtype=np.float64))
        xyz = xyz - miss_tr[..., None] * env + (1.0 - coverage[..., None]) * bg
    return xyz.astype(np.float32)


#: Most a lower ladder step may add to its own budget from what the steps before it left: the
#: shadows step of an environment-lit scene otherwise took 25 s of the main job beside its
#: headline's 15 (ambient_occlusion, cornell_box).
CARRY_SHARE = 0.5
#: Integrators whose passes accumulate (Monte Carlo path tracing, :func:`.passes.run_passes`).
PATH_TRACERS = ("path", "volpath", "ladder_path", "fog_path")
#: Whether path-traced steps render adaptive passes (samples where the noise is, :mod:`.adaptive`),
#: behind their gate (:func:`.passes._adaptive_pays`). Where the noise sits in part of the image
#: they pay (fog_exp, 256 px, 15 s: p95 1.23–1.44 with them against 1.53–1.59 plain; the Cornell
#: box in the main job 2.92–3.12 against 3.59); where it is spread evenly their kernel's
#: compilation is lost time (benchmarks/README.md), which the gate weighs.
ADAPTIVE_SAMPLING = True
#: Seconds of a render's budget kept for what follows the passes (compositing, the result).
TAIL_RESERVE_S = 0.1


#: Most spp of one ``ldsampler`` render call of a path tracer: one large low-discrepancy set
#: gains nothing in many dimensions and loses at the largest (Cornell box, 32², 4096 spp per
#: half: p95 1.82 in one call, 1.66 in sixteen calls of 256, 1.55 in sixty-four of 64).
LD_PATH_CHUNK_MAX = 256
#: Pixel-samples of one ``ldsampler`` render call of a path tracer (as the adaptive calls).
LD_PATH_CALL_SAMPLES = 1 << 21


def _chunk_spp(plan, pixels: int) -> int:
    """Spp of one render call of an accumulating pass.

    ``multijitter`` (stock path tracers): :func:`.passes.chunk_spp_for`, large calls, whose
    stratification it needs. ``ldsampler`` (the project's path tracers): the power of 4 that
    holds about :data:`LD_PATH_CALL_SAMPLES` (16 at the suite's 256 px, the pilot pass's own
    count, so no kernel is compiled for the chunks; a pass then ends close to the time budget),
    within [16, :data:`LD_PATH_CHUNK_MAX`]: its sets of 16 lose little (ambient_occlusion,
    96 px: p95 0.63 from sixteen calls of 16 against 0.63 from one of 256).
    """
    if plan.settings.get("sampler") != "ldsampler":
        return chunk_spp_for(pixels)
    return int(min(max(power_of_4_at_most(LD_PATH_CALL_SAMPLES / max(pixels, 1)), 16), LD_PATH_CHUNK_MAX))


def kernel_compile_s(history: list[dict]) -> float:
    """Seconds of code generation and back-end compilation in Dr.Jit kernel-history entries
    (``codegen_time``, ``backend_time``, in ms; absent where a kernel came from the cache)."""
    return sum(float(k.get("codegen_time", 0.0)) + float(k.get("backend_time", 0.0)) for k in history) / 1000.0


def _passes_budget(max_time_s: float | None, setup_s: float) -> float | None:
    """The passes' share of a render's time budget: what the scene's setup (load, object ids,
    coverage) left, less :data:`TAIL_RESERVE_S`, so the render as a whole holds its budget
    (the first pass always runs, so a budget the setup used up still gives one pass)."""
    if max_time_s is None:
        return None
    return max(max_time_s - setup_s - TAIL_RESERVE_S, 1e-3)


def _check_request(spp, max_time_s, noise_target_p95) -> None:
    if spp is not None and (not isinstance(spp, (int, np.integer)) or spp < MIN_REFERENCE_SPP):
        raise InputError(f"render_reference: spp = {spp!r} must be an integer >= {MIN_REFERENCE_SPP} "
                         "(two independent halves)")
    if max_time_s is not None and not max_time_s > 0:
        raise InputError(f"render_reference: max_time_s = {max_time_s!r} must be > 0")
    if noise_target_p95 is not None and not noise_target_p95 > 0:
        raise InputError(f"render_reference: noise_target_p95 = {noise_target_p95!r} must be > 0")


def render_reference(scene: Scene, *, up_to: str = HEADLINE_STEP, spp: int | None = None,
                     seed: int | None = None, noise_target_p95: float | None = None,
                     max_time_s: float | None = None, cache: bool = True,
                     cache_dir: str | Path | None = None, progress: bool = False,
                     tessellation: int | None = None,
                     selector: VariantSelector | None = None,
                     scheduler: str | None = None) -> RenderResult:
    """Render ``scene`` with Mitsuba 3 in a spectral variant, up to one step of the effect ladder.

    Parameters
    ----------
    scene
        A validated scene (colours linear sRGB).
    up_to
        The ladder step (:data:`.ladder.STEP_NAMES`) whose image is returned: the default
        :data:`.ladder.HEADLINE_STEP` is the headline reference (``scattering``, or ``global``
        standing for it in a scene without fog); lower steps take effects away
        (docs/reference.md). A step the scene cannot show returns the step below it; only the
        step whose image is returned is rendered (each step is an independent render, see
        :func:`.ladder.reference_ladder` for all of them).
    spp
        Total samples per pixel (both halves). Given alone: exactly one pass of ``spp`` rounded
        to 2 x a power of 4 (``ldsampler``). Given with ``noise_target_p95``: the budget.
        Default budget: ``scene.reference.spp``; else none when there is a time budget, else
        :data:`.passes.DEFAULT_MAX_SPP`.
    seed
        Base seed (default ``scene.reference.seed``).
    noise_target_p95
        Stop when the p95 ΔE00 between the halves is <= this (default
        ``scene.reference.noise_target_p95``, 0.5).
    max_time_s
        Time budget of the rendered step (default ``scene.reference.max_time_s``, none).
    cache, cache_dir
        Use the on-disk cache (default dir ``$COMPARE_CACHE_DIR`` or ``~/.cache/compare-shading``).
    progress
        Show a tqdm progress bar on stderr (default off: a library call draws nothing unless asked).
    tessellation
        Replace exact geometry by meshes of this tessellation (a study option).
    selector
        Variant selector (default: one probe per process).
    scheduler
        Render the passes' calls on Dask: ``"local"`` (a loopback cluster for this render) or
        a scheduler address ``tcp://host:port``; None renders in this process. The image is
        the same bit for bit (same seeds, calls accumulated in order).

    Returns
    -------
    RenderResult
        ``renderer="reference"``; ``xyz`` (H, W, 3) float32 CIE XYZ, display white Y = 1;
        ``framebuffer`` its linear sRGB (may be negative: out of gamut); ``object_id`` at pixel
        centres; ``spp``, ``noise_floor``, ``variant``, ``integrator``, ``left_out``;
        ``settings["ladder_step"]`` the step rendered; ``extras``: ``pass_times_s``,
        ``compile_s`` (of the pass time, kernel compilation: Dr.Jit's kernel history),
        ``passes``, ``stop_reason``, ``half_a_xyz``, ``half_b_xyz``, ``nonfinite``, ``cache``,
        ``ladder_step``.
    """
    return render_step(scene, up_to, spp=spp, seed=seed, noise_target_p95=noise_target_p95,
                       max_time_s=max_time_s, cache=cache, cache_dir=cache_dir, progress=progress,
                       tessellation=tessellation, selector=selector, scheduler=scheduler)


def render_plan(scene: Scene, step: str, *, spp: int | None = None, seed: int | None = None,
                noise_target_p95: float | None = None, max_time_s: float | None = None,
                cache: bool = True, cache_dir: str | Path | None = None, progress: bool = False,
                tessellation: int | None = None,
                selector: VariantSelector | None = None,
                scheduler: str | None = None) -> RenderResult:
    """Render ladder step ``step`` of ``scene`` (it must be one the scene can show).

    Parameters as :func:`render_reference`; this is its engine: translate, passes, cache.
    """

    if not isinstance(scene, Scene):
        raise InputError(f"render_reference: expected a Scene, got {type(scene).__name__}")
    _check_request(spp, max_time_s, noise_target_p95)
    rs = scene.reference
    fixed = spp if (spp is not None and noise_target_p95 is None) else None
    target = noise_target_p95 if noise_target_p95 is not None else (rs.noise_target_p95 or DEFAULT_NOISE_TARGET_P95)
    max_time_s = max_time_s if max_time_s is not None else rs.max_time_s
    # A cap the caller or the scene sets ends the render; the default cap only bounds a render
    # that has no time budget (with one, the time ends it).
    user_cap = spp if spp is not None else rs.spp
    budget = int(user_cap) if user_cap is not None else (DEFAULT_MAX_SPP if max_time_s is None else None)
    seed = int(seed if seed is not None else rs.seed)

    choice = (selector or default_selector()).choice()
    import mitsuba as mi
    mi.set_variant(choice.variant)
    plan = for_variant(plan_step(scene, step, tessellation=tessellation), scene, choice.variant,
                       tessellation=tessellation)
    request = {"fixed_spp": fixed, "target_p95": None if fixed else target,
               "max_spp": None if fixed else budget, "max_time_s": None if fixed else max_time_s,
               "seed": seed}
    key = rcache.cache_key({"scene": scene, "plan": plan_fingerprint(plan), "ladder_step": step,
                            "translation_version": TRANSLATION_VERSION,
                            # the code that makes the image: a change that forgets to bump
                            # TRANSLATION_VERSION must still miss the cache
                            "code": reference_code_fingerprint(),
                            "variant": choice.variant, "request": request, **_versions()})
    cdir = Path(cache_dir) if cache_dir is not None else rcache.default_cache_dir()
    cache_note = {"hit": False, "key": key, "enabled": bool(cache)}
    if cache:
        try:
            hit = rcache.load(cdir, key)
        except CacheError as exc:
            hit = None
            cache_note["corrupt"] = str(exc)      # re-rendered below and overwritten
        if hit is not None:
            return hit

    t0 = time.perf_counter()
    import drjit as dr
    try:
        mscene = mi.load_dict(build_scene_dict(mi, plan, 16))
    except Exception as exc:   # Mitsuba raises plain RuntimeError on a bad description
        raise RenderError(f"Mitsuba could not build the scene {scene.name!r} "
                          f"(ladder step {step!r}): {exc}") from exc
    W, H = scene.image.width, scene.image.height
    oid = object_id_map(mi, mscene, plan.shape_ids, W, H)
    coverage = miss_tr = None
    if plan.compositing == "raycast":
        sigma = (plan.settings.get("fog") or {}).get("sigma_t")
        coverage, miss_tr = coverage_maps(mi, mscene, plan.shape_ids, W, H, sigma)

    def render(n: int, s: int) -> np.ndarray:
        img = mi.render(mscene, spp=int(n), seed=int(s))
        out = np.array(img, dtype=np.float32)     # forces the launch to complete
        dr.sync_thread()
        return out

    # path tracing converges as n^-1/2 whatever the sampler: its passes add up (direct light
    # under ldsampler converges faster, so its passes are rendered afresh, larger)
    accumulate = plan.integrator in PATH_TRACERS
    # the pixel renderer needs a JIT variant (wide arrays); scalar renders whole frames
    adaptive = accumulate and ADAPTIVE_SAMPLING and not choice.variant.startswith("scalar")
    pixels_fn = pixel_calls = None
    if adaptive and scheduler is None:
        pixels_fn = make_pixel_renderer(mi, mscene)
    with task_mapper(scheduler) as mapper:
        job = SceneJob(scene, step, tessellation, choice.variant)
        calls = None if scheduler is None else remote_render_calls(mapper, job)
        if adaptive and scheduler is not None:
            pixel_calls = remote_render_pixel_calls(mapper, job)
        # Dr.Jit's kernel history gives the seconds spent compiling kernels during the passes
        # (a sample count or a pixel layout not seen before), so a render's time can be told
        # apart from its compiles without rendering it twice
        with dr.scoped_set_flag(dr.JitFlag.KernelHistory, True):
            dr.kernel_history()                     # drop entries from before this render
            res = run_passes(render, mask=oid >= 0, to_xyz=lambda f: _composite(f, plan, coverage, miss_tr),
                             seed=seed, noise_target_p95=None if fixed else target, max_spp=budget,
                             max_time_s=_passes_budget(max_time_s, time.perf_counter() - t0),
                             fixed_spp=fixed, progress=progress,
                             accumulate=accumulate, chunk_spp=_chunk_spp(plan, W * H), render_calls=calls,
                             render_pixels=pixels_fn, render_pixel_calls=pixel_calls,
                             # ldsampler's sets keep their quality in 16-spp slots (multijitter's
                             # do not): one kernel, the pixel renderer's, serves every pass
                             slots_only=plan.settings.get("sampler") == "ldsampler")
            compile_s = kernel_compile_s(dr.kernel_history())
    a = _composite(res.half_a, plan, coverage, miss_tr)
    b = _composite(res.half_b, plan, coverage, miss_tr)
    xyz = (0.5 * (a + b)).astype(np.float32)
    wall = time.perf_counter() - t0
    nonfinite = int((~np.isfinite(xyz)).any(axis=-1).sum())
    if nonfinite:
        warnings.warn(f"reference {scene.name!r} ({step}): {nonfinite} pixels are NaN/Inf (kept, "
                      "not repaired)", NumericalWarning, stacklevel=2)
    settings = dict(plan.settings)
    settings.update(variant=choice.variant, variant_reason=choice.reason, seed=seed,
                    request=request, **_versions())
    left = dict(plan.left_out)
    if choice.warning:
        left["variant"] = choice.warning
    result = RenderResult(
        framebuffer=xyz_to_linear_srgb(xyz).astype(np.float32), object_id=oid.astype(np.int32),
        xyz=xyz, wall_s=wall, settings=settings, renderer="reference", spp=2 * res.spp_per_half,
        noise_floor=res.noise, variant=choice.variant, integrator=plan.integrator, left_out=left,
        extras={"pass_times_s": [p.seconds for p in res.passes], "compile_s": compile_s,
                "passes": [vars(p) for p in res.passes], "stop_reason": res.stop_reason,
                "half_a_xyz": a, "half_b_xyz": b, "nonfinite": nonfinite,
                "noise_excluded_nonfinite": res.excluded_nonfinite, "cache": cache_note,
                # (H, W) int total samples per pixel (both halves): uneven after adaptive passes
                "spp_map": 2 * res.spp_map,
                "ladder_step": step})
    if cache and not rcache.store(cdir, key, result) and "corrupt" in cache_note:
        cache_note["not_replaced"] = True       # a read-only entry: said on the page, once per run
    return result


def rendered_step(scene, name: str) -> str:
    """The step whose image stands for ``name``: itself, or the nearest step below it that the
    scene can show (``model`` always can)."""
    skip = step_skip_reasons(scene)
    i = STEP_NAMES.index(check_step(name))
    while i > 0 and skip[STEP_NAMES[i]]:
        i -= 1
    return STEP_NAMES[i]


def render_step(scene, name: str, **kwargs) -> RenderResult:
    """The image of step ``name`` (rendered, or the step below it that stands for it)."""
    return render_plan(scene, rendered_step(scene, name), **kwargs)


def reference_ladder(scene, *, up_to: str = HEADLINE_STEP, step_max_time_s: float | None = None,
                     **kwargs) -> tuple[LadderStep, ...]:
    """Every step of ``scene``'s ladder up to ``up_to``, in order.

    Keyword arguments as :func:`compare.render_reference` (``max_time_s`` is each rendered
    step's own budget). A step the scene cannot show is not rendered: its ``result`` is the
    previous step's (the same object) and ``reason`` says why; each rendered step has its own
    passes, noise floor and cache entry. ``step_max_time_s`` is the time budget of each step
    below the headline (:data:`.ladder.HEADLINE_STEP`, or the step that stands for it), default ``max_time_s``:
    those steps are not path traced and converge in a fraction of the headline's time; what
    one of them leaves unused (it reached its target) goes to the next lower step, up to
    :data:`CARRY_SHARE` of a step's own budget.
    """
    skip = step_skip_reasons(scene)
    headline = rendered_step(scene, HEADLINE_STEP)
    carry = 0.0
    steps: list[LadderStep] = []
    for name in STEP_NAMES[: STEP_NAMES.index(check_step(up_to)) + 1]:
        if steps and skip[name]:
            prev = steps[-1]
            steps.append(LadderStep(name, False, prev.result, skip[name], prev.path_traced))
            continue
        # the step that stands for the headline keeps the headline's budget; a lower direct-light
        # step also gets what the lower steps before it left of theirs (they stopped at their
        # target), so the scene's total stays the sum of its budgets. A path-traced lower step
        # (a fog scene's global) gets its own budget only: it would spend any carry without
        # reaching its target, and the main job's time bound counts on it
        lower = name != headline and step_max_time_s is not None
        own = name in PATH_TRACED_STEPS
        kw = kwargs
        if lower:
            extra = 0.0 if own else min(carry, CARRY_SHARE * step_max_time_s)
            kw = {**kwargs, "max_time_s": step_max_time_s + extra}
        result = render_plan(scene, name, **kw)
        if lower:
            carry = max(0.0, kw["max_time_s"] - float(result.wall_s))
        steps.append(LadderStep(name, True, result, "",
                                name in PATH_TRACED_STEPS and result.integrator != "direct"))
    return tuple(steps)
