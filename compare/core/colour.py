"""The colour seam: one linear-sRGB <-> XYZ matrix and the sRGB curve, for every module.

Both renderers hand over CIE 1931 XYZ with display white at Y = 1 (docs/design.md §6). Linear sRGB
means the BT.709 primaries with a D65 white. The matrix is derived from the primaries and the
white point (colour-science's sRGB colourspace with ``use_derived_matrix_RGB_to_XYZ``), so RGB
(1, 1, 1) maps exactly to the D65 white (0.95046, 1, 1.08906) used by Lab.
"""

from __future__ import annotations

import numpy as np

# Derived from the sRGB primaries and D65 xy (0.3127, 0.3290): IEC 61966-2-1, colour-science 0.4.7.
SRGB_TO_XYZ = np.array(
    [[0.41239079926595934, 0.357584339383878, 0.1804807884018343],
     [0.21263900587151027, 0.715168678767756, 0.07219231536073371],
     [0.019330818715591832, 0.11919477979462598, 0.9505321522496607]])
XYZ_TO_SRGB = np.linalg.inv(SRGB_TO_XYZ)
D65_XYZ = SRGB_TO_XYZ.sum(axis=1)          # white with Y = 1


def linear_srgb_to_xyz(rgb: np.ndarray) -> np.ndarray:
    """Linear sRGB (..., 3) -> CIE XYZ (..., 3), white (1, 1, 1) -> D65 with Y = 1. Keeps the dtype.

    Examples
    --------
    >>> np.round(linear_srgb_to_xyz(np.ones(3)), 5)     # D65, CIE 15:2004 (0.95047, 1, 1.08883) to 1e-3
    array([ 0.95046,  1.     ,  1.08906])
    """
    rgb = np.asarray(rgb)
    return (rgb @ SRGB_TO_XYZ.T.astype(rgb.dtype if rgb.dtype.kind == "f" else np.float64))


def xyz_to_linear_srgb(xyz: np.ndarray) -> np.ndarray:
    """CIE XYZ (..., 3) -> linear sRGB (..., 3); may be negative (out of gamut) or > 1."""
    xyz = np.asarray(xyz)
    return (xyz @ XYZ_TO_SRGB.T.astype(xyz.dtype if xyz.dtype.kind == "f" else np.float64))


def srgb_encode(linear: np.ndarray) -> np.ndarray:
    """sRGB OETF (IEC 61966-2-1), extended sign-symmetrically to negative values.

    ``linear`` (...,) any real values; returns encoded values of the same shape and dtype.

    Examples
    --------
    The curve's linear toe ends at 0.0031308 -> 0.04045, and 0.18 (mid-grey) encodes to
    1.055 · 0.18^(1/2.4) - 0.055 = 0.46136 (IEC 61966-2-1):

    >>> np.round(srgb_encode(np.array([0.0031308, 0.18, 1.0, -0.18])), 5)
    array([ 0.04045,  0.46136,  1.     , -0.46136])
    """
    x = np.asarray(linear)
    a = np.abs(x)
    out = np.where(a <= 0.0031308, 12.92 * a, 1.055 * np.power(a, 1.0 / 2.4) - 0.055)
    return (np.sign(x) * out).astype(x.dtype if x.dtype.kind == "f" else np.float64)


def srgb_decode(encoded: np.ndarray) -> np.ndarray:
    """sRGB EOTF (IEC 61966-2-1), extended sign-symmetrically; inverse of :func:`srgb_encode`."""
    v = np.asarray(encoded)
    a = np.abs(v)
    out = np.where(a <= 0.04045, a / 12.92, np.power((a + 0.055) / 1.055, 2.4))
    return (np.sign(v) * out).astype(v.dtype if v.dtype.kind == "f" else np.float64)


# Shown where a pixel is NaN/Inf: a colour outside every false-colour map and unlike any render.
NONFINITE_RGB = (0, 255, 255)


def display_rgb8(xyz: np.ndarray) -> np.ndarray:
    """(H, W, 3) CIE XYZ (white Y = 1) -> (H, W, 3) uint8 sRGB as a monitor shows it.

    Linear sRGB is clipped to [0, 1] (display-referred, docs/design.md §6), encoded with the sRGB
    curve and rounded half to even; non-finite pixels are shown in :data:`NONFINITE_RGB`.
    """
    lin = xyz_to_linear_srgb(np.asarray(xyz, dtype=np.float64))
    bad = ~np.isfinite(lin).all(axis=-1)
    enc = srgb_encode(np.clip(np.where(np.isfinite(lin), lin, 0.0), 0.0, 1.0))
    out = np.rint(enc * 255.0).astype(np.uint8)
    out[bad] = NONFINITE_RGB
    return out
