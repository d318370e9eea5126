"""The peak memory of a run, estimated before rendering, and the budget it must fit.

A scene the schema accepts can still need more memory than the machine has (a 4096 x 4096
image, a sphere tessellated 4096 times): the run would swap or be killed by the kernel half way.
:func:`estimate_scene_peak` bounds the peak resident memory of one scene's run from what drives
it, and :func:`check_memory_budget` refuses a run above the budget before anything is rendered.

The model is linear, fitted as an upper bound to ``ru_maxrss`` of runs of this package (one
process, serial scheduler, 2-core Xeon VM, Mitsuba ``llvm_ad_spectral``)::

    peak = BASE + PIXEL * pixels + VARIANT_PIXEL * pixels * variants + TRIANGLE * triangles

Measured with the error budget's heuristic chain (its 5 x 5 supersampled image) and the fused
CIEDE2000 kernel: 64², 256², 384² images (426, 545, 752 MB peak with Dr.Jit's kernels cached) give
1.2-2.3 kB per pixel over the base; compiling kernels not yet cached adds up to 165 MB (a
160² run: 522 MB warm, 686 MB cold); a 128² image with a sphere of 0.26 M and 1.05 M triangles
0.3-0.4 kB per triangle; a third variant at 256² 5.5 MB (84 B per pixel). Each coefficient is
rounded up, so the estimate lies above every measured peak by at most about half
(tests/test_memory.py measures it again).
"""

from __future__ import annotations

import os
from dataclasses import dataclass

from compare.core.errors import InputError
from compare.scene.geometry import triangle_count
from compare.scene.geometry_cache import default_cache

#: Resident memory before the first pixel: the interpreter, numpy, Mitsuba and its LLVM JIT
#: compiling the run's kernels (the smallest run measured: 426 MB warm, ~590 MB cold), rounded up.
BASE_BYTES = 600 << 20
#: Per pixel of the scene's image: the reference's halves, films and noise map, the ΔE00, Lab
#: and banding maps of the comparison (float64 temporaries), the budget chain's supersampled
#: heuristic image, the EXR writes (2.3 kB measured at 384²).
PIXEL_BYTES = 2000
#: Per pixel and variant: what the runner keeps of each variant while the scene runs (84 B measured).
VARIANT_PIXEL_BYTES = 100
#: Per triangle of the largest tessellation swept: positions, normals, clip-space and raster
#: arrays of the heuristic (0.4 kB measured at 0.26 M triangles).
TRIANGLE_BYTES = 450
#: The default budget's share of the machine's physical memory: the rest is left to the system
#: and to whatever else runs on it.
DEFAULT_BUDGET_FRACTION = 0.75

GIB = float(1 << 30)


@dataclass(frozen=True)
class MemoryEstimate:
    """The estimated peak of one scene's run and what it comes from."""

    scene: str
    peak_bytes: int
    pixels: int
    triangles: int
    variants: int

    def describe(self) -> str:
        return (f"{self.peak_bytes / GIB:.2f} GiB for scene {self.scene!r} ({self.pixels} px, "
                f"{self.triangles} triangles at the largest tessellation, {self.variants} variants)")


def scene_triangles(scene, tessellation: int | None = None) -> int:
    """Triangles of ``scene``'s meshes with every built-in shape at ``tessellation`` (None: its own)."""

    n = 0
    for o in scene.objects:
        if o.shape == "mesh":
            n += default_cache().mesh_file(o.file).faces.shape[0]
        else:
            n += triangle_count(o.shape, o.tessellation if tessellation is None else tessellation)
    return n


def estimate_peak(pixels: int, triangles: int, variants: int) -> int:
    """Peak resident bytes of a scene's run (the module's linear model)."""
    return int(BASE_BYTES + PIXEL_BYTES * pixels + VARIANT_PIXEL_BYTES * pixels * variants
               + TRIANGLE_BYTES * triangles)


def estimate_scene_peak(scene, n_variants: int, tessellations: tuple[int, ...] = ()) -> MemoryEstimate:
    """The estimate for ``scene`` as it will be rendered (after ``--quick``), swept over
    ``tessellations`` (the largest counts: variants run one after the other)."""
    pixels = int(scene.image.width) * int(scene.image.height)
    tris = max([scene_triangles(scene)] + [scene_triangles(scene, t) for t in tessellations])
    return MemoryEstimate(scene=scene.name, peak_bytes=estimate_peak(pixels, tris, n_variants),
                          pixels=pixels, triangles=tris, variants=n_variants)


def machine_memory_bytes() -> int:
    """Physical memory of this machine (bytes)."""
    return int(os.sysconf("SC_PAGE_SIZE")) * int(os.sysconf("SC_PHYS_PAGES"))


def default_budget_bytes() -> int:
    """The default memory budget: :data:`DEFAULT_BUDGET_FRACTION` of the machine's memory."""
    return int(DEFAULT_BUDGET_FRACTION * machine_memory_bytes())


def check_memory_budget(estimates: list[MemoryEstimate], budget_bytes: int | None) -> None:
    """Refuse a run whose largest scene's estimated peak exceeds ``budget_bytes`` (None: the default).

    Raises
    ------
    InputError
        The message gives the estimate, what it comes from and the budget.
    """
    budget = default_budget_bytes() if budget_bytes is None else int(budget_bytes)
    worst = max(estimates, key=lambda e: e.peak_bytes, default=None)
    if worst is not None and worst.peak_bytes > budget:
        raise InputError(f"estimated peak memory {worst.describe()} exceeds the memory budget "
                         f"{budget / GIB:.2f} GiB; shrink the image or the tessellation, or raise "
                         "--memory-budget (GiB)")
