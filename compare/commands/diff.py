"""``compare diff REF TEST [--out DIR]``: any two images, or a renderer's image against a scene's reference.

REF is an image file (EXR, PNG, JPEG, TIFF, PFM, HDR) or a scene (``.toml`` or ``.obj``), whose
reference is rendered at TEST's size (or taken from the cache). The statistics are those of a
report variant (:mod:`compare.analysis.image_diff`); one summary line is printed, and with
``--out`` the folder of :mod:`compare.report.diff_page` is written. Any problem (unreadable
file, size mismatch, non-finite values) is one line on stderr, exit 2, and nothing is written.
"""

from __future__ import annotations

import sys
from pathlib import Path

SCENE_SUFFIXES = (".toml", ".obj")


def add_parser(sub) -> None:
    p = sub.add_parser("diff", help="compare two images, or an image with a scene's reference",
                       description="Compare TEST with REF (an image, or a scene whose reference is rendered "
                                   "at TEST's size) by the report's statistics: ΔE00 with its split, FLIP, "
                                   "banding and CAMBI for a quantized TEST, intervals when REF is a scene.")
    p.add_argument("reference", help="reference image (.exr .png .jpg .tif .pfm .hdr) or scene (.toml .obj)")
    p.add_argument("test", help="test image (.exr .png .jpg .tif .pfm .hdr)")
    p.add_argument("--out", default=None, help="folder for diff.json, maps.exr, the PNGs and index.html")
    p.add_argument("--exposure", type=float, default=0.0, help="stops applied to both images' linear values")
    p.add_argument("--white", type=float, default=1.0,
                   help="the linear value shown as display white (default 1)")
    p.add_argument("--referred", choices=("display", "scene"), default="display",
                   help="display: linear sRGB clipped to [0, 1] as a monitor shows it (default); scene: as stored")
    p.add_argument("--spp", type=int, default=None, help="scene REF: the reference's samples per pixel")
    p.add_argument("--no-cambi", action="store_true", help="skip CAMBI (an ffmpeg/libvmaf subprocess)")
    p.set_defaults(func=run)


def run(args) -> int:
    from compare.core.errors import InputError
    from compare.core.image_files import read_image
    if args.out is not None and Path(args.out).exists() and not Path(args.out).is_dir():
        raise InputError(f"--out {args.out}: exists and is not a folder")
    test = read_image(args.test, exposure=args.exposure, white=args.white)
    ref_path = Path(args.reference)
    if ref_path.suffix.lower() in SCENE_SUFFIXES:
        from compare.experiment.renderer_diff import diff_against_reference
        diff, ref = diff_against_reference(ref_path, test, referred=args.referred, spp=args.spp,
                                           cambi=not args.no_cambi)
        ref_xyz = ref.xyz
        ref_info = {"name": ref_path.name, "file": str(ref_path), "bits": None, "encoding": "linear",
                    "notes": [f"reference of the scene rendered at {test.xyz.shape[1]}x{test.xyz.shape[0]}, "
                              + f"{ref.spp} spp ({ref.variant})"]}
    else:
        from compare.analysis.image_diff import diff_images
        ref = read_image(ref_path, exposure=args.exposure, white=args.white)
        ref_xyz = ref.xyz
        diff = diff_images(ref.xyz, test.xyz, test_bits=test.bits, referred=args.referred,
                           cambi=not args.no_cambi, names=(str(ref_path), str(test.path)))
        ref_info = _info(ref)
    from compare.report.diff_page import summary_line, write_diff
    names = (ref_path.name, test.path.name)
    h, w = test.xyz.shape[:2]
    if args.out is not None:
        floor = getattr(getattr(ref, "noise_floor", None), "map", None)      # a rendered scene's
        write_diff(args.out, ref_xyz, test.xyz, diff, inputs=[ref_info, _info(test)], referred=args.referred,
                   noise_floor=floor)
    print(summary_line(diff, names, (w, h), args.referred), file=sys.stdout)
    return 0


def _info(image) -> dict:
    return {"name": image.path.name, "file": str(image.path), "bits": image.bits, "encoding": image.encoding,
            "notes": list(image.notes)}
