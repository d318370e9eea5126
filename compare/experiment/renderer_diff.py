"""Any renderer's image of a scene against the scene's reference, rendered at the image's size.

:func:`diff_against_reference` loads the scene (TOML or OBJ), renders its reference with the
image's width and height (or takes it from the reference cache: the same scene, size and
samples give the same image), and compares the user's image with it, the reference's two
independent halves giving every statistic its noise floor and 95 % interval.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from compare.analysis.image_diff import diff_images
from compare.reference.render import render_reference
from compare.scene.load import load_scene


def reference_at_size(scene_path: str | Path, width: int, height: int, *, spp: int | None = None,
                      cache_dir: str | Path | None = None):
    """The scene's reference :class:`~compare.core.result.RenderResult` at ``width`` x ``height``."""
    scene = load_scene(scene_path)
    scene = replace(scene, image=replace(scene.image, width=int(width), height=int(height)))
    return render_reference(scene, spp=spp, cache_dir=cache_dir)


def diff_against_reference(scene_path: str | Path, image, *, referred: str = "display", spp: int | None = None,
                           cache_dir: str | Path | None = None, cambi: bool = True):
    """(ImageDiff, the reference RenderResult) of an image file read by :func:`compare.core.image_files.read_image`."""
    h, w = image.xyz.shape[:2]
    ref = reference_at_size(scene_path, w, h, spp=spp, cache_dir=cache_dir)
    halves = (ref.extras.get("half_a_xyz"), ref.extras.get("half_b_xyz"))
    diff = diff_images(ref.xyz, image.xyz, test_bits=image.bits, referred=referred,
                       reference_halves=halves if all(x is not None for x in halves) else None,
                       reference_converged=False, cambi=cambi, names=(str(scene_path), str(image.path)))
    return diff, ref
