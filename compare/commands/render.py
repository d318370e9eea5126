"""``python -m compare render SCENE``: one image with one renderer, written as float32 EXR + sRGB PNG.

Outputs in ``--out`` (created if needed), named ``<scene>-<renderer>[-<shading>-<workflow>]``:

* ``.exr``: channels R, G, B (the framebuffer: what a float framebuffer receives; display-encoded
  in the legacy workflow, linear otherwise), X, Y, Z (CIE XYZ, display white Y = 1) and
  ``object_id`` (float, -1 = background); header attributes ``scene``, ``renderer``,
  ``settings`` (JSON), ``compare_version`` (EXR reserves ``version``), ``time`` (UTC ISO 8601), ``wall_s``.
* ``.png``: the 8-bit sRGB image a display shows (round-half-even(float32(v)·255)).

Every input is checked before anything is written; a bad scene or argument exits with code 2 and
leaves no file (writes are atomic).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

from compare.commands.options import (
    SPP,
    TESSELLATION,
    add_cache,
    add_progress,
    add_seed,
    apply_cache_dir,
    progress_enabled,
)
from compare.reference.ladder import STEP_NAMES
from compare.scene.schema import SHADING_MODES, SPECULAR_MODELS, WORKFLOWS

RENDERERS = ("heuristic", "gl", "reference")
DTYPES = ("float32", "float64")


def add_parser(sub) -> None:
    p = sub.add_parser("render", help="render one scene with one renderer (EXR + PNG)",
                       description="Render SCENE with the heuristic (numpy OpenGL 2.1), gl (OSMesa) or "
                                   "reference (Mitsuba 3 spectral) renderer, and write a float32 EXR "
                                   "(framebuffer, CIE XYZ, object ids) and the 8-bit sRGB PNG a display "
                                   "shows into --out. A bad scene or argument exits with code 2 and "
                                   "leaves no file.")
    p.add_argument("scene", help="scene file (TOML, or a Wavefront OBJ with its MTL)")
    p.add_argument("--renderer", choices=RENDERERS, default="heuristic",
                   help="heuristic: the OpenGL 2.1 model of this package; gl: Mesa's OpenGL (OSMesa); "
                        "reference: Mitsuba 3 spectral (default: heuristic)")
    p.add_argument("--shading", choices=SHADING_MODES, default="gouraud",
                   help="heuristic/gl: flat, gouraud (per-vertex) or phong (per-pixel) (default: gouraud)")
    p.add_argument("--workflow", choices=WORKFLOWS, default="linear",
                   help="heuristic/gl: legacy (lighting on display-encoded colours) or linear "
                        "(default: linear)")
    p.add_argument("--specular", choices=SPECULAR_MODELS, default=None,
                   help="specular model (default: the scene's light model)")
    p.add_argument("--tessellation", type=TESSELLATION, default=None,
                   help="override every object's tessellation (planes and boxes >= 1, curved shapes >= 3)")
    p.add_argument("--dtype", choices=DTYPES, default="float32",
                   help="heuristic: arithmetic precision (default: float32, as OpenGL)")
    p.add_argument("--unclamped", action="store_true", help="keep colours outside [0, 1] (no vertex clamp)")
    p.add_argument("--spp", type=SPP, default=None, help="reference: samples per pixel (both halves, >= 2)")
    add_seed(p, "reference: sampler seed (default: the scene's)")
    add_cache(p)
    add_progress(p)
    p.add_argument("--up-to", default=None, metavar="STEP", choices=STEP_NAMES,
                   help="reference: the effect-ladder step to render, one of "
                        f"{', '.join(STEP_NAMES)} (default: the headline reference)")
    p.add_argument("--out", default="renders", help="output folder (default: renders)")
    p.set_defaults(func=run)


def _render(scene, args):
    if args.renderer == "heuristic":
        from compare.heuristic import render_heuristic
        return render_heuristic(scene, shading=args.shading, workflow=args.workflow, specular=args.specular,
                                tessellation=args.tessellation, dtype=args.dtype, clamp=not args.unclamped)
    if args.renderer == "gl":
        from compare.gl import render_gl
        return render_gl(scene, shading=args.shading, workflow=args.workflow, specular=args.specular,
                         tessellation=args.tessellation, clamp=not args.unclamped, dtype=args.dtype)
    from compare.reference import render_reference
    return render_reference(scene, up_to=args.up_to, spp=args.spp, seed=args.seed, cache=args.cache,
                            progress=progress_enabled(args))


def _check_tessellation_override(scene, tessellation: int | None) -> None:
    """``--tessellation`` obeys the scene schema's triangle bound, as a scene file's own value does."""
    if tessellation is None:
        return
    from compare.core.errors import InputError
    from compare.experiment.memory import scene_triangles
    from compare.scene.schema import MAX_TRIANGLES

    n = scene_triangles(scene, tessellation)
    if n > MAX_TRIANGLES:
        raise InputError(f"--tessellation {tessellation}: the scene {scene.name!r} would have {n} triangles; "
                         f"allowed at most {MAX_TRIANGLES} (a smaller tessellation)")


def display_8bit(result):
    """(H, W, 3) uint8 sRGB of a RenderResult as a display shows it.

    The legacy workflow's framebuffer already holds display-encoded values: its 8-bit image is
    exactly what OpenGL writes. Otherwise the XYZ is encoded once (compare.core.colour.display_rgb8).
    """
    from compare.core.colour import display_rgb8
    if result.settings.get("workflow") == "legacy":
        return result.framebuffer_8bit()
    return display_rgb8(result.xyz)


def run(args) -> int:
    import numpy as np

    import compare
    from compare.core.errors import InputError
    from compare.core.imageio import write_exr, write_png
    from compare.experiment.publish import check_out_dir
    from compare.scene.load import load_scene

    path = Path(args.scene)
    check_out_dir(Path(args.out))
    apply_cache_dir(args)
    # --spp and --tessellation ranges are argparse's (compare.commands.options); the per-shape
    # tessellation bound (3 for curved shapes) is checked by the renderer, before any write
    if args.renderer == "reference":
        from compare.reference.ladder import HEADLINE_STEP, check_step
        args.up_to = check_step(args.up_to or HEADLINE_STEP)
        headline = args.up_to == HEADLINE_STEP
    elif args.up_to is not None:
        raise InputError(f"--up-to {args.up_to}: only the reference renderer has ladder steps")
    scene = load_scene(path)
    _check_tessellation_override(scene, args.tessellation)
    result = _render(scene, args)
    stem = f"{scene.name}-{args.renderer}"
    if args.renderer == "reference" and not headline:
        stem += f"-{args.up_to}"
    if args.renderer != "reference":
        stem += f"-{args.shading}-{args.workflow}"
    meta = {"scene": str(path), "scene_name": scene.name, "renderer": result.renderer,
            "settings": json.dumps(result.settings, sort_keys=True, default=str),
            "compare_version": compare.__version__, "wall_s": f"{result.wall_s:.6f}",
            "time": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
    if result.extras.get("non_finite"):
        meta["non_finite"] = str(result.extras["non_finite"])
    fb, xyz = result.framebuffer, result.xyz
    channels = {"R": fb[..., 0], "G": fb[..., 1], "B": fb[..., 2],
                "X": xyz[..., 0], "Y": xyz[..., 1], "Z": xyz[..., 2],
                "object_id": result.object_id.astype(np.float32)}
    png = display_8bit(result)
    out = Path(args.out)
    write_exr(out / f"{stem}.exr", channels, meta)
    write_png(out / f"{stem}.png", png)
    print(f"{out / stem}.exr, .png  ({result.renderer}, {result.wall_s * 1e3:.1f} ms)")
    return 0
