"""Per-pixel colour differences: ΔE00 with its lightness/chroma/hue split, ΔE76 and ΔE94.

The registry :data:`DELTA_E_METHODS` maps a method name (case- and delimiter-insensitive, as in
colour-science: ``"CIE 2000"``, ``"cie2000"``) to a function ``(Lab_reference, Lab_test) ->
ΔE``. Image pairs are always ``(reference, test)``: CIE 1994 is not symmetric (the first
argument is the reference, docs/metrics.md §2), CIE 1976 and CIE 2000 are.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import colour
import numpy as np

from compare.core.errors import InputError
from compare.metrics.lab import XYZ_to_Lab_shared, prepare_xyz


@dataclass(frozen=True)
class CIE2000Split:
    """CIEDE2000 and its three weighted terms, per pixel (Sharma, Wu & Dalal 2005, eq. 1-22).

    Attributes
    ----------
    delta_E
        ΔE00, shape (...), ≥ 0.
    dL
        ΔL' / (k_L S_L): signed lightness term, test minus reference (> 0: test lighter).
    dC
        ΔC' / (k_C S_C): signed chroma term (> 0: test more saturated).
    dH
        ΔH' / (k_H S_H): signed hue term (sign follows the hue rotation reference -> test).

    Notes
    -----
    ΔE00² = dL² + dC² + dH² + R_T·dC·dH: the three terms do not add in quadrature to ΔE00
    because of the rotation term R_T (it matters only in the blue region, h' ≈ 275°).
    """

    delta_E: np.ndarray
    dL: np.ndarray
    dC: np.ndarray
    dH: np.ndarray


def _pow7(x: np.ndarray) -> np.ndarray:
    """x**7 by three multiplications: numpy's generic ``power`` is ~50x slower than a multiply
    and the products' rounding (a few ulp) is far below ΔE00's precision."""
    x2 = x * x
    return x2 * x2 * x2 * x


def _sqrt_c7_ratio(C: np.ndarray) -> np.ndarray:
    """√(C⁷ / (C⁷ + 25⁷)) (Sharma et al. 2005, eq. 4 and 21) written as √(1 / (1 + (25/C)⁷)).

    The same value without C⁷, which overflows float32 above C ≈ 3.2·10⁵ (a scene-referred
    highlight) and float64 above C ≈ 10⁴⁴, where C⁷/(C⁷ + 25⁷) = inf/inf is NaN. (25/C)⁷
    overflows only for C < 8·10⁻⁵ (float32), where the true ratio is below 10⁻⁴⁰: inf gives 0.
    """
    with np.errstate(divide="ignore", over="ignore"):
        r = _pow7(C.dtype.type(25.0) / C)
    return np.sqrt(1 / (1 + r))


def _s_l_excess(L_bar: np.ndarray) -> np.ndarray:
    """(L̄′ − 50)² / √(20 + (L̄′ − 50)²) (Sharma et al. 2005, eq. 17) as |d| / √(1 + 20/d²).

    Equal for every d = L̄′ − 50, without d², which overflows float32 at |L̄′| ≈ 1.8·10¹⁹
    (then inf/inf); d = 0 gives 0/√inf = 0.
    """
    d = np.abs(L_bar - 50)
    with np.errstate(divide="ignore"):
        return d / np.sqrt(1 + 20 / (d * d))


def _hue_deg(b: np.ndarray, a: np.ndarray) -> np.ndarray:
    """atan2(b, a) in degrees in [0, 360]: the same values as colour's ``% 360`` for arctan2's
    range (-180, 180] (adding 360 to a negative angle is what ``remainder`` does there), without
    the cost of ``remainder``."""
    h = np.degrees(np.arctan2(b, a))
    return np.where(h < 0, h + 360, h)


def delta_E_CIE2000_split(Lab_1: np.ndarray, Lab_2: np.ndarray, *, textiles: bool = False) -> CIE2000Split:
    """CIEDE2000 colour difference with its lightness, chroma and hue terms.

    Parameters
    ----------
    Lab_1
        (..., 3) CIELAB of the reference, L* nominally in [0, 100]. float32 or float64: the
        arithmetic runs in that dtype (float32 halves the time; ΔE error ~1e-5).
    Lab_2
        (..., 3) CIELAB of the test, same shape.
    textiles
        k_L = 2 (textiles) instead of 1 (graphic arts). k_C = k_H = 1.

    Returns
    -------
    CIE2000Split
        ΔE00 and the signed terms ΔL'/(k_L S_L), ΔC'/(k_C S_C), ΔH'/(k_H S_H), shape (...).

    Notes
    -----
    -   Follows Sharma, Wu & Dalal (2005), with the branch rules written exactly as
        colour-science 0.4.7 writes them (hue in degrees, ``% 360``; an achromatic colour
        has hue 0), so that ΔE agrees with ``colour.delta_E(..., "CIE 2000")`` to rounding
        (tested to 1e-6) and on the same side of every hue discontinuity.
    -   colour-science's ``intermediate_attributes_CIE2000`` returns the same terms; this
        implementation exists for speed (one pass, in-place, ``np.where`` instead of
        ``np.select``, the input dtype kept) and is tested against it.
    -   CIEDE2000 is discontinuous where the two hues differ by 180°: Sharma's pair 14 moves
        by 0.06 with one bit of ``arctan2`` (docs/metrics.md §2).

    References
    ----------
    G. Sharma, W. Wu, E. N. Dalal, "The CIEDE2000 color-difference formula: implementation
    notes, supplementary test data, and mathematical observations", Color Res. Appl. 30(1),
    21-30 (2005), doi:10.1002/col.20070.

    Examples
    --------
    >>> s = delta_E_CIE2000_split(np.array([50.0, 2.6772, -79.7751]),
    ...                           np.array([50.0, 0.0, -82.7485]))
    >>> round(float(s.delta_E), 4)     # Sharma et al. 2005, Table 1, pair 1
    2.0425
    """
    Lab_1 = np.asarray(Lab_1)
    Lab_2 = np.asarray(Lab_2)
    dt = np.result_type(Lab_1.dtype, Lab_2.dtype, np.float32)
    Lab_1 = Lab_1.astype(dt, copy=False)
    Lab_2 = Lab_2.astype(dt, copy=False)
    L_1, a_1, b_1 = Lab_1[..., 0], Lab_1[..., 1], Lab_1[..., 2]
    L_2, a_2, b_2 = Lab_2[..., 0], Lab_2[..., 1], Lab_2[..., 2]

    # --- G factor and a' (eq. 2-5) ---
    C_bar_ab = np.hypot(a_1, b_1)
    C_bar_ab += np.hypot(a_2, b_2)
    C_bar_ab *= 0.5
    G = 1.5 - 0.5 * _sqrt_c7_ratio(C_bar_ab)      # 1 + G of eq. 4
    del C_bar_ab
    a_p_1 = G * a_1
    a_p_2 = G * a_2
    del G
    C_p_1 = np.hypot(a_p_1, b_1)
    C_p_2 = np.hypot(a_p_2, b_2)

    # --- hue angles h' in degrees, [0, 360); achromatic -> 0 (eq. 7) ---
    h_p_1 = np.where((b_1 == 0) & (a_p_1 == 0), 0, _hue_deg(b_1, a_p_1))
    h_p_2 = np.where((b_2 == 0) & (a_p_2 == 0), 0, _hue_deg(b_2, a_p_2))
    del a_p_1, a_p_2

    # --- differences (eq. 8-11) ---
    # √(C'1 C'2) as √C'1 √C'2: the product overflows float32 at C' ≈ 1.8·10¹⁹ and underflows
    # to 0 (falsely achromatic) below 10⁻¹⁹.
    achromatic = (C_p_1 == 0) | (C_p_2 == 0)
    dh = h_p_2 - h_p_1
    dh = np.where(achromatic, 0, np.where(dh > 180, dh - 360, np.where(dh < -180, dh + 360, dh)))
    delta_H_p = 2 * np.sqrt(C_p_1) * np.sqrt(C_p_2) * np.sin(np.radians(dh * 0.5))
    del dh
    delta_L_p = L_2 - L_1
    delta_C_p = C_p_2 - C_p_1

    # --- means (eq. 12-14) ---
    L_bar_p = (L_1 + L_2) * 0.5
    C_bar_p = (C_p_1 + C_p_2) * 0.5
    del C_p_1, C_p_2
    h_sum = h_p_1 + h_p_2
    far = np.abs(h_p_1 - h_p_2) > 180
    del h_p_1, h_p_2
    h_bar_p = np.where(far, np.where(h_sum < 360, h_sum + 360, h_sum - 360), h_sum)
    h_bar_p *= 0.5
    h_bar_p = np.where(achromatic, h_sum, h_bar_p)      # Sharma eq. 14: C'1 C'2 = 0 -> h'1 + h'2
    del h_sum, far, achromatic

    # --- weighting functions (eq. 15-21) ---
    h_r = np.radians(h_bar_p)
    T = (1 - 0.17 * np.cos(h_r - math.radians(30)) + 0.24 * np.cos(2 * h_r)
         + 0.32 * np.cos(3 * h_r + math.radians(6)) - 0.20 * np.cos(4 * h_r - math.radians(63)))
    del h_r
    S_L = 1 + 0.015 * _s_l_excess(L_bar_p)
    del L_bar_p
    S_C = 1 + 0.045 * C_bar_p
    S_H = 1 + 0.015 * C_bar_p * T
    del T
    delta_theta = 30 * np.exp(-(((h_bar_p - 275) / 25) ** 2))
    R_C = 2 * _sqrt_c7_ratio(C_bar_p)
    R_T = -np.sin(np.radians(2 * delta_theta)) * R_C
    del delta_theta, R_C, C_bar_p, h_bar_p

    # --- ΔE00 (eq. 22) ---
    k_L = 2 if textiles else 1
    dL = delta_L_p / (k_L * S_L)
    dC = delta_C_p / S_C
    dH = delta_H_p / S_H
    d_E = np.sqrt(dL * dL + dC * dC + dH * dH + R_T * dC * dH)
    return CIE2000Split(d_E, dL, dC, dH)


def delta_E_CIE2000(Lab_1: np.ndarray, Lab_2: np.ndarray) -> np.ndarray:
    """ΔE00 only (see :func:`delta_E_CIE2000_split`); symmetric in its arguments."""
    return delta_E_CIE2000_split(Lab_1, Lab_2).delta_E


def delta_E_CIE2000_XYZ(xyz_reference: np.ndarray, xyz_test: np.ndarray, referred: str = "display") -> np.ndarray:
    """Per-pixel ΔE00 between two XYZ images through the colour seam that every comparison uses.

    Parameters
    ----------
    xyz_reference, xyz_test
        (..., 3) CIE 1931 XYZ, display white Y = 1.
    referred
        ``"display"`` (linear sRGB clipped to [0, 1], the report's default) or ``"scene"``;
        see :func:`compare.metrics.lab.prepare_xyz`.

    Returns
    -------
    numpy.ndarray
        (...) float64 ΔE00 (Sharma et al. 2005), NaN where an input pixel is non-finite.
    """
    Lab_1 = XYZ_to_Lab_shared(prepare_xyz(xyz_reference, referred)[0])
    Lab_2 = XYZ_to_Lab_shared(prepare_xyz(xyz_test, referred)[0])
    return np.asarray(delta_E_CIE2000(Lab_1, Lab_2), dtype=np.float64)


def delta_E_CIE1976(Lab_1: np.ndarray, Lab_2: np.ndarray) -> np.ndarray:
    """ΔE*ab, the Euclidean distance in CIELAB (CIE 15:2004 §8.2.4), via colour-science."""
    return np.asarray(colour.delta_E(Lab_1, Lab_2, method="CIE 1976"))


def delta_E_CIE1994(Lab_1: np.ndarray, Lab_2: np.ndarray) -> np.ndarray:
    """ΔE94 with graphic-arts weights (CIE 116-1995), via colour-science.

    Not symmetric: ``Lab_1`` is the reference (its chroma sets S_C and S_H).
    """
    return np.asarray(colour.delta_E(Lab_1, Lab_2, method="CIE 1994"))


DELTA_E_METHODS = {
    "CIE 1976": delta_E_CIE1976,
    "CIE 1994": delta_E_CIE1994,
    "CIE 2000": delta_E_CIE2000,
}


def _key(name: str) -> str:
    return re.sub(r"[\s_\-]", "", str(name)).lower()


_BY_KEY = {_key(k): k for k in DELTA_E_METHODS}


def validate_method(method: str) -> str:
    """Return the canonical registry name of ``method`` or raise :class:`InputError` listing them.

    Examples
    --------
    >>> validate_method("cie2000")
    'CIE 2000'
    """
    canonical = _BY_KEY.get(_key(method))
    if canonical is None:
        raise InputError(f'method={method!r} is invalid, it must be one of {list(DELTA_E_METHODS)}')
    return canonical


def delta_E_map(Lab_reference: np.ndarray, Lab_test: np.ndarray, method: str = "CIE 2000") -> np.ndarray:
    """Per-pixel ΔE between two CIELAB images, reference first.

    Parameters
    ----------
    Lab_reference, Lab_test
        (H, W, 3) CIELAB (white L* = 100), same shape.
    method
        A key of :data:`DELTA_E_METHODS` (case/delimiter-insensitive).

    Returns
    -------
    numpy.ndarray
        (H, W) float32 ΔE (float32 is ample for ΔE ≥ 1e-4 and halves the memory of the maps).
    """
    Lab_reference = np.asarray(Lab_reference)
    Lab_test = np.asarray(Lab_test)
    if Lab_reference.shape != Lab_test.shape or Lab_reference.shape[-1:] != (3,):
        raise InputError(f"Lab_reference {Lab_reference.shape} and Lab_test {Lab_test.shape} must have "
                         "the same shape (..., 3)")
    fn = DELTA_E_METHODS[validate_method(method)]
    return np.asarray(fn(Lab_reference, Lab_test), dtype=np.float32)
