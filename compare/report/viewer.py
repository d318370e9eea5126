"""The page's image viewer: any two images of a scene flipped, slid and compared pixel by pixel.

:func:`viewer_context` turns a list of named images (linear sRGB arrays) and an optional
noise-floor map into the context of the ``viewer.html.j2`` partial; the script
``viewer.js`` (inlined once a page, no network) does the rest in the browser: flip on click or
key, a slider between the two, synced zoom and pan with nearest-neighbour pixels, exposure, the
ΔE00 map of the pair on a fixed 0–10, a per-pair or a log scale with the saturated fraction, and
a readout under the cursor of both images' linear RGB and CIELAB, their ΔE00 and the noise floor.

The browser computes ΔE00 itself (CIEDE2000, Sharma, Wu & Dalal 2005) from the embedded pixels,
display-referred as the package does (linear sRGB clipped to [0, 1], :data:`SRGB_TO_XYZ`, Lab
with the shared D65 white), so any pair can be compared, not only test against reference.
tests/test_report_viewer.py checks it against :func:`compare.metrics.delta_e.delta_E_CIE2000_XYZ`.

Pixels travel as IEEE float16 (11 significant bits: a relative error of at most 2**-11, about
0.05 %, far below a ΔE00 JND), zlib-compressed and base64-encoded: about 260 KB for a
256 × 256 image before compression. The data is either inline (``data``) or a script file beside
the page (``src``), loaded when the viewer is first opened, so a long report stays light.
"""

from __future__ import annotations

import base64
import json
import zlib
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from compare.core.colour import D65_XYZ, SRGB_TO_XYZ
from compare.core.errors import InputError
from compare.report.figures import CMAP
from compare.report.html import render

VIEWER_JS = Path(__file__).resolve().parent / "viewer.js"
#: The ΔE00 maps' colour map and fixed scale, shared with the page's static maps.
DELTA_E_FIXED_MAX = 10.0


@dataclass(frozen=True)
class ViewerImage:
    """One image the viewer can show.

    Attributes
    ----------
    name
        Its label in the viewer's lists (unique within a viewer).
    rgb
        (H, W, 3) float linear sRGB (BT.709 primaries, D65 white, white = 1), unclamped;
        NaN/Inf allowed (shown in cyan, excluded from the ΔE scale).
    role
        ``"reference"``, ``"test"`` or ``"ladder"``: what the default pair is made of.
    """

    name: str
    rgb: np.ndarray
    role: str = "test"


def _pack(a: np.ndarray) -> str:
    """base64 of zlib-compressed little-endian float16 ``a`` (C order)."""
    half = np.ascontiguousarray(a, dtype="<f2")
    return base64.b64encode(zlib.compress(half.tobytes(), 9)).decode("ascii")


@lru_cache(maxsize=1)
def colour_map_lut() -> list[list[int]]:
    """The ΔE maps' colour map (:data:`compare.report.figures.CMAP`) as 256 RGB triples 0-255."""
    from matplotlib import colormaps

    rgba = colormaps[CMAP](np.linspace(0.0, 1.0, 256), bytes=True)
    return [[int(c) for c in row[:3]] for row in rgba]


def viewer_payload(images: Sequence[ViewerImage], noise_floor: np.ndarray | None = None,
                   noise_label: str = "noise floor ΔE00", delta_e: np.ndarray | None = None) -> dict[str, Any]:
    """The data the script reads: sizes, names, roles, packed pixels and the constants.

    ``delta_e`` (H, W), when given, is the ΔE00 map of the default pair (:func:`default_pair`)
    computed by the caller (e.g. scene-referred, or another method); the browser shows it for
    that pair instead of its own, and computes every other pair itself.

    Raises
    ------
    InputError
        No image, names not unique, or shapes that differ.
    """
    if not images:
        raise InputError("viewer: no image to show")
    names = [im.name for im in images]
    if len(set(names)) != len(names):
        raise InputError(f"viewer: image names must be unique, got {names}")
    shapes = {np.shape(im.rgb) for im in images}
    if len(shapes) != 1 or len(next(iter(shapes))) != 3 or next(iter(shapes))[2] != 3:
        raise InputError(f"viewer: images must share one (H, W, 3) shape, got {sorted(shapes)}")
    h, w, _ = next(iter(shapes))
    for label, m in (("noise floor", noise_floor), ("ΔE map", delta_e)):
        if m is not None and np.shape(m) != (h, w):
            raise InputError(f"viewer: {label} shape {np.shape(m)} is not ({h}, {w})")
    return {"w": int(w), "h": int(h), "names": names, "roles": [im.role for im in images],
            "pixels": [_pack(im.rgb) for im in images],
            "noise": None if noise_floor is None else _pack(noise_floor), "noise_label": noise_label,
            "delta_e": None if delta_e is None else {"pair": list(default_pair(images)), "map": _pack(delta_e)},
            "rgb_to_xyz": SRGB_TO_XYZ.tolist(), "white": D65_XYZ.tolist(),
            "lut": colour_map_lut(), "fixed_max": DELTA_E_FIXED_MAX}


