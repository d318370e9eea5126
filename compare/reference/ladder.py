"""The effect ladder: the reference as a sequence of renders, each adding one physical effect.

``model``   the heuristic's own equation (OpenGL lights, attenuation, spot factor, unnormalised
            lobe, Ka·ambient, emission, no visibility, OpenGL's fog blend), evaluated spectrally;
``brdf``    energy-conserving microfacet lobe instead of the unnormalised one (a Fresnel-free
            conductor of albedo Ks);
``coating`` Fresnel: the physical material, a diffuse base under a rough dielectric coating
            (a metal: a conductor with a complex index);
``lights``  physical emitters: inverse-square falloff, ambient as an environment, emission as
            area lights that light their neighbours;
``fog``     OpenGL's fog blend evaluated on the true rays: a closed-form medium of source
            radiance C_fog on every path (scenes with fog);
``shadows`` visibility of lights and environment;
``global``  interreflection: full light transport (in a closed scene ambient is dropped here:
            it stood for this light);
``scattering`` scattering fog: the medium scatters the scene's own light (``fog_path``: the
            homogeneous medium in closed form); the headline reference of a fog scene.

The headline reference is :data:`HEADLINE_STEP`, or the step below it that stands for it
(``global`` in a scene without fog).

A step whose effect a scene cannot show is not rendered: it equals the step before, and its
``reason`` says why.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:           # the command line's help imports this module: no numpy at import
    from compare.core.result import RenderResult

#: The steps in order; each adds one effect to the one before.
STEP_NAMES: tuple[str, ...] = ("model", "brdf", "coating", "lights", "fog", "shadows", "global",
                               "scattering")
#: The last step: its image (or the one standing for it) is the headline reference.
HEADLINE_STEP = STEP_NAMES[-1]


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
    """``name`` if it is a ladder step, else :class:`~compare.core.errors.InputError` listing them."""
    from compare.core.errors import InputError
    if name not in STEP_NAMES:
        raise InputError(f"up_to = {name!r} is not a step of the effect ladder; allowed: "
                         f"{', '.join(STEP_NAMES)}")
    return name
