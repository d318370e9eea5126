"""The effect ladder: the reference as a sequence of renders, each adding one physical effect.

``model``   the heuristic's own equation (OpenGL lights, attenuation, spot factor, unnormalised
            lobe, Ka·ambient, emission, no visibility, OpenGL's fog blend), evaluated spectrally;
``brdf``    energy-conserving microfacet lobe instead of the unnormalised one;
``lights``  physical emitters: inverse-square falloff, ambient as an environment, emission as
            area lights that light their neighbours;
``fog``     a homogeneous participating medium on every path (scenes with fog);
``shadows`` visibility of lights and environment;
``global``  interreflection: full light transport (the headline reference).

A step whose effect a scene cannot show is not rendered: it equals the step before, and its
``reason`` says why.
"""

from __future__ import annotations

from dataclasses import dataclass

from compare.result import RenderResult

#: The steps in order; each adds one effect to the one before.
STEP_NAMES: tuple[str, ...] = ("model", "brdf", "lights", "fog", "shadows", "global")


@dataclass(frozen=True)
class LadderStep:
    """One rung of the effect ladder.

    Attributes
    ----------
    name
        One of :data:`STEP_NAMES`.
    rendered
        False when the scene cannot show this step's effect; ``result`` is then the previous
        step's result (the same object) and ``reason`` says why.
    result
        The step's image (``renderer="reference"``), with its own noise floor and passes.
    reason
        Why the step was not rendered ("" when it was).
    path_traced
        True when the step's estimator traces paths (Monte Carlo noise at 1/√n): the steps
        without it converge to p95 ≤ 0.5 ΔE00 cheaply and are the converged images that
        smooth-gradient masks may use.
    """

    name: str
    rendered: bool
    result: RenderResult
    reason: str = ""
    path_traced: bool = False


def check_step(name: str) -> str:
    """``name`` if it is a ladder step, else :class:`~compare.errors.InputError` listing them."""
    from compare.errors import InputError
    if name not in STEP_NAMES:
        raise InputError(f"up_to = {name!r} is not a step of the effect ladder; allowed: "
                         f"{', '.join(STEP_NAMES)}")
    return name


def rendered_step(scene, name: str) -> str:
    """The step whose image stands for ``name``: itself, or the nearest step below it that the
    scene can show (``model`` always can)."""
    from compare.reference.steps import step_skip_reasons
    skip = step_skip_reasons(scene)
    i = STEP_NAMES.index(check_step(name))
    while i > 0 and skip[STEP_NAMES[i]]:
        i -= 1
    return STEP_NAMES[i]


def render_step(scene, name: str, **kwargs) -> RenderResult:
    """The image of step ``name`` (rendered, or the step below it that stands for it)."""
    from compare.reference import render_plan
    return render_plan(scene, rendered_step(scene, name), **kwargs)


def reference_ladder(scene, *, up_to: str = "global", step_max_time_s: float | None = None,
                     **kwargs) -> tuple[LadderStep, ...]:
    """Every step of ``scene``'s ladder up to ``up_to``, in order.

    Keyword arguments as :func:`compare.render_reference` (``max_time_s`` is each rendered
    step's own budget). A step the scene cannot show is not rendered: its ``result`` is the
    previous step's (the same object) and ``reason`` says why; each rendered step has its own
    passes, noise floor and cache entry. ``step_max_time_s`` is the time budget of each step
    below the headline (``global``, or the step that stands for it), default ``max_time_s``:
    those steps are not path traced and converge in a fraction of the headline's time; what
    one of them leaves unused (it reached its target) goes to the next lower step.
    """
    from compare.reference import render_plan
    from compare.reference.steps import PATH_TRACED_STEPS, step_skip_reasons
    skip = step_skip_reasons(scene)
    headline = rendered_step(scene, "global")
    carry = 0.0
    steps: list[LadderStep] = []
    for name in STEP_NAMES[: STEP_NAMES.index(check_step(up_to)) + 1]:
        if steps and skip[name]:
            prev = steps[-1]
            steps.append(LadderStep(name, False, prev.result, skip[name], prev.path_traced))
            continue
        # the step that stands for global (the headline) keeps the headline's budget; a lower
        # step also gets what the lower steps before it left of theirs (they stopped at their
        # target), so the scene's total stays the sum of its budgets
        lower = name != headline and step_max_time_s is not None
        kw = {**kwargs, "max_time_s": step_max_time_s + carry} if lower else kwargs
        result = render_plan(scene, name, **kw)
        if lower:
            carry = max(0.0, kw["max_time_s"] - float(result.wall_s))
        steps.append(LadderStep(name, True, result, "",
                                name in PATH_TRACED_STEPS and result.integrator != "direct"))
    return tuple(steps)
