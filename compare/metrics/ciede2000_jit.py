"""CIELAB and CIEDE2000 with its lightness/chroma/hue split as one fused kernel (Dr.Jit, LLVM).

The same equations, branch rules and float32 arithmetic as the numpy reference
:func:`compare.metrics.delta_e.delta_E_CIE2000_split` (Sharma, Wu & Dalal 2005, eq. 1-22, with
colour-science's hue conventions), in one pass over the pixels instead of some sixty numpy
passes over whole-image temporaries. numpy's float32 ``arctan2`` is not vectorised (24 ms per
786k values on the 2-core Xeon this was measured on, 30x a multiply pass), and it runs twice
per ΔE00: in one kernel the whole ΔE00 costs less than that one ``arctan2``.

The transcendental functions are Dr.Jit's own (a few float32 ulp, where numpy's are within
about 1 ulp): ΔE00 agrees with the numpy float32 path to ~1e-5 and stays within the 1e-4 of
float64 that the float32 path is held to (tests/test_metrics_delta_e.py), except within one
float32 rounding of CIEDE2000's own discontinuity at hue differences of 180° (Sharma's pair 14),
where any two implementations may fall on different sides.

:func:`lab_delta_E_CIE2000_fast` goes one step earlier, from the two prepared XYZ images: CIELAB
in float64 with the one shared white (the equations of ``colour.XYZ_to_Lab``, CIE 15:2004
§8.2.1), rounded to float32 as :func:`compare.metrics.comparison.compare_images` rounds it, then
ΔE00 and its split, in the same kernel.

Without a usable Dr.Jit LLVM backend, or for float64 input, the numpy reference runs.
"""

from __future__ import annotations

import math

import numpy as np

from compare.core.llvm import drjit_llvm_usable
from compare.metrics.delta_e import CIE2000Split, delta_E_CIE2000_split
from compare.metrics.lab import WHITE_XYZ_LAB, XYZ_to_Lab_shared


def _pow7(x):
    x2 = x * x
    return x2 * x2 * x2 * x


def _sqrt_c7_ratio(dr, C):
    """√(C⁷ / (C⁷ + 25⁷)) as √(1 / (1 + (25/C)⁷)): no C⁷, which overflows float32 above
    C ≈ 3.2·10⁵ (the form of :func:`compare.metrics.delta_e.delta_E_CIE2000_split`; (25/C)⁷ = inf
    at C = 0 gives 0, the limit)."""
    return dr.sqrt(1.0 / (1.0 + _pow7(25.0 / C)))


def _s_l_excess(dr, L_bar):
    """(L̄′ − 50)² / √(20 + (L̄′ − 50)²) as |d| / √(1 + 20/d²), without d² (overflow at 1.8·10¹⁹)."""
    d = dr.abs(L_bar - 50.0)
    return d / dr.sqrt(1.0 + 20.0 / (d * d))


def _hue_deg(dr, b, a):
    """atan2(b, a) in degrees in [0, 360), 0 for an achromatic colour (eq. 7)."""
    h = dr.atan2(b, a) * (180.0 / math.pi)
    h = dr.select(h < 0, h + 360.0, h)
    return dr.select((b == 0) & (a == 0), 0.0, h)


