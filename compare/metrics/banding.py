"""Banding (false contours): plateaus of a quantized image over the smooth gradients of a converged one.

Definition (full-reference: a converged float image, its quantized encoding):

1.  **Smooth-gradient mask from a converged image.** The per-pixel gradient ``g`` is the
    magnitude of the mean forward/backward neighbour ΔE00 along x and along y (ΔE00/px). A
    pixel is in the mask if the 7×7 box mean of ``g`` lies in [``g_flat`` = 1e-4,
    ``g_smooth`` = 0.5], the 7×7 maximum stays below ``g_edge`` = 2, and the gradient is
    **coherent**: the norm of the box-mean CIELAB Jacobian is at least ``coherence`` = 0.5 of
    the box mean of its norm. A ramp scores ~1; noise, whose neighbour differences point every
    way, scores ~1/7 in a 7×7 box, so a flat field with Monte Carlo noise is not a gradient.
    The image must be converged: the heuristic renderer's own float image, or a reference
    rendered without path tracing. A noisy image fails the test everywhere.
2.  **Plateaus in the test.** Each row and each column of the quantized test is split into runs
    of identical pixels. A **band edge** is a boundary between two runs both at least ``w_min``
    = 3 px long, with both pixels of the boundary in the mask.
3.  **Step.** ΔE00 between the two test pixels either side of a band edge, with its lightness
    and chroma/hue parts, and ΔE_ITP (ITU-R BT.2124) on a display of ``display_cd_m2`` =
    100 cd/m² white. ΔE_ITP is built on ICtCp, whose PQ curve follows Barten's contrast
    sensitivity model (SMPTE ST 2084; Miller, Nezamabadi & Daly 2013), so 1 ΔE_ITP is about
    one just-noticeable difference at the luminance of the step, chroma included; ΔE00
    relative to white understates how visible dark steps are.
4.  **Headline.** ``banding_score``: the mean, over the mask, of the ΔE_ITP step bounding each
    pixel's plateau, capped at ``score_cap`` = 4 (0 for pixels in no plateau). In JNDs, 0-4.
    ``banded`` is ``banding_score >= flag_score`` = 1: on average a gradient pixel sits in a
    plateau whose edge is a JND. ``visible_area`` is the fraction of the mask in plateaus
    bounded by a step above 1 ΔE_ITP.
5.  **Descriptive figures.** Step p50/p95/max (ΔE00 and ΔE_ITP); the ΔE00 banded area (fraction
    of the mask in a plateau bounded by a step above T, T ∈ {0.3, 0.5, 1.0}); the median band
    width in px.
6.  **Not measurable.** When the mask covers less than ``min_smooth_fraction`` = 1 % of the
    valid image (or fewer than ``min_smooth_px`` = 64 px) there is no smooth gradient to band:
    the result says so (``measurable`` False, ``not_measurable`` the reason) and every figure
    is None, instead of a misleading "no band edge".

Why those choices (docs/metrics.md §4 has the calibration table): on a set of 28 luminance ramps
(grey and chromatic, 5-10 bits, sRGB and linear curves, dithered or not,
:mod:`compare.metrics.ramps`) ``banding_score`` ranks the cases like Netflix's CAMBI (Tandon et
al., PCS 2021) with Spearman 0.89, where the ΔE00 banded area above 0.5 ranked them 0.57 and
called the 8-bit sRGB dark ramp (CAMBI 21) unbanded. Caps from 1 to 16 JND all rank above 0.86;
at 4 the 5- and 6-bit posterisations saturate. Dither and noise create steps but rarely
plateaus of ≥ 3 px, so they contribute little, as intended.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import colour
import numpy as np
from scipy import ndimage

from compare.core.errors import InputError
from compare.metrics.ciede2000_jit import neighbour_delta_E_CIE2000_fast
from compare.metrics.delta_e import delta_E_CIE2000_split
from compare.metrics.lab import XYZ_to_Lab_shared, prepare_xyz, validate_referred

BANDING_THRESHOLDS = (0.3, 0.5, 1.0)

# Two quantized pixels are "identical" when their XYZ agree to this (absolute, Y_white = 1).
# One code step of a 12-bit sRGB encoding near black moves some XYZ component by >= 2e-6
# (1/4095/12.92 times the sRGB matrix's smallest gain, about 0.1), while float32 rounding of
# the same code's XYZ is < 1e-7: the tolerance separates the two. Pass ``test_codes`` for
# deeper encodings.
_SAME_PIXEL_TOL = 1e-6


@dataclass(frozen=True)
class BandingParameters:
    """Parameters of the banding measure (module docstring)."""

    w_min: int = 3                 # px: shortest run that counts as a plateau
    window: int = 7                # px: side of the box for the smoothness test
    g_flat: float = 1e-4           # ΔE00/px: below this mean gradient a region is flat
    g_smooth: float = 0.5          # ΔE00/px: above this mean gradient it is not a smooth ramp
    g_edge: float = 2.0            # ΔE00/px: a neighbour step this large anywhere in the box is an edge
    coherence: float = 0.5         # |mean Jacobian| / mean |Jacobian| in the box: below, it is noise
    thresholds: tuple[float, ...] = BANDING_THRESHOLDS
    display_cd_m2: float = 100.0   # cd/m²: display white for the ΔE_ITP steps (SDR, BT.2124 §1)
    score_cap: float = 4.0         # ΔE_ITP: a step above this many JNDs counts as this many
    flag_score: float = 1.0        # banding_score at or above this: "banded"
    min_smooth_fraction: float = 0.01   # of the valid image, for the measure to be meaningful
    min_smooth_px: int = 64

    def __post_init__(self):
        if not (isinstance(self.w_min, int) and self.w_min >= 1):
            raise InputError(f"w_min must be an integer >= 1, got {self.w_min!r}")
        if not (isinstance(self.window, int) and self.window >= 1 and self.window % 2 == 1):
            raise InputError(f"window must be an odd integer >= 1, got {self.window!r}")
        if not (np.isfinite(self.display_cd_m2) and 0 < self.display_cd_m2 <= 10000):
            raise InputError(f"display_cd_m2 must be in (0, 10000] (PQ's range), got {self.display_cd_m2!r}")
        if not 0 <= self.g_flat < self.g_smooth <= self.g_edge:
            raise InputError("need 0 <= g_flat < g_smooth <= g_edge, got "
                             f"{self.g_flat}, {self.g_smooth}, {self.g_edge}")
        if not 0 <= self.coherence <= 1:
            raise InputError(f"coherence must be in [0, 1], got {self.coherence!r}")
        if not (np.isfinite(self.score_cap) and self.score_cap > 0):
            raise InputError(f"score_cap must be > 0, got {self.score_cap!r}")
        if not (np.isfinite(self.flag_score) and 0 < self.flag_score <= self.score_cap):
            raise InputError(f"flag_score must be in (0, score_cap], got {self.flag_score!r}")
        if not 0 <= self.min_smooth_fraction <= 1:
            raise InputError(f"min_smooth_fraction must be in [0, 1], got {self.min_smooth_fraction!r}")
        if not (isinstance(self.min_smooth_px, int) and self.min_smooth_px >= 1):
            raise InputError(f"min_smooth_px must be an integer >= 1, got {self.min_smooth_px!r}")

    def as_dict(self) -> dict:
        return {"w_min": self.w_min, "window": self.window, "g_flat": self.g_flat,
                "g_smooth": self.g_smooth, "g_edge": self.g_edge, "coherence": self.coherence,
                "thresholds": list(self.thresholds), "display_cd_m2": self.display_cd_m2,
                "score_cap": self.score_cap, "flag_score": self.flag_score,
                "min_smooth_fraction": self.min_smooth_fraction, "min_smooth_px": self.min_smooth_px}


@dataclass(frozen=True)
class BandingResult:
    """Banding figures of one quantized image over the smooth gradients of a converged one.

    Attributes
    ----------
    measurable
        False when the smooth-gradient mask is too small (``not_measurable`` says why); every
        figure below except ``smooth_fraction`` and ``n_edges`` is then None.
    not_measurable
        The reason, or None.
    banding_score
        Mean over the mask of the ΔE_ITP step bounding each pixel's plateau, capped at
        ``score_cap`` (JNDs, 0 to ``score_cap``); the headline.
    banded
        ``banding_score >= flag_score``.
    visible_area
        Fraction of the mask in plateaus bounded by a step above 1 ΔE_ITP (one JND).
    step_p50, step_p95, step_max
        ΔE00 of the steps at band edges (None when there is no band edge).
    step_lightness_p50, step_chromatic_p50
        Median |ΔL'/S_L| and median sqrt((ΔC'/S_C)² + (ΔH'/S_H)²) of the steps: a gray ramp
        has chromatic 0, a coloured ramp whose channels step at different places does not.
    step_itp_p50, step_itp_max
        The same steps in ΔE_ITP (ITU-R BT.2124) on a display whose white is ``display_cd_m2``.
    banded_area
        Threshold T (ΔE00) -> fraction of smooth-mask pixels in a plateau bounded by a step > T.
    band_width_px
        Median length in px of the runs that end at a band edge (None without band edges).
    n_edges
        Band edges found (rows and columns together).
    smooth_fraction
        Fraction of the valid image in the smooth-gradient mask.
    map
        (H, W) float32: the step ΔE00 on both pixels of every band edge (the larger one where a
        pixel borders several), 0 elsewhere.
    smooth_mask
        (H, W) bool smooth-gradient mask.
    parameters
        The :class:`BandingParameters` used.
    """

    measurable: bool
    not_measurable: str | None
    banding_score: float | None
    banded: bool | None
    visible_area: float | None
    step_p50: float | None
    step_p95: float | None
    step_max: float | None
    step_lightness_p50: float | None
    step_chromatic_p50: float | None
    step_itp_p50: float | None
    step_itp_max: float | None
    banded_area: dict[float, float] | None
    band_width_px: float | None
    n_edges: int
    smooth_fraction: float
    map: np.ndarray = field(repr=False)
    smooth_mask: np.ndarray = field(repr=False)
    parameters: BandingParameters = field(default_factory=BandingParameters)

    def as_dict(self) -> dict:
        """JSON-ready figures (no arrays)."""
        area = ({f"{t:g}": v for t, v in self.banded_area.items()} if self.banded_area is not None else None)
        return {"measurable": self.measurable, "not_measurable": self.not_measurable,
                "banding_score": self.banding_score, "banded": self.banded,
                "visible_area": self.visible_area,
                "step_p50": self.step_p50, "step_p95": self.step_p95, "step_max": self.step_max,
                "step_lightness_p50": self.step_lightness_p50,
                "step_chromatic_p50": self.step_chromatic_p50,
                "step_itp_p50": self.step_itp_p50, "step_itp_max": self.step_itp_max,
                "banded_area": area, "band_width_px": self.band_width_px, "n_edges": self.n_edges,
                "smooth_fraction": self.smooth_fraction, "parameters": self.parameters.as_dict()}


def gradient_magnitude(Lab: np.ndarray) -> np.ndarray:
    """Per-pixel ΔE00 gradient magnitude of a CIELAB image, in ΔE00/px.

    Parameters
    ----------
    Lab
        (H, W, 3) CIELAB, H, W ≥ 2.

    Returns
    -------
    numpy.ndarray
        (H, W) float32: hypot(g_x, g_y), g_x the mean of the ΔE00 to the left and right
        neighbours (one of them at the border), g_y likewise. NaN where a neighbour is NaN.

    Examples
    --------
    A lightness ramp of one L* per pixel along x. ΔE00 of a pure lightness step ΔL is ΔL / S_L,
    S_L = 1 + 0.015 (L̄ - 50)² / √(20 + (L̄ - 50)²) (Sharma, Wu and Dalal 2005, eq. 18): at L = 50
    both neighbour steps have L̄ = 50 ± 0.5, S_L = 1 + 0.015 · 0.25 / √20.25 = 1.000833, so the
    gradient is 1 / 1.000833 = 0.99917 ΔE00/px:

    >>> Lab = np.zeros((2, 5, 3)); Lab[..., 0] = np.arange(48.0, 53.0)
    >>> round(float(gradient_magnitude(Lab)[0, 2]), 5)
    0.99917
    """
    Lab32 = np.asarray(Lab, dtype=np.float32)      # float32: ΔE error ~1e-5, far below g_flat
    gh, gv = neighbour_delta_E_CIE2000_fast(Lab32)          # (H, W-1), (H-1, W)
    gh = np.pad(gh, ((0, 0), (1, 1)), mode="edge")
    gv = np.pad(gv, ((1, 1), (0, 0)), mode="edge")
    gx = 0.5 * (gh[:, :-1] + gh[:, 1:])
    gy = 0.5 * (gv[:-1] + gv[1:])
    return np.hypot(gx, gy)


def _norm_last(channels: list[np.ndarray]) -> np.ndarray:
    """``np.linalg.norm(np.stack(channels, -1), axis=-1)`` with the same rounding, from the
    channels as separate planes: numpy reduces a short last axis by adding its elements in order,
    as here. Plane by plane and in place avoids the strided reduction over a last axis of 6
    (several times slower in numpy) and the page faults of fresh temporaries."""
    out = np.multiply(channels[0], channels[0])
    sq = np.empty_like(out)
    for c in channels[1:]:
        np.multiply(c, c, out=sq)
        out += sq
    return np.sqrt(out, out=out)


def gradient_coherence(Lab: np.ndarray, window: int) -> np.ndarray:
    """How much the CIELAB gradient keeps one direction over a box: (H, W) float32 in [0, 1].

    ‖box mean of J‖ / box mean of ‖J‖, J the (3 × 2) Jacobian of (L*, a*, b*) by (y, x) from
    central differences (``numpy.gradient``), ‖·‖ its Frobenius norm. 1 for a linear ramp,
    about 1/√(window²) for uncorrelated noise (a mean of window² random vectors). NaN where
    the box holds a NaN or has no gradient at all. Computed on contiguous planes, one per
    channel of J: the values of the (H, W, 6) formulation, bit for bit, in less time.
    """
    Lab64 = np.asarray(Lab, dtype=np.float64)
    grads = [np.gradient(np.ascontiguousarray(Lab64[..., k])) for k in range(3)]    # (dy, dx) each
    jac = [g[0] for g in grads] + [g[1] for g in grads]                             # 6 x (H, W)
    mean_vec = [ndimage.uniform_filter(j, size=window, mode="nearest") for j in jac]
    mean_norm = ndimage.uniform_filter(_norm_last(jac), size=window, mode="nearest")
    with np.errstate(invalid="ignore", divide="ignore"):
        return (_norm_last(mean_vec) / mean_norm).astype(np.float32)


def smooth_gradient_mask(Lab_converged: np.ndarray, parameters: BandingParameters = BandingParameters(),
                         valid: np.ndarray | None = None) -> np.ndarray:
    """Smooth-gradient mask of a converged image: (H, W) bool, step 1 of the module docstring."""
    g = gradient_magnitude(Lab_converged)
    p = parameters
    # mode="nearest": the box is clipped at the border by repeating it, not padded with zeros
    # (zeros would make every border pixel look flat).
    mean = ndimage.uniform_filter(g, size=p.window, mode="nearest")
    peak = ndimage.maximum_filter(g, size=p.window, mode="nearest")
    coh = gradient_coherence(Lab_converged, p.window)
    with np.errstate(invalid="ignore"):             # NaN compares False: never smooth
        mask = (mean >= p.g_flat) & (mean <= p.g_smooth) & (peak < p.g_edge) & (coh >= p.coherence)
    if valid is not None:
        mask &= valid
    return mask


def _runs_1d(same_next: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Run ids and lengths along the last axis.

    ``same_next`` (R, N-1) bool: pixel i equals pixel i+1. Returns ``run_id`` (R, N) int64,
    consecutive over the flattened array (a new run starts every row), and ``length`` (n_runs,).
    """
    R, n1 = same_next.shape
    start = np.ones((R, n1 + 1), dtype=bool)
    start[:, 1:] = ~same_next
    run_id = np.cumsum(start.ravel()).reshape(R, n1 + 1) - 1
    length = np.bincount(run_id.ravel())
    return run_id, length


def _edges_along_rows(same_next: np.ndarray, smooth: np.ndarray, w_min: int):
    """Band edges of every row: (rows, cols of the right pixel), the runs either side, run data."""
    run_id, length = _runs_1d(same_next)
    left = run_id[:, :-1]
    right = run_id[:, 1:]
    is_edge = (~same_next & smooth[:, :-1] & smooth[:, 1:]
               & (length[left] >= w_min) & (length[right] >= w_min))
    ys, xs = np.nonzero(is_edge)
    xs = xs + 1                                       # column of the pixel right of the edge
    return ys, xs, run_id, length


def _delta_E_ITP(xyz_1: np.ndarray, xyz_2: np.ndarray, white_cd_m2: float) -> np.ndarray:
    """ΔE_ITP (ITU-R BT.2124) between relative XYZ (white Y = 1) shown with a white of
    ``white_cd_m2``: colour-science's ``XYZ_to_ICtCp`` takes absolute XYZ in cd/m²."""
    ictcp_1 = colour.XYZ_to_ICtCp(np.asarray(xyz_1, np.float64) * white_cd_m2)
    ictcp_2 = colour.XYZ_to_ICtCp(np.asarray(xyz_2, np.float64) * white_cd_m2)
    return np.asarray(colour.delta_E(ictcp_1, ictcp_2, method="ITP"), dtype=np.float64)


def _plateau_step(run_id: np.ndarray, n_runs: int, r_right: np.ndarray, step: np.ndarray) -> np.ndarray:
    """(R, N) float64: the largest step on either edge of each pixel's run (0: no band edge)."""
    run_step = np.zeros(n_runs, dtype=np.float64)
    np.maximum.at(run_step, r_right, step)
    np.maximum.at(run_step, r_right - 1, step)      # the runs either side are consecutive ids
    return run_step[run_id]


def _direction(test_xyz: np.ndarray, same_next: np.ndarray, smooth: np.ndarray, w_min: int,
               white_cd_m2: float):
    """Band edges along rows: steps (ΔE00 split, ΔE_ITP), per-pixel plateau steps, run lengths."""
    ys, xs, run_id, length = _edges_along_rows(same_next, smooth, w_min)
    itp = _delta_E_ITP(test_xyz[ys, xs - 1], test_xyz[ys, xs], white_cd_m2)
    # Lab only where a step is measured: band edges are sparse, the image is not.
    split = delta_E_CIE2000_split(XYZ_to_Lab_shared(test_xyz[ys, xs - 1]),
                                  XYZ_to_Lab_shared(test_xyz[ys, xs]))
    step = split.delta_E
    r_right = run_id[ys, xs]
    touched = np.zeros(length.size, dtype=bool)
    touched[r_right] = True
    touched[r_right - 1] = True
    pixel_step = _plateau_step(run_id, length.size, r_right, step)
    pixel_itp = _plateau_step(run_id, length.size, r_right, itp)
    edge_map = np.zeros(smooth.shape, dtype=np.float32)
    np.maximum.at(edge_map, (ys, xs), step.astype(np.float32))
    np.maximum.at(edge_map, (ys, xs - 1), step.astype(np.float32))
    return split, pixel_step, length[touched], edge_map, itp, pixel_itp


def _same_next(test: np.ndarray, codes: bool) -> np.ndarray:
    """(R, N-1) bool: pixel i equals pixel i+1 along axis 1 (channel by channel, for speed)."""
    same = np.ones((test.shape[0], test.shape[1] - 1), dtype=bool)
    for c in range(test.shape[-1]):
        a, b = test[:, 1:, c], test[:, :-1, c]
        same &= (a == b) if codes else (np.abs(a - b) <= _SAME_PIXEL_TOL)
    return same


def not_measurable_reason(n_smooth: int, n_valid: int, parameters: BandingParameters) -> str | None:
    """Why a mask of ``n_smooth`` of ``n_valid`` pixels is too small to measure banding, or None."""
    p = parameters
    need = max(p.min_smooth_px, int(np.ceil(p.min_smooth_fraction * n_valid)))
    if n_smooth >= need:
        return None
    frac = n_smooth / n_valid if n_valid else 0.0
    return (f"not measurable: the smooth-gradient mask covers {n_smooth} px ({frac:.2%} of the image), "
            f"fewer than the {need} px needed; the converged image has no smooth gradient to band "
            "(flat, textured or full of edges)")


def banding_from_lab(Lab_converged: np.ndarray, test_xyz: np.ndarray, test_values: np.ndarray, *,
                     codes: bool = False, parameters: BandingParameters = BandingParameters(),
                     valid: np.ndarray | None = None, smooth_mask: np.ndarray | None = None) -> BandingResult:
    """Banding of a quantized test over the smooth gradients of a converged image in CIELAB.

    Parameters
    ----------
    Lab_converged
        (H, W, 3) CIELAB (shared white) of the converged float image whose smooth gradients are
        examined: the test before quantization, or a noise-free reference.
    test_xyz
        (H, W, 3) CIE XYZ (white Y = 1) of the quantized test, as compared (display-clipped or
        not); converted to CIELAB with the same white only at band edges.
    test_values
        (H, W, C) what decides "identical pixels": integer codes (``codes=True``, exact
        equality) or XYZ (equal within 1e-6).
    parameters
        :class:`BandingParameters`.
    valid
        (H, W) bool pixels finite in both images; the smooth mask is restricted to it.
    smooth_mask
        Precomputed smooth-gradient mask (as returned in a :class:`BandingResult`), to reuse it
        for many tests of one converged image.

    Returns
    -------
    BandingResult
    """
    p = parameters
    H, W = Lab_converged.shape[:2]
    smooth = smooth_mask if smooth_mask is not None else smooth_gradient_mask(Lab_converged, p, valid)
    n_smooth = int(np.count_nonzero(smooth))
    n_valid = int(np.count_nonzero(valid)) if valid is not None else H * W
    smooth_fraction = n_smooth / n_valid if n_valid else 0.0

    rows = _direction(test_xyz, _same_next(test_values, codes), smooth, p.w_min, p.display_cd_m2)
    cols = _direction(test_xyz.swapaxes(0, 1), _same_next(test_values.swapaxes(0, 1), codes),
                      smooth.T, p.w_min, p.display_cd_m2)
    steps = np.concatenate([rows[0].delta_E, cols[0].delta_E])
    edge_map = np.maximum(rows[3], cols[3].T)
    why = not_measurable_reason(n_smooth, n_valid, p)
    if why is not None:
        return BandingResult(False, why, None, None, None, *(None,) * 7, banded_area=None,
                             band_width_px=None, n_edges=int(steps.size), smooth_fraction=smooth_fraction,
                             map=edge_map, smooth_mask=smooth, parameters=p)
    dL = np.abs(np.concatenate([rows[0].dL, cols[0].dL]))
    dCH = np.hypot(np.concatenate([rows[0].dC, cols[0].dC]), np.concatenate([rows[0].dH, cols[0].dH]))
    pixel_step = np.maximum(rows[1], cols[1].T)[smooth]
    pixel_itp = np.maximum(rows[5], cols[5].T)[smooth]
    widths = np.concatenate([rows[2], cols[2]])
    itp = np.concatenate([rows[4], cols[4]])

    area = {t: float(np.count_nonzero(pixel_step > t)) / n_smooth for t in p.thresholds}
    score = float(np.minimum(pixel_itp, p.score_cap).mean())
    visible = float(np.count_nonzero(pixel_itp > 1.0)) / n_smooth
    if steps.size:
        p50, p95 = np.percentile(steps, [50, 95])
        figures = (float(p50), float(p95), float(steps.max()), float(np.median(dL)), float(np.median(dCH)),
                   float(np.median(itp)), float(itp.max()))
        width = float(np.median(widths))
    else:
        figures, width = (None,) * 7, None
    return BandingResult(True, None, score, score >= p.flag_score, visible, *figures, banded_area=area,
                         band_width_px=width, n_edges=int(steps.size), smooth_fraction=smooth_fraction,
                         map=edge_map, smooth_mask=smooth, parameters=p)


def _as_image(name: str, a, shape=None) -> np.ndarray:
    a = np.asarray(a)
    if a.ndim != 3 or a.shape[-1] != 3 or a.shape[0] < 2 or a.shape[1] < 2:
        raise InputError(f"{name} must have shape (H, W, 3) with H, W >= 2, got {a.shape}")
    if shape is not None and a.shape != shape:
        raise InputError(f"{name} has shape {a.shape}, the reference has {shape}")
    return a


def banding_index(reference_xyz: np.ndarray, test_xyz_quantized: np.ndarray, *,
                  test_codes: np.ndarray | None = None, referred: str = "display",
                  parameters: BandingParameters | None = None) -> BandingResult:
    """Banding of a quantized test image over the smooth gradients of a converged one (module docstring).

    Parameters
    ----------
    reference_xyz
        (H, W, 3) CIE XYZ (white Y = 1) of the **converged** float image (the test before
        quantization, or a noise-free reference), H, W ≥ 2. A Monte Carlo image leaves the
        mask empty and the result not measurable.
    test_xyz_quantized
        (H, W, 3) CIE XYZ of the test after quantization (e.g. decoded 8-bit sRGB codes).
    test_codes
        Optional (H, W, 3) integer codes of the test: runs are then found by exact equality of
        the codes instead of XYZ within 1e-6 (needed beyond 12 bits).
    referred
        ``"display"`` (default) or ``"scene"``, as in :func:`compare.metrics.compare_images`.
    parameters
        :class:`BandingParameters`.

    Returns
    -------
    BandingResult

    Raises
    ------
    InputError
        Wrong shapes or mismatched sizes.

    Notes
    -----
    Non-finite pixels of either image are left out of the smooth mask (and so of every
    figure); they are not replaced. Count them with :func:`compare.metrics.compare_images`.
    """
    validate_referred(referred)
    ref = _as_image("reference_xyz", reference_xyz)
    test = _as_image("test_xyz_quantized", test_xyz_quantized, ref.shape)
    if test_codes is not None:
        test_codes = np.asarray(test_codes)
        if test_codes.shape != ref.shape or test_codes.dtype.kind not in "iu":
            raise InputError(f"test_codes must be integers of shape {ref.shape}, "
                             f"got {test_codes.dtype} {test_codes.shape}")
    valid = np.isfinite(ref).all(axis=-1) & np.isfinite(test).all(axis=-1)
    with np.errstate(invalid="ignore"):             # only at non-finite pixels, kept out of the mask
        Lab_ref = XYZ_to_Lab_shared(prepare_xyz(ref, referred)[0])
        test_prep = prepare_xyz(test, referred)[0]
    return banding_from_lab(Lab_ref, test_prep, test_codes if test_codes is not None else test,
                            codes=test_codes is not None, parameters=parameters or BandingParameters(),
                            valid=valid)