def default_pair(images: Sequence[ViewerImage]) -> tuple[int, int]:
    """(shown, compared-with): the first test image against the first reference, else the first two."""
    roles = [im.role for im in images]
    ref = roles.index("reference") if "reference" in roles else (1 if len(images) > 1 else 0)
    test = next((i for i, r in enumerate(roles) if r == "test"), 0 if ref != 0 else min(1, len(images) - 1))
    return test, ref


def payload_script(viewer_id: str, payload: dict[str, Any]) -> str:
    """A script file's text that hands ``payload`` to the page's viewer ``viewer_id``."""
    data = json.dumps(payload, separators=(",", ":")).replace("<", "\\u003c")
    return (f"window.compareViewerData=window.compareViewerData||{{}};"
            f"window.compareViewerData[{json.dumps(viewer_id)}]={data};\n")


def viewer_context(viewer_id: str, images: Sequence[ViewerImage], noise_floor: np.ndarray | None = None,
                   *, delta_e: np.ndarray | None = None, src: str | None = None,
                   noise_label: str = "noise floor ΔE00", title: str = "") -> dict[str, Any]:
    """The context of one viewer for the ``viewer`` macro of ``viewer.html.j2``.

    Parameters
    ----------
    viewer_id
        The viewer's element id (unique on the page; ``[A-Za-z0-9_-]``).
    images
        What can be shown (:class:`ViewerImage`), at least one, all of one size.
    noise_floor
        (H, W) float ΔE00 per pixel: the reference's own noise, shown in the readout; or None.
    delta_e
        (H, W) float ΔE00 of the default pair (first test image against the reference) as the
        caller computed it, shown for that pair; None: the browser computes it (display-referred).
    src
        None: the data is inline in the page (``data``, a JSON string). A relative path: the
        caller writes :func:`payload_script` of ``payload`` there, and the browser loads it when
        the viewer is first opened.
    noise_label, title
        What the readout calls the noise floor; a heading above the viewer.

    Returns
    -------
    dict
        ``id``, ``title``, ``names``, ``pair`` (indices shown first), ``w``, ``h``, ``src``,
        ``data`` (inline JSON or None) and ``payload`` (the data, for the caller to write).
    """
    if not viewer_id or not all(c.isalnum() or c in "-_" for c in viewer_id):
        raise InputError(f"viewer: id {viewer_id!r} must be non-empty [A-Za-z0-9_-]")
    payload = viewer_payload(images, noise_floor, noise_label, delta_e)
    return {"id": viewer_id, "title": title, "names": payload["names"], "pair": default_pair(images),
            "w": payload["w"], "h": payload["h"], "src": src,
            "data": None if src else _inline_json(payload), "payload": payload}


def _inline_json(payload: dict[str, Any]) -> str:
    """JSON safe inside ``<script type="application/json">``: every ``<`` as ``\\u003c``, so no
    name can close the element (HTML does not decode entities inside a script)."""
    from markupsafe import Markup
    return Markup(json.dumps(payload, separators=(",", ":")).replace("<", "\\u003c"))


def viewer_script() -> str:
    """The viewer's script (inlined once a page that has a viewer)."""
    return VIEWER_JS.read_text()


def viewer_page(title: str, viewers: Sequence[dict[str, Any]], intro: str = "") -> str:
    """A page of its own with ``viewers`` (contexts of :func:`viewer_context`), data inline."""
    from markupsafe import Markup

    return render("viewer_page.html.j2", title=title, meta=intro, toc=[], viewers=viewers,
                  viewer_js=Markup(viewer_script()))