def _split_kernel(dr, L_1, a_1, b_1, L_2, a_2, b_2, k_L: float):
    """The equations of :func:`compare.metrics.delta_e.delta_E_CIE2000_split` on Dr.Jit arrays."""
    C_bar_ab = (dr.sqrt(a_1 * a_1 + b_1 * b_1) + dr.sqrt(a_2 * a_2 + b_2 * b_2)) * 0.5
    G = 1.5 - 0.5 * _sqrt_c7_ratio(dr, C_bar_ab)                   # 1 + G of eq. 4
    a_p_1, a_p_2 = G * a_1, G * a_2
    C_p_1 = dr.sqrt(a_p_1 * a_p_1 + b_1 * b_1)
    C_p_2 = dr.sqrt(a_p_2 * a_p_2 + b_2 * b_2)
    h_p_1, h_p_2 = _hue_deg(dr, b_1, a_p_1), _hue_deg(dr, b_2, a_p_2)
    # √(C'1 C'2) as √C'1 √C'2: the product overflows float32 at C' ≈ 1.8·10¹⁹
    achromatic = (C_p_1 == 0) | (C_p_2 == 0)
    dh = h_p_2 - h_p_1
    dh = dr.select(dh > 180, dh - 360.0, dr.select(dh < -180, dh + 360.0, dh))
    dh = dr.select(achromatic, 0.0, dh)
    delta_H_p = 2.0 * dr.sqrt(C_p_1) * dr.sqrt(C_p_2) * dr.sin(dh * 0.5 * (math.pi / 180.0))
    L_bar_p = (L_1 + L_2) * 0.5
    C_bar_p = (C_p_1 + C_p_2) * 0.5
    h_sum = h_p_1 + h_p_2
    far = dr.abs(h_p_1 - h_p_2) > 180
    h_bar_p = dr.select(far, dr.select(h_sum < 360, h_sum + 360.0, h_sum - 360.0), h_sum) * 0.5
    h_bar_p = dr.select(achromatic, h_sum, h_bar_p)                # eq. 14: C'1 C'2 = 0 -> h'1 + h'2
    h_r = h_bar_p * (math.pi / 180.0)
    T = (1.0 - 0.17 * dr.cos(h_r - math.radians(30)) + 0.24 * dr.cos(2.0 * h_r)
         + 0.32 * dr.cos(3.0 * h_r + math.radians(6)) - 0.20 * dr.cos(4.0 * h_r - math.radians(63)))
    S_L = 1.0 + 0.015 * _s_l_excess(dr, L_bar_p)
    S_C = 1.0 + 0.045 * C_bar_p
    S_H = 1.0 + 0.015 * C_bar_p * T
    delta_theta = 30.0 * dr.exp(-dr.square((h_bar_p - 275.0) / 25.0))
    R_C = 2.0 * _sqrt_c7_ratio(dr, C_bar_p)
    R_T = -dr.sin(2.0 * delta_theta * (math.pi / 180.0)) * R_C
    dL = (L_2 - L_1) / (k_L * S_L)
    dC = (C_p_2 - C_p_1) / S_C
    dH = delta_H_p / S_H
    dE = dr.sqrt(dL * dL + dC * dC + dH * dH + R_T * dC * dH)
    return dE, dL, dC, dH


