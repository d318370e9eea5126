"""The error budget: how much of a heuristic image's ΔE00 each cause accounts for.

The chain starts on the heuristic side (:mod:`compare.analysis.heuristic_chain`): the variant's
own shortcuts (interpolation, tessellation, specular model, gamma workflow and clamping, pixel
sampling), each removed by re-rendering with the heuristic itself (:func:`heuristic_terms`), then
the spectral link from the last heuristic image to ``model``, then the ladder's physical steps.

A scene's reference is a ladder of renders (:mod:`compare.reference.ladder`), each adding one
physical effect to the one before: ``model`` (the heuristic's own equation, evaluated
spectrally), ``brdf``, ``lights``, ``fog``, ``shadows``, ``global``. The budget of a heuristic
image ``H`` is the chain of comparisons

    ΔE(H, model), ΔE(model, s₁), ΔE(s₁, s₂), …, ΔE(sₖ₋₁, global)

over the *rendered* steps s₁ … sₖ in ladder order. A step the scene cannot show is not rendered
(its image is the previous step's), so the pair that jumps over it isolates the effect of its
upper step alone. In every pair the later (more physical) image is the reference of
:func:`compare.metrics.compare_images` and the earlier one the test, as in the headline
comparison, heuristic against ``global``.

The terms are not additive. ΔE is a distance, so per pixel the headline ΔE(H, global) is at most
the sum of the chain's terms (the triangle inequality) and usually less: two effects that
brighten and darken the same pixel partly cancel. For ΔE76 (Euclidean in CIELAB) that bound is
exact; CIEDE2000 is not a true metric and breaks it on a few pixels (:func:`triangle_excess`
counts them). The budget therefore says which effects are large, not what share of the total
each one "owns".

Noise. Each step carries its own noise floor (half-vs-half ΔE00 of its samples). The ΔE between
two noisy steps has the noise of both; :func:`pair_noise_floor` adds them in quadrature, which
is right for independent samples and an over-estimate when the steps share sample sequences
(correlated noise partly cancels in the difference), so a term reported as resolved is resolved.
A noiseless heuristic image against ``model`` is compared as any test against a reference
(:func:`compare_pair`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from compare.analysis.heuristic_chain import (
    HEURISTIC_EFFECTS,
    HEURISTIC_LINKS,
    MODEL_IMAGE,
    ChainCache,
    chain_settings,
    render_chain_image,
    spectral_effect,
)
from compare.core.errors import InputError
from compare.core.result import NoiseFloor, RenderResult
from compare.metrics.comparison import Comparison, compare_images
from compare.reference.ladder import STEP_NAMES, LadderStep

#: The name of the test image at the bottom of the chain.
HEURISTIC = "heuristic"

#: Link groups (docs/metrics.md §8): the heuristic's own shortcuts, the spectral link (heuristic
#: image -> ``model``) and the ladder's physical steps.
GROUPS = ("heuristic", "spectral", "physical")

#: Step name -> the effect that the pair ending at that step isolates (a step this table does
#: not name is labelled by its own name: :func:`effect_of`).
EFFECTS: dict[str, str] = {
    # the single link heuristic -> model of an image whose settings are unknown (error_budget)
    "model": "spectral vs RGB products (and the translation)",
    "brdf": "lobe normalisation",
    "coating": "Fresnel and coating",
    "lights": "light falloff / ambient / emitters",
    "fog": "fog distance and per-pixel fog",
    "shadows": "shadows",
    "global": "interreflection",
    "scattering": "scattering fog",
}


def effect_of(target: str) -> str:
    """The effect of the link ending at ``target``: a heuristic link's, a ladder step's, or the
    step's own name for a step :data:`EFFECTS` does not know yet."""
    return HEURISTIC_EFFECTS.get(target) or EFFECTS.get(target) or target


def link_group(target: str) -> str:
    """The :data:`GROUPS` entry of the link ending at ``target``."""
    if target in HEURISTIC_EFFECTS:
        return "heuristic"
    return "spectral" if target == MODEL_IMAGE else "physical"


@dataclass(frozen=True)
class BudgetTerm:
    """One link of the chain: the comparison of two consecutive rendered images.

    Attributes
    ----------
    source
        The earlier image: :data:`HEURISTIC` or a step name (the comparison's test).
    target
        The later step's name (the comparison's reference).
    effect
        What the pair isolates (:data:`EFFECTS` of ``target``).
    skipped
        Steps between ``source`` and ``target`` that the scene does not render (they equal
        ``source``), in ladder order.
    comparison
        :func:`compare.metrics.compare_images` of ``target``'s image (reference) and
        ``source``'s (test), without banding and FLIP; its ``stats`` carry the pair's noise floor.
    """

    source: str
    target: str
    effect: str
    skipped: tuple[str, ...]
    comparison: Comparison

    @property
    def key(self) -> str:
        """``"<source>-<target>"``, e.g. ``"model-brdf"``: an identifier for files and baselines."""
        return f"{self.source}-{self.target}"


