"""``python -m compare export SCENE --format mitsuba-xml``: the reference scene as Mitsuba 3 XML.

Writes ``<out>/scene.xml`` and ``<out>/meshes/*.ply`` (default ``--out exports/<scene name>``),
the same translation :func:`compare.reference.render_reference` renders, so the scene can be
opened in Mitsuba itself (``mitsuba -m llvm_ad_spectral exports/<name>/scene.xml``). Stock
Mitsuba has no OpenGL spot profile: spots are written as Mitsuba's linear ``spot`` with the same
cutoff and half-intensity angle unless ``--exact-spot`` keeps the comparator's ``glspot`` plugin
(see :mod:`compare.reference.export`).
"""

from __future__ import annotations

import sys
from pathlib import Path

from compare.commands.options import int_at_least

FORMATS = ("mitsuba-xml",)


def add_parser(sub) -> None:
    p = sub.add_parser("export", help="write the reference scene for another program (Mitsuba XML)",
                       description="Export SCENE as the Mitsuba 3 scene the reference renders: scene.xml "
                                   "and its meshes in --out, to open in Mitsuba itself. Stock Mitsuba has "
                                   "no OpenGL spot profile: spots become Mitsuba's linear spot unless "
                                   "--exact-spot keeps the comparator's own plugin.")
    p.add_argument("scene", help="scene file (TOML, or a Wavefront OBJ with its MTL)")
    p.add_argument("--format", choices=FORMATS, default="mitsuba-xml",
                   help="file format (default: mitsuba-xml, loadable with mitsuba.load_file)")
    p.add_argument("--out", default=None, help="output folder (default: exports/<scene name>)")
    p.add_argument("--spp", type=int_at_least(1), default=256, help="sampler sample count written into the file")
    p.add_argument("--exact-spot", action="store_true",
                   help="keep the glspot Python plugin (exact cos^e profile; needs compare to register it)")
    p.set_defaults(func=run)


def run(args) -> int:
    from compare.reference.export import export_mitsuba_xml
    from compare.scene.load import load_scene
    path = Path(args.scene)
    scene = load_scene(path)
    out = Path(args.out) if args.out else Path("exports") / scene.name
    xml = export_mitsuba_xml(scene, out, spp=args.spp, exact_spot=args.exact_spot)
    print(xml, file=sys.stdout)
    return 0