def _planar(dr, Float, a: np.ndarray, dtype=np.float32):
    """Three Dr.Jit arrays (the channels) of a (..., 3) numpy array, in ``dtype``."""
    flat = np.ascontiguousarray(a, dtype=dtype).reshape(-1)
    src = Float(flat)
    from drjit.llvm import UInt32
    i = dr.arange(UInt32, flat.size // 3) * 3
    return tuple(dr.gather(Float, src, i + k) for k in range(3))


def _lab_kernel(dr, X, Y, Z):
    """CIELAB of XYZ (white :data:`compare.metrics.lab.WHITE_XYZ_LAB`), as ``colour.XYZ_to_Lab``:
    f(t) = t^(1/3) above (24/116)^3, else (841/108) t + 16/116 (CIE 15:2004 eq. 8.3-8.7)."""
    def f(v, v_n):
        t = v / v_n
        return dr.select(t > (24 / 116) ** 3, dr.cbrt(t), (841 / 108) * t + 16 / 116)
    f_X, f_Y, f_Z = (f(v, float(n)) for v, n in zip((X, Y, Z), WHITE_XYZ_LAB))
    return 116.0 * f_Y - 16.0, 500.0 * (f_X - f_Y), 200.0 * (f_Y - f_Z)


def lab_delta_E_CIE2000_fast(xyz_1: np.ndarray, xyz_2: np.ndarray) -> tuple[np.ndarray, np.ndarray, CIE2000Split]:
    """CIELAB of two prepared XYZ images and the CIEDE2000 split between them, in one kernel.

    Parameters
    ----------
    xyz_1, xyz_2
        (..., 3) float CIE XYZ of the reference and of the test after
        :func:`compare.metrics.lab.prepare_xyz` (white Y = 1), same shape.

    Returns
    -------
    Lab_1, Lab_2 : numpy.ndarray
        (..., 3) float32 CIELAB (computed in float64, then rounded), views with a 16-byte pixel
        stride (not C-contiguous) when Dr.Jit ran.
    split : CIE2000Split
        (...) float32 ΔE00 and its terms, as :func:`delta_E_CIE2000_split_fast` of the two.
        NaN where an input channel is NaN (as the numpy path).
    """
    if xyz_1.shape != xyz_2.shape or xyz_1.shape[-1:] != (3,) or xyz_1.size == 0 or not drjit_llvm_usable()[0]:
        Lab_1 = XYZ_to_Lab_shared(xyz_1).astype(np.float32)
        Lab_2 = XYZ_to_Lab_shared(xyz_2).astype(np.float32)
        return Lab_1, Lab_2, delta_E_CIE2000_split(Lab_1, Lab_2)
    import drjit as dr
    from drjit.llvm import Array4f, Float, Float64, UInt32
    labs = [tuple(Float(c) for c in _lab_kernel(dr, *_planar(dr, Float64, x, np.float64))) for x in (xyz_1, xyz_2)]
    split = _split_kernel(dr, *labs[0], *labs[1], k_L=1.0)
    n = dr.width(split[0])
    bufs = []
    for L, a, b in labs:
        buf = dr.empty(Float, 4 * n)
        dr.scatter(buf, Array4f(L, a, b, 0.0), dr.arange(UInt32, n))     # one packet store per pixel
        bufs.append(buf)
    dr.eval(bufs, split)
    shape = xyz_1.shape[:-1]
    Lab_1, Lab_2 = (np.asarray(b).reshape(*shape, 4)[..., :3] for b in bufs)
    return Lab_1, Lab_2, CIE2000Split(*(np.asarray(v).reshape(shape) for v in split))


def delta_E_CIE2000_split_fast(Lab_1: np.ndarray, Lab_2: np.ndarray, *, textiles: bool = False) -> CIE2000Split:
    """:func:`compare.metrics.delta_e.delta_E_CIE2000_split` for float32 input, in one kernel.

    Parameters
    ----------
    Lab_1, Lab_2
        (..., 3) CIELAB of the reference and of the test, same shape. Both float32: the fused
        float32 kernel; anything else (or no usable Dr.Jit LLVM backend): the numpy reference.
    textiles
        k_L = 2 (textiles) instead of 1 (graphic arts).

    Returns
    -------
    CIE2000Split
        (...) float32 ΔE00 and the signed terms ΔL'/(k_L S_L), ΔC'/(k_C S_C), ΔH'/(k_H S_H);
        NaN wherever an input channel is NaN.
    """
    Lab_1, Lab_2 = np.asarray(Lab_1), np.asarray(Lab_2)
    if (Lab_1.dtype != np.float32 or Lab_2.dtype != np.float32 or Lab_1.shape != Lab_2.shape
            or Lab_1.shape[-1:] != (3,) or Lab_1.size == 0 or not drjit_llvm_usable()[0]):
        return delta_E_CIE2000_split(Lab_1, Lab_2, textiles=textiles)
    import drjit as dr
    from drjit.llvm import Float
    out = _split_kernel(dr, *_planar(dr, Float, Lab_1), *_planar(dr, Float, Lab_2),
                        k_L=2.0 if textiles else 1.0)
    dr.eval(out)
    shape = Lab_1.shape[:-1]
    return CIE2000Split(*(np.asarray(v).reshape(shape) for v in out))


def neighbour_delta_E_CIE2000_fast(Lab: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """ΔE00 of every pixel to its right and to its lower neighbour (float32, one kernel).

    Parameters
    ----------
    Lab
        (H, W, 3) CIELAB, H, W >= 2.

    Returns
    -------
    horizontal : numpy.ndarray
        (H, W-1) float32 ΔE00(Lab[:, :-1], Lab[:, 1:]).
    vertical : numpy.ndarray
        (H-1, W) float32 ΔE00(Lab[:-1], Lab[1:]).

    The values of :func:`delta_E_CIE2000_split_fast` on those slices, without copying them out.
    """
    Lab32 = np.asarray(Lab, dtype=np.float32)
    H, W = Lab32.shape[:2]
    if not drjit_llvm_usable()[0]:
        return (delta_E_CIE2000_split(Lab32[:, :-1], Lab32[:, 1:]).delta_E,
                delta_E_CIE2000_split(Lab32[:-1], Lab32[1:]).delta_E)
    import drjit as dr
    from drjit.llvm import Float, UInt32
    src = Float(np.ascontiguousarray(Lab32).reshape(-1))

    def pixel(p):
        return tuple(dr.gather(Float, src, p * 3 + k) for k in range(3))

    i = dr.arange(UInt32, H * (W - 1))
    y = i // (W - 1)
    p = i + y                                         # y·W + x with x = i - y·(W-1)
    gh = _split_kernel(dr, *pixel(p), *pixel(p + 1), k_L=1.0)[0]
    j = dr.arange(UInt32, (H - 1) * W)
    gv = _split_kernel(dr, *pixel(j), *pixel(j + W), k_L=1.0)[0]
    dr.eval(gh, gv)
    return np.asarray(gh).reshape(H, W - 1), np.asarray(gv).reshape(H - 1, W)