def validate_ladder(ladder: Sequence[LadderStep]) -> tuple[LadderStep, ...]:
    """The ladder as a tuple, after checking its steps are :data:`STEP_NAMES` in order.

    Raises
    ------
    InputError
        Unknown or out-of-order step names, a repeated step, a ladder whose first step is not a
        rendered ``model``, or steps of different image sizes.
    """
    steps = tuple(ladder)
    if not steps:
        raise InputError("the effect ladder is empty: it needs at least the 'model' step")
    names = [s.name for s in steps]
    unknown = [n for n in names if n not in STEP_NAMES]
    if unknown:
        raise InputError(f"ladder steps {unknown} are not steps of the effect ladder {list(STEP_NAMES)}")
    order = [STEP_NAMES.index(n) for n in names]
    if order != sorted(set(order)):
        raise InputError(f"ladder steps {names} are not in the ladder's order {list(STEP_NAMES)} "
                         "(each at most once)")
    if names[0] != "model" or not steps[0].rendered:
        raise InputError(f"the ladder must start with a rendered 'model' step, got {names[0]!r}"
                         f"{'' if steps[0].rendered else ' (not rendered)'}")
    shapes = {tuple(s.result.xyz.shape) for s in steps}
    if len(shapes) > 1:
        raise InputError(f"ladder steps have different image sizes {sorted(shapes)}")
    return steps


def step_pairs(ladder: Sequence[LadderStep]) -> tuple[tuple[LadderStep, LadderStep, tuple[str, ...]], ...]:
    """Consecutive pairs of *rendered* steps, with the unrendered steps between them.

    Returns
    -------
    tuple of (earlier, later, skipped)
        ``skipped`` names the steps after ``earlier`` and before ``later`` that are not
        rendered. Unrendered steps after the last rendered one belong to no pair.
    """
    steps = validate_ladder(ladder)
    pairs = []
    prev, skipped = steps[0], []
    for s in steps[1:]:
        if not s.rendered:
            skipped.append(s.name)
            continue
        pairs.append((prev, s, tuple(skipped)))
        prev, skipped = s, []
    return tuple(pairs)


def pair_noise_floor(a: NoiseFloor | None, b: NoiseFloor | None) -> NoiseFloor | None:
    """The half-vs-half noise floor of the difference of two independently noisy images.

    Each image's own error is half its half-vs-half ΔE (:mod:`compare.metrics.pooling`);
    independent errors add in quadrature, so the pair's half-vs-half map is
    ``sqrt(map_a² + map_b²)`` (and likewise for the scalar mean and p95 when a map is missing:
    an approximation, since the mean of a root is not the root of the means).

    Parameters
    ----------
    a, b
        Noise floors of the two images (None: noiseless, e.g. a rasterised heuristic image).

    Returns
    -------
    NoiseFloor or None
        None when neither image has one; the other's when only one has.
    """
    if a is None or b is None:
        return b if a is None else a
    if a.map is not None and b.map is not None:
        m = np.hypot(np.asarray(a.map, dtype=np.float32), np.asarray(b.map, dtype=np.float32))
        return NoiseFloor(mean=float(np.mean(m)), p95=float(np.percentile(m, 95)), map=m)
    return NoiseFloor(mean=float(np.hypot(a.mean, b.mean)), p95=float(np.hypot(a.p95, b.p95)))


def compare_pair(reference: RenderResult, test: RenderResult) -> Comparison:
    """ΔE00 statistics of ``test`` against ``reference`` with both images' noise as the floor.

    A noiseless test (``noise_floor`` None: a rasterised heuristic image) is compared exactly as
    :func:`compare.metrics.compare_images` compares any test with a reference: with the
    reference's two halves when it carries them (noise-corrected values and intervals), else its
    noise floor. Two noisy images get :func:`pair_noise_floor` as the floor (the halves'
    correction models the reference's noise only, not the test's). Banding and FLIP are left
    out: the budget reads the pooled ΔE00 only, which keeps a link's cost to a few ΔE maps.
    """
    floor = None if test.noise_floor is None else pair_noise_floor(reference.noise_floor,
                                                                   test.noise_floor)
    return compare_images(reference, test, banding=False, flip=False, noise_floor=floor)


def step_terms(ladder: Sequence[LadderStep]) -> tuple[BudgetTerm, ...]:
    """The budget terms between rendered steps: the same for every heuristic variant of a scene."""
    return tuple(BudgetTerm(source=a.name, target=b.name, effect=effect_of(b.name), skipped=skipped,
                            comparison=compare_pair(b.result, a.result))
                 for a, b, skipped in step_pairs(ladder))


def model_term(ladder: Sequence[LadderStep], heuristic: RenderResult) -> BudgetTerm:
    """The first term: a heuristic (or OpenGL) image against the ``model`` step.

    Raises
    ------
    InputError
        An invalid ladder (:func:`validate_ladder`) or an image of another size.
    """
    model = validate_ladder(ladder)[0]
    return BudgetTerm(source=HEURISTIC, target=model.name, effect=EFFECTS[model.name], skipped=(),
                      comparison=compare_pair(model.result, heuristic))


