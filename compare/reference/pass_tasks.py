"""The render calls of reference passes as tasks for Dask workers.

A pass is a list of independent ``mi.render(scene, spp, seed)`` calls (:func:`.passes.pass_calls`).
:func:`remote_render_calls` sends them to a Dask scheduler and returns the films in call order, so
:func:`.passes.run_passes` accumulates them exactly as it does the serial calls: the same seeds
give the same image bit for bit (Mitsuba's box-filtered render is deterministic for a seed).

Each worker process builds the Mitsuba scene of a task once (translate, register the project's
plugins, ``load_dict``) and keeps the last few, keyed by the plan's fingerprint and the variant,
so a pass of many calls pays it once per worker.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from compare.reference.pixel_render import make_pixel_renderer
from compare.reference.steps import for_variant, plan_step
from compare.reference.translate import build_scene_dict, plan_fingerprint
from compare.scene.model import Scene

#: Loaded scenes a worker keeps (a ladder has up to six steps per scene).
WORKER_SCENES = 8
_WORKER_HOLDER: dict[str, dict] = {}


@dataclass(frozen=True)
class SceneJob:
    """What a worker needs to rebuild the Mitsuba scene of one ladder step of one scene."""

    scene: Scene
    step: str
    tessellation: int | None
    variant: str


def _worker_scene(job: SceneJob):
    """The loaded Mitsuba scene of ``job`` in this worker process (built on first use)."""
    import mitsuba as mi

    mi.set_variant(job.variant)
    plan = for_variant(plan_step(job.scene, job.step, tessellation=job.tessellation), job.scene,
                       job.variant, tessellation=job.tessellation)
    key = f"{job.variant}:{job.step}:{plan_fingerprint(plan)}"
    scenes = _WORKER_HOLDER.setdefault("scenes", {})
    if key not in scenes:
        if len(scenes) >= WORKER_SCENES:
            scenes.pop(next(iter(scenes)))
        scenes[key] = mi.load_dict(build_scene_dict(mi, plan, 16))
    return scenes[key]


def render_call(task: tuple[SceneJob, int, int]) -> np.ndarray:
    """One render call on a worker: ``(job, spp, seed) -> (H, W, C) float32`` film."""
    import drjit as dr
    import mitsuba as mi
    job, n, seed = task
    mscene = _worker_scene(job)
    out = np.array(mi.render(mscene, spp=int(n), seed=int(seed)), dtype=np.float32)
    dr.sync_thread()
    return out


def render_pixels_call(task: tuple[SceneJob, np.ndarray, int, int]) -> tuple[np.ndarray, np.ndarray]:
    """One adaptive call on a worker: ``(job, pixels, spp, seed) -> (sums, counts)``
    (:func:`.pixel_render.make_pixel_renderer`)."""
    import mitsuba as mi

    job, pixels, n, seed = task
    mscene = _worker_scene(job)
    renderers = _WORKER_HOLDER.setdefault("pixel_renderers", {})
    if id(mscene) not in renderers:
        renderers.clear()              # one at a time: a renderer holds its scene
        renderers[id(mscene)] = make_pixel_renderer(mi, mscene)
    return renderers[id(mscene)](pixels, int(n), int(seed))


def remote_render_pixel_calls(mapper: Callable, job: SceneJob):
    """``render_pixel_calls`` for :func:`.passes.run_passes`: each ``(pixels, spp, seed)`` call
    of an adaptive pass as a task of ``mapper``, results in call order."""
    return lambda calls: mapper(render_pixels_call, [(job, p, int(n), int(s)) for p, n, s in calls])


def remote_render_calls(mapper: Callable, job: SceneJob) -> Callable[[list[tuple[int, int]]], list[np.ndarray]]:
    """``render_calls`` for :func:`.passes.run_passes` that runs each call as a task of ``mapper``
    (:func:`compare.core.distributed.task_mapper`)."""
    return lambda calls: mapper(render_call, [(job, int(n), int(s)) for n, s in calls])
