"""Two images compared as the report compares a variant with its reference.

:func:`diff_images` takes a reference and a test (CIE XYZ, display white Y = 1; see
:mod:`compare.core.image_files`) and returns the :class:`~compare.metrics.comparison.Comparison`
of the report's variants — ΔE00 with its lightness/chroma/hue split, the pooled statistics,
FLIP — with banding and CAMBI where the test is quantized (an integer file: its samples *are* the
displayed codes, so the banding measure examines them as they are, over the smooth gradients
of the reference), and the reference's noise floor and 95 % intervals where the reference
brings two independent halves (a rendered reference does; a file does not).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from compare.core.colour import xyz_to_linear_srgb
from compare.core.errors import InputError
from compare.metrics.cambi import cambi
from compare.metrics.comparison import compare_images


@dataclass(frozen=True)
class ImageDiff:
    """The comparison of one pair, with what was measured beside ``compare_images``.

    Attributes
    ----------
    comparison
        :class:`~compare.metrics.comparison.Comparison` (maps, pooled stats, banding, FLIP).
    cambi
        ``{"score", "unavailable", "settings"}`` of the quantized test, or None (float test).
    notes
        Why something was not measured.
    """

    comparison: object
    cambi: dict | None
    notes: tuple[str, ...] = field(default=())

    def summary(self) -> dict:
        """The headline numbers: ΔE00 mean/p95/max/fraction above 1 over all pixels, FLIP, banding."""
        s = self.comparison.stats["all"]
        out = {k: s.get(k) for k in ("mean", "median", "p95", "max", "frac_above_1")}
        out["ci95_mean"] = (s.get("ci95") or {}).get("mean")
        out["noise_floor_mean"] = (s.get("noise_floor") or {}).get("mean")
        out["flip_mean"] = self.comparison.flip_mean
        b = self.comparison.banding
        out["banding_score"] = None if b is None or not b.measurable else b.banding_score
        out["cambi"] = None if self.cambi is None else self.cambi.get("score")
        return out


def check_pair(reference: np.ndarray, test: np.ndarray, names: tuple[str, str]) -> None:
    """A one-line InputError unless both are (H, W, 3) of the same size."""
    for a, n in zip((reference, test), names, strict=True):
        if a.ndim != 3 or a.shape[2] != 3:
            raise InputError(f"{n}: expected an (H, W, 3) image, got shape {a.shape}")
    if reference.shape != test.shape:
        (h1, w1), (h2, w2) = reference.shape[:2], test.shape[:2]
        raise InputError(f"size mismatch: {names[0]} is {w1}x{h1}, {names[1]} is {w2}x{h2}; "
                         "expected images of the same size")


def _cambi(test_xyz: np.ndarray, bits: int) -> dict:
    r = cambi(np.clip(xyz_to_linear_srgb(test_xyz), 0.0, 1.0), enc_bitdepth=max(6, min(bits, 16)))
    return {"score": r.score, "unavailable": r.unavailable, "settings": dict(r.settings)}


def diff_images(reference: np.ndarray, test: np.ndarray, *, test_bits: int | None = None,
                referred: str = "display", reference_halves: tuple[np.ndarray, np.ndarray] | None = None,
                reference_converged: bool = True, cambi: bool = True,
                names: tuple[str, str] = ("reference", "test")) -> ImageDiff:
    """Compare ``test`` with ``reference`` (see the module notes).

    Parameters
    ----------
    reference, test : (H, W, 3) float32
        CIE XYZ, display white Y = 1, finite.
    test_bits
        Bits per sample when the test is an integer (quantized) image, else None.
    referred
        ``"display"`` (linear sRGB clipped to [0, 1]) or ``"scene"``.
    reference_halves
        Two independent halves of a rendered reference: noise floor and intervals.
    reference_converged
        False for a Monte Carlo reference: its noise is no gradient, so banding is not measured.
    cambi
        Also run CAMBI (libvmaf through ffmpeg) on a quantized test.

    Raises
    ------
    InputError
        Sizes differ, a wrong shape, a bad ``referred``.
    """
    check_pair(reference, test, names)
    notes: list[str] = []
    measure_banding = test_bits is not None and reference_converged
    if test_bits is None:
        notes.append("the test is a float image (not quantized): banding and CAMBI not measured")
    elif not reference_converged:
        notes.append("the reference is a Monte Carlo render (not converged): banding not measured")
    cmp = compare_images(reference, test, referred=referred, banding=measure_banding,
                         banding_encoding=None, banding_gradient_xyz=reference if measure_banding else None,
                         reference_halves=reference_halves)
    result = _cambi(test, test_bits) if (cambi and test_bits is not None) else None
    return ImageDiff(cmp, result, tuple(notes))
