"""The Mitsuba 3 spectral reference renderer and its effect ladder (docs/reference.md).

``render_reference(scene, up_to=step)`` translates the scene for one step of the effect ladder
(:mod:`.steps`, :mod:`.translate`; :mod:`.ladder` the steps), picks the variant
(:mod:`.variant`), renders progressive passes of two independent halves until the noise target
or a budget is reached (:mod:`.passes`), casts pixel-centre rays for the object ids
(:mod:`.object_ids`) and caches the result (:mod:`.reference_cache`); :mod:`.render` is the engine. Only this package imports mitsuba and
drjit, lazily.

Mitsuba's variant is process-global state: ``render_reference`` calls ``mi.set_variant`` with
its choice every time and restores nothing; code that uses Mitsuba itself must set its own
variant afterwards.
"""

from compare.reference.render import (
                                      REFERENCE_SOURCES,
                                      default_selector,
                                      reference_ladder,
                                      render_plan,
                                      render_reference,
                                      render_step,
                                      rendered_step,
)
from compare.reference.variant import VariantSelector

__all__ = ["REFERENCE_SOURCES", "VariantSelector", "default_selector", "reference_ladder", "render_plan",
           "render_reference", "render_step", "rendered_step"]
