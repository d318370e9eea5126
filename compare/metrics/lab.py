"""CIE XYZ -> CIELAB with one shared white, and the display- or scene-referred preparation.

Both images of a comparison go through the same two steps (docs/design.md §6):

1.  :func:`prepare_xyz` maps the renderer's XYZ (display white Y = 1) either to what a monitor
    shows (*display-referred*: linear sRGB clipped to [0, 1], then back to XYZ) or leaves it as
    it is (*scene-referred*: L* may exceed 100 in highlights).
2.  :func:`XYZ_to_Lab_shared` converts to CIELAB with the single white
    :data:`compare.core.colour.D65_XYZ` (Y = 1), through colour-science. Never each image's own
    maximum: docs/metrics.md §1 measured mean ΔE00 0.42 -> 2.10 from doing that.
"""

from __future__ import annotations

from dataclasses import dataclass

import colour
import numpy as np

from compare.core.colour import D65_XYZ, linear_srgb_to_xyz, xyz_to_linear_srgb
from compare.core.errors import InputError

REFERRED = ("display", "scene")

# The white's chromaticity handed to colour-science: derived from the very XYZ white the colour
# seam uses, so Lab's white and the sRGB matrix's white are the same numbers.
_WHITE_xy = colour.XYZ_to_xy(D65_XYZ)
#: The white XYZ that ``colour.XYZ_to_Lab`` divides by (from ``_WHITE_xy``, Y = 1), for kernels
#: that compute the same CIELAB.
WHITE_XYZ_LAB = colour.xyY_to_XYZ(colour.xy_to_xyY(_WHITE_xy))


@dataclass(frozen=True)
class GamutCounts:
    """How many finite pixels of one image leave the display's [0, 1] linear-sRGB cube.

    Attributes
    ----------
    n_finite
        Finite pixels counted.
    over_range
        Pixels with any linear-sRGB channel > 1 (highlights a monitor clips).
    out_of_gamut
        Pixels with any linear-sRGB channel < 0 (chromaticities outside the sRGB triangle).
    l_star_over_100
        Scene-referred only: pixels with L* > 100, where CIELAB extrapolates beyond its design
        range. 0 in display-referred mode (clipping caps Y at 1).
    """

    n_finite: int
    over_range: int
    out_of_gamut: int
    l_star_over_100: int = 0

    def as_dict(self) -> dict:
        n = max(self.n_finite, 1)
        return {"n_finite": self.n_finite,
                "over_range": self.over_range, "over_range_fraction": self.over_range / n,
                "out_of_gamut": self.out_of_gamut, "out_of_gamut_fraction": self.out_of_gamut / n,
                "l_star_over_100": self.l_star_over_100,
                "l_star_over_100_fraction": self.l_star_over_100 / n}


def validate_referred(referred: str) -> str:
    """Return ``referred`` if it is one of :data:`REFERRED`, else raise :class:`InputError`."""
    if referred not in REFERRED:
        raise InputError(f'referred={referred!r} is invalid, it must be one of {list(REFERRED)}')
    return referred


def prepare_xyz(xyz: np.ndarray, referred: str = "display") -> tuple[np.ndarray, GamutCounts]:
    """Map an image's XYZ to the XYZ that is compared, and count its over-range/out-of-gamut pixels.

    Parameters
    ----------
    xyz
        (H, W, 3) float CIE 1931 XYZ, display white Y = 1. Non-finite pixels are allowed: they
        pass through unchanged (the caller counts and masks them) and are not counted here.
    referred
        ``"display"``: linear sRGB (:func:`compare.core.colour.xyz_to_linear_srgb`) clipped to
        [0, 1] per channel, back to XYZ: what an sRGB monitor shows. ``"scene"``: unchanged.

    Returns
    -------
    xyz_prepared : numpy.ndarray
        (H, W, 3) float64 XYZ, white Y = 1.
    counts : GamutCounts
        Over-range and out-of-gamut counts of the *input* (before clipping).

    Notes
    -----
    Clipping per channel (rather than a hue-preserving gamut map) is what a framebuffer does:
    the comparison shows the error a viewer sees, and the counts say how much was clipped.
    """
    xyz = np.asarray(xyz, dtype=np.float64)
    rgb = xyz_to_linear_srgb(xyz)
    R, G, B = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    # Channel by channel: numpy reduces a last axis of length 3 several times slower.
    finite = np.isfinite(R) & np.isfinite(G) & np.isfinite(B)
    with np.errstate(invalid="ignore"):      # NaN compares False: non-finite pixels never count
        over = int(np.count_nonzero(((R > 1.0) | (G > 1.0) | (B > 1.0)) & finite))
        under = int(np.count_nonzero(((R < 0.0) | (G < 0.0) | (B < 0.0)) & finite))
    n_finite = int(np.count_nonzero(finite))
    if referred == "display":
        # np.clip keeps NaN as NaN, so a non-finite pixel stays visible to the caller's count.
        out = linear_srgb_to_xyz(np.clip(rgb, 0.0, 1.0))
        return out, GamutCounts(n_finite, over, under, 0)
    validate_referred(referred)
    with np.errstate(invalid="ignore"):
        # Y > 1 is exactly L* > 100 for the white Y_n = 1 (CIE 15:2004 L* = 116 f(Y/Y_n) - 16).
        bright = int(np.count_nonzero((xyz[..., 1] > 1.0) & finite))
    return xyz, GamutCounts(n_finite, over, under, bright)


def XYZ_to_Lab_shared(xyz: np.ndarray) -> np.ndarray:
    """CIE XYZ (white Y = 1) -> CIELAB with the one shared D65 white of the colour seam.

    Parameters
    ----------
    xyz
        (..., 3) float CIE 1931 XYZ, display white :data:`compare.core.colour.D65_XYZ` (Y = 1).

    Returns
    -------
    numpy.ndarray
        (..., 3) float64 CIELAB: L* in [0, 100] for Y in [0, 1] (above 100 for Y > 1), a*, b*.

    References
    ----------
    CIE 15:2004 Colorimetry, §8.2.1; computed by ``colour.XYZ_to_Lab`` (colour-science 0.4.7)
    in its default "reference" domain-range scale, which this function never changes.

    Examples
    --------
    >>> from compare.core.colour import D65_XYZ
    >>> [round(float(v), 10) + 0.0 for v in XYZ_to_Lab_shared(D65_XYZ)]
    [100.0, 0.0, 0.0]
    """
    return np.asarray(colour.XYZ_to_Lab(np.asarray(xyz, dtype=np.float64), _WHITE_xy), dtype=np.float64)
