"""The outputs of ``compare diff``: statistics as JSON, maps as EXR and PNG, a one-pair HTML page.

Written into one folder: ``diff.json`` (the comparison's :meth:`as_dict`, the summary, the
inputs, CAMBI), ``maps.exr`` (float32 channels ``delta_e``, ``dL``, ``dC``, ``dH`` and ``flip``
/ ``banding`` when measured), one PNG per name of :data:`VIEWER_IMAGES` that exists, and
``index.html`` with the report's image viewer (:mod:`compare.report.viewer`) on the pair: flip,
slider, synced zoom, exposure and a readout of both images' linear RGB, L*a*b*, ΔE00 and the
reference's noise floor where it has one; the PNGs are listed below it.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from markupsafe import Markup

from compare.core.colour import xyz_to_linear_srgb
from compare.core.imageio import atomic_write_bytes, atomic_write_text, png_bytes, write_exr
from compare.report import figures
from compare.report.html import render
from compare.report.viewer import ViewerImage, viewer_context, viewer_script

#: The images a viewer of one pair shows, in order: name -> what it is.
VIEWER_IMAGES = {"reference": "the reference, display-encoded (sRGB, 8-bit)",
                 "test": "the test, display-encoded (sRGB, 8-bit)",
                 "delta_e": f"ΔE00 per pixel, 0 to {figures.DELTA_E_MAX:g} (magma)",
                 "flip": "LDR-FLIP per pixel, 0 to 1",
                 "banding": "banding step ΔE00 at band edges"}


def summary_line(diff, names: tuple[str, str], size: tuple[int, int], referred: str) -> str:
    """One line: ΔE00 mean [interval], p95, max, share above 1, FLIP, banding, CAMBI."""
    s = diff.summary()

    def f(x, spec=".2f"):
        return "n/a" if x is None else format(x, spec)

    ci = s["ci95_mean"]
    mean = f(s["mean"]) + (f" [{ci[0]:.2f}, {ci[1]:.2f}]" if ci else "")
    floor = f", noise floor {f(s['noise_floor_mean'])}" if s["noise_floor_mean"] is not None else ""
    return (f"{names[1]} vs {names[0]} ({size[0]}x{size[1]}, {referred}-referred): ΔE00 mean {mean}{floor}, "
            f"p95 {f(s['p95'])}, max {f(s['max'])}, >1 {f(100 * s['frac_above_1'], '.1f')} %, "
            f"FLIP {f(s['flip_mean'], '.3f')}, banding {f(s['banding_score'])}, CAMBI {f(s['cambi'])}")


def _rows(cmp) -> list[list]:
    keys = ("n", "mean", "median", "p95", "max", "frac_above_1")
    return [[name, *(st.get(k) for k in keys)] for name, st in cmp.stats.items()]


def write_diff(out: str | Path, reference, test, diff, *, inputs: list[dict], referred: str,
               noise_floor: np.ndarray | None = None) -> list[Path]:
    """Write the folder described in the module notes; returns the files written.

    Parameters
    ----------
    reference, test : (H, W, 3) float32
        CIE XYZ, display white Y = 1.
    diff
        :class:`compare.analysis.image_diff.ImageDiff`.
    inputs
        One dict per image: ``name``, ``file``, ``bits``, ``encoding``, ``notes``.
    noise_floor : (H, W) float, optional
        The reference's half-vs-half ΔE00 map (a rendered scene's), shown in the viewer's readout.
    """
    out = Path(out)
    cmp = diff.comparison
    h, w = reference.shape[:2]
    names = (inputs[0]["name"], inputs[1]["name"])
    line = summary_line(diff, names, (w, h), referred)
    pngs = {"reference": figures.image_png(reference), "test": figures.image_png(test),
            "delta_e": figures.map_png(cmp.maps["delta_e"])}
    if "flip" in cmp.maps:
        pngs["flip"] = png_bytes(figures.map_rgb8(cmp.maps["flip"], 1.0))
    if "banding" in cmp.maps:
        pngs["banding"] = figures.map_png(cmp.maps["banding"], 2.0)
    written = []
    for name, data in pngs.items():
        atomic_write_bytes(out / f"{name}.png", data)
        written.append(out / f"{name}.png")
    write_exr(out / "maps.exr", {k: np.asarray(v, np.float32) for k, v in cmp.maps.items()},
              {"comment": "ΔE maps of compare diff (reference first)"})
    record = {"summary_line": line, "summary": diff.summary(), "inputs": inputs, "cambi": diff.cambi,
              "notes": list(diff.notes), "comparison": cmp.as_dict()}
    atomic_write_text(out / "diff.json", json.dumps(record, indent=1, default=float, allow_nan=False))
    images = [{"name": n, "file": f"{n}.png", "alt": VIEWER_IMAGES[n]} for n in VIEWER_IMAGES if n in pngs]
    s = diff.summary()
    viewer = viewer_context("pair", [ViewerImage(names[0], xyz_to_linear_srgb(reference), "reference"),
                                     ViewerImage(names[1], xyz_to_linear_srgb(test), "test")],
                            noise_floor, delta_e=cmp.maps["delta_e"], title="")
    page = render("diff.html.j2", viewer=viewer, viewer_js=Markup(viewer_script()), title=f"{names[1]} vs {names[0]}", meta=line,
                  toc=[("images", "Images"), ("summary", "Summary"), ("masks", "Per region"), ("inputs", "Inputs")],
                  images=images, width=w, height=h, zoom=max(1, 256 // max(w, 1)), summary_line=line,
                  summary_rows=[[k, v] for k, v in s.items() if not isinstance(v, (list, tuple))],
                  mask_rows=_rows(cmp),
                  input_rows=[[i["name"], i["file"], f"{w}x{h}", i["encoding"], "; ".join(i["notes"])] for i in inputs],
                  notes=list(diff.notes) + list(cmp.notes))
    atomic_write_text(out / "index.html", page)
    return [*written, out / "maps.exr", out / "diff.json", out / "index.html"]
