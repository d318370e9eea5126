"""The encoding study: does banding need more bits or another transfer curve? (DESIGN.md §6)

The converged reference, as a monitor would show it (linear sRGB clipped to [0, 1]), is stored
in each candidate framebuffer encoding, decoded back and compared with itself unquantized, with
the same ΔE00 and banding metrics as the heuristic variants. The differences are then due to the
encoding alone.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from compare.colour import linear_srgb_to_xyz, srgb_decode, srgb_encode
from compare.result import RenderResult

#: name -> (bits, transfer curve, dithered). ``srgb`` = IEC 61966-2-1 curve; ``linear`` = none.
ENCODINGS: dict[str, tuple[int, str, bool]] = {
    "srgb8": (8, "srgb", False),
    "linear8": (8, "linear", False),
    "srgb8_dither": (8, "srgb", True),
    "srgb10": (10, "srgb", False),
    "linear10": (10, "linear", False),
}


def quantize(linear: np.ndarray, bits: int, curve: str, dither: bool,
             rng: np.random.Generator | None = None) -> np.ndarray:
    """Store linear values in an integer framebuffer and decode them again.

    Parameters
    ----------
    linear
        (H, W, 3) linear sRGB, any range; clipped to [0, 1] first (display-referred).
    bits
        Code bits per channel (8 or 10).
    curve
        ``"srgb"``: encode with the sRGB OETF before quantizing; ``"linear"``: quantize directly.
    dither
        Add triangular-PDF noise of +-1 code before rounding (Lipshitz, Wannamaker & Vanderkooy
        1992: TPDF dither makes the error's first two moments independent of the signal).
    rng
        Needed when ``dither``; seeded by the caller.

    Returns
    -------
    numpy.ndarray
        (H, W, 3) float64 decoded linear sRGB in [0, 1].
    """
    levels = float(2 ** bits - 1)
    v = np.clip(np.asarray(linear, dtype=np.float64), 0.0, 1.0)
    if curve == "srgb":
        v = srgb_encode(v)
    x = v * levels
    if dither:
        x = x + rng.random(x.shape) - rng.random(x.shape)
    q = np.clip(np.rint(x), 0.0, levels) / levels
    return srgb_decode(q) if curve == "srgb" else q


def encoding_study(reference: RenderResult, *, seed: int) -> dict[str, Any]:
    """ΔE00 and banding of each framebuffer encoding of ``reference`` against itself.

    Returns
    -------
    dict
        ``{"encodings": {name: {"bits", "curve", "dither", "stats": {mask: pooled ΔE00},
        "banding": {...}}}, "seed": seed}``.
    """
    from compare.experiment.run import jsonable, normalise_stats
    from compare.metrics import compare_images

    lin = np.asarray(reference.framebuffer, dtype=np.float64)
    out: dict[str, Any] = {}
    for i, (name, (bits, curve, dither)) in enumerate(ENCODINGS.items()):
        rng = np.random.default_rng([seed, i]) if dither else None
        dec = quantize(lin, bits, curve, dither, rng)
        test = RenderResult(framebuffer=dec.astype(np.float32), object_id=reference.object_id,
                            xyz=linear_srgb_to_xyz(dec).astype(np.float32), wall_s=0.0,
                            settings={"encoding": name}, renderer="heuristic")
        cmp = compare_images(reference, test, flip=False, banding=True)
        out[name] = {"bits": bits, "curve": curve, "dither": dither, "stats": normalise_stats(cmp.stats),
                     "banding": jsonable(getattr(cmp, "banding", None))}
    return {"encodings": out, "seed": seed}
