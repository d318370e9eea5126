"""NVIDIA FLIP (LDR) as a second opinion beside ΔE00, through ``flip_evaluator``.

``flip_evaluator.evaluate`` calls ``sys.exit(1)`` on invalid arguments (docs/metrics.md
§6), which would kill the caller's process, so every argument is validated here first and
a bad one raises :class:`compare.core.errors.InputError`.

LDR-FLIP compares what a display shows: both images are linear sRGB clipped to [0, 1],
passed with ``inputsRGB=False`` (the same mean as encoding first, docs/metrics.md §6).
The default 67 pixels per degree is FLIP's: a 0.7 m wide 4K display seen from 0.7 m.

References
----------
P. Andersson et al., "FLIP: A Difference Evaluator for Alternating Images", Proc. ACM Comput.
Graph. Interact. Tech. 3(2), 2020, doi:10.1145/3406183.
"""

from __future__ import annotations

import math

import numpy as np

from compare.core.errors import InputError

DEFAULT_PPD = 67.0


def _check(name: str, a, shape=None) -> np.ndarray:
    a = np.asarray(a)
    if a.ndim != 3 or a.shape[-1] != 3 or min(a.shape[:2]) < 1:
        raise InputError(f"{name} must have shape (H, W, 3) (exactly 3 channels: FLIP silently "
                         f"misreads RGBA), got {a.shape}")
    if shape is not None and a.shape != shape:
        raise InputError(f"{name} has shape {a.shape}, the reference has {shape}")
    if a.dtype.kind != "f":
        raise InputError(f"{name} must be a float array of linear sRGB, got dtype {a.dtype}")
    bad = int(np.count_nonzero(~np.isfinite(a).all(axis=-1)))
    if bad:
        raise InputError(f"{name} has {bad} non-finite pixels; FLIP needs a finite image "
                         "(they are counted by compare_images, never replaced)")
    return a


def flip_ldr(reference_rgb: np.ndarray, test_rgb: np.ndarray, *, ppd: float = DEFAULT_PPD
             ) -> tuple[np.ndarray, float]:
    """LDR-FLIP error map and mean of a display-referred pair, reference first.

    Parameters
    ----------
    reference_rgb, test_rgb
        (H, W, 3) float linear sRGB, finite; clipped to [0, 1] (what the display shows).
    ppd
        Pixels per degree of visual angle, > 0 and finite.

    Returns
    -------
    flip_map : numpy.ndarray
        (H, W) float32 FLIP error in [0, 1] (0: indistinguishable when flipping).
    mean : float
        Mean of the map, as FLIP computes it.

    Raises
    ------
    InputError
        Wrong shape, channels or dtype, non-finite pixels, mismatched sizes, bad ``ppd``.

    Examples
    --------
    An image against itself is indistinguishable (FLIP's identity, Andersson et al. 2020):

    >>> img = np.linspace(0, 1, 16 * 16 * 3, dtype=np.float32).reshape(16, 16, 3)
    >>> fmap, mean = flip_ldr(img, img)
    >>> fmap.shape, mean
    ((16, 16), 0.0)
    """
    ref = _check("reference_rgb", reference_rgb)
    test = _check("test_rgb", test_rgb, ref.shape)
    if not (isinstance(ppd, (int, float)) and math.isfinite(ppd) and ppd > 0):
        raise InputError(f"ppd must be a finite number > 0, got {ppd!r}")
    import flip_evaluator  # heavy native module: import on use

    ref = np.ascontiguousarray(np.clip(ref, 0.0, 1.0), dtype=np.float32)
    test = np.ascontiguousarray(np.clip(test, 0.0, 1.0), dtype=np.float32)
    fmap, mean, _ = flip_evaluator.evaluate(ref, test, "LDR", inputsRGB=False, applyMagma=False,
                                            computeMeanError=True, parameters={"ppd": float(ppd)})
    return np.asarray(fmap, dtype=np.float32).reshape(ref.shape[:2]), float(mean)