def _skipped_links(source: str, target: str) -> tuple[str, ...]:
    """The heuristic links between the images ``source`` and ``target`` that a chain left out."""
    names = [lk.name for lk in HEURISTIC_LINKS]
    lo = names.index(source) + 1 if source in names else 0
    hi = names.index(target) if target in names else len(names)
    return tuple(names[lo:hi])


def heuristic_terms(scene, settings: dict, heuristic: RenderResult, model: RenderResult, *,
                    render=None, cache: ChainCache | None = None) -> tuple[BudgetTerm, ...]:
    """A variant's heuristic links and its spectral link, in the chain's fixed order.

    Parameters
    ----------
    scene
        The :class:`compare.scene.model.Scene` the variant was rendered from (same image size).
    settings
        The variant's renderer settings (``shading``, ``workflow``, ``specular``,
        ``tessellation``, optionally ``clamp``).
    heuristic
        The variant's own image (heuristic or OpenGL; an OpenGL variant's first link then also
        holds Mesa's ≤ 1/255 difference from the heuristic renderer).
    model
        The ladder's ``model`` step (its noise floor and halves are the spectral link's).
    render
        ``(scene, chain settings) -> RenderResult``; default
        :func:`compare.analysis.heuristic_chain.render_chain_image`.
    cache
        A :class:`compare.analysis.heuristic_chain.ChainCache` of the scene, shared by its
        variants (the images after the variant's own, and the links between them, are rendered
        and compared once); None: a fresh one.

    Returns
    -------
    tuple of BudgetTerm
        One per heuristic link the variant takes (:func:`compare.analysis.heuristic_chain.chain_settings`;
        each is ΔE00 of the later heuristic image, as reference, against the earlier one), then
        the last heuristic image against ``model`` (effect
        :func:`compare.analysis.heuristic_chain.spectral_effect`). ``skipped`` names the links
        not taken between the two images of a term.
    """
    render = render or render_chain_image
    cache = ChainCache() if cache is None else cache
    entries = chain_settings(scene, settings)
    # the variant's own image is never shared (an OpenGL variant's differs from the heuristic's)
    keys = [None] + [cache.key(s) for _, s in entries[1:]]
    images = [heuristic] + [cache.image(scene, s, render) for _, s in entries[1:]]

    def pair(i: int, later: RenderResult, later_key: str) -> Comparison:
        """Image ``i`` against a later image: once per scene when image ``i`` is a shared one."""
        def compute() -> Comparison:
            return compare_pair(later, images[i])
        return compute() if keys[i] is None else cache.link(keys[i], later_key, compute)
    terms = [BudgetTerm(source=entries[i][0], target=entries[i + 1][0], effect=effect_of(entries[i + 1][0]),
                        skipped=_skipped_links(entries[i][0], entries[i + 1][0]),
                        comparison=pair(i, images[i + 1], keys[i + 1]))
             for i in range(len(entries) - 1)]
    last = entries[-1][0]
    terms.append(BudgetTerm(source=last, target=MODEL_IMAGE, effect=spectral_effect(scene),
                            skipped=_skipped_links(last, MODEL_IMAGE),
                            comparison=pair(len(images) - 1, model, MODEL_IMAGE)))
    return tuple(terms)


def error_budget(ladder: Sequence[LadderStep], heuristic: RenderResult, *, scene=None,
                 settings: dict | None = None) -> tuple[BudgetTerm, ...]:
    """The whole chain for one heuristic image.

    With the ``scene`` and the variant's renderer ``settings``: its heuristic links and spectral
    link (:func:`heuristic_terms`) then :func:`step_terms`, the chain of docs/metrics.md §8.
    Without them (an image whose settings are unknown): the single link heuristic → ``model``
    (:func:`model_term`, its heuristic shortcuts and the spectral link in one) then the steps.
    """
    steps = step_terms(ladder)
    if scene is None or settings is None:
        return (model_term(ladder, heuristic), *steps)
    model = validate_ladder(ladder)[0].result
    return (*heuristic_terms(scene, settings, heuristic, model), *steps)


def triangle_excess(total: np.ndarray, terms: Sequence[np.ndarray]) -> dict[str, float | int]:
    """How often the per-pixel triangle bound ``total ≤ Σ terms`` fails, and by how much.

    Parameters
    ----------
    total
        (H, W) ΔE map of the heuristic against the last step (the headline comparison).
    terms
        (H, W) ΔE maps of the chain's terms, same pixels.

    Returns
    -------
    dict
        ``{"n": finite pixels, "frac_over": fraction of them where total exceeds the sum by more
        than 1e-3 ΔE (float32 rounding), "max_over": largest excess in ΔE, 0 when none}``.
    """
    total = np.asarray(total, dtype=np.float64)
    s = np.zeros_like(total)
    for t in terms:
        s += np.asarray(t, dtype=np.float64)
    ok = np.isfinite(total) & np.isfinite(s)
    excess = (total - s)[ok]
    n = int(excess.size)
    over = excess > 1e-3
    return {"n": n, "frac_over": float(np.count_nonzero(over)) / n if n else 0.0,
            "max_over": float(excess[over].max()) if np.any(over) else 0.0}
