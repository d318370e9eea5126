"""The Mitsuba 3 spectral reference renderer and its effect ladder (docs/reference.md).

``render_reference(scene, up_to=step)`` translates the scene for one step of the effect ladder
(:mod:`.steps`, :mod:`.translate`; :mod:`.ladder` the steps), picks the variant
(:mod:`.variant`), renders progressive passes of two independent halves until the noise target
or a budget is reached (:mod:`.passes`), casts pixel-centre rays for the object ids
(:mod:`.object_ids`) and caches the result (:mod:`.reference_cache`); :mod:`.render` is the
engine. Mitsuba and Dr.Jit are imported lazily, inside the functions that render.

Mitsuba's variant is process-global state: ``render_reference`` calls ``mi.set_variant`` with
its choice every time and restores nothing; code that uses Mitsuba itself must set its own
variant afterwards.
"""

from compare.core.lazy import lazy_exports

#: Public name -> its module, imported on first use: ``compare.reference.ladder`` (the step names,
#: which the command line's help needs) must not pull in numpy or the renderer.
_EXPORTS = {
    "REFERENCE_SOURCES": "compare.reference.render",
    "default_selector": "compare.reference.render",
    "reference_ladder": "compare.reference.render",
    "render_plan": "compare.reference.render",
    "render_reference": "compare.reference.render",
    "render_step": "compare.reference.render",
    "rendered_step": "compare.reference.render",
    "VariantSelector": "compare.reference.variant",
}

__all__ = ["REFERENCE_SOURCES", "VariantSelector", "default_selector", "reference_ladder", "render_plan",
           "render_reference", "render_step", "rendered_step"]


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())
