"""``compare import SCENE.obj --out SCENE.toml``: an OBJ/MTL file as an editable scene file.

The TOML file is the scene ``load_scene`` makes of the OBJ (:mod:`compare.scene.obj_scene`): the
same objects, materials, stand-in lights, camera and image, with every choice the importer made
as a comment at the top. Its mesh objects keep pointing at the OBJ (a path relative to the TOML
file), so lights, fog and sweeps can be added without copying geometry.
"""

from __future__ import annotations

import sys
from pathlib import Path


def add_parser(sub) -> None:
    p = sub.add_parser("import", help="write an OBJ/MTL file as an editable scene file (TOML)",
                       description="Import SCENE.obj with its MTL materials and write the equivalent scene "
                                   "file to --out: loading either gives the same scene.")
    p.add_argument("obj", help="Wavefront OBJ file (its mtllib files are read from beside it)")
    p.add_argument("--out", required=True, help="the TOML file to write (refused if it exists, unless --force)")
    p.add_argument("--force", action="store_true", help="overwrite --out if it exists")
    p.set_defaults(func=run)


def run(args) -> int:
    from compare.core.errors import InputError
    from compare.core.imageio import atomic_write_text
    from compare.scene.load import loads_scene
    from compare.scene.obj_scene import obj_scene_toml
    src, out = Path(args.obj), Path(args.out)
    if src.suffix.lower() != ".obj":
        raise InputError(f"{src}: expected a .obj file")
    if out.suffix.lower() != ".toml":
        raise InputError(f"--out {out}: expected a .toml file name")
    if out.exists() and not args.force:
        raise InputError(f"--out {out}: exists (use --force to overwrite)")
    text = obj_scene_toml(src, out)
    scene = loads_scene(text, out, base_dir=out.parent)      # validated before anything is written
    atomic_write_text(out, text)
    print(f"{out}: {len(scene.objects)} objects, {len(scene.materials) - 1} materials, "
          f"{len(scene.lights)} lights from {src}", file=sys.stdout)
    return 0
