"""``compare_images``: the per-pixel comparison of a test image against a reference.

Pipeline (docs/metrics.md), reference first everywhere::

    XYZ (white Y = 1) ─prepare (display: clip linear sRGB to [0,1] | scene)─▶ Lab (one D65 white)
        ─▶ ΔE map (CIE 2000 default) + CIEDE2000 split ΔL'/ΔC'/ΔH'
        ─▶ pooled statistics per mask (all, background, interior, silhouette, object_<k>),
           each with the reference noise floor, a noise-corrected value and a 95 % interval
        ─▶ banding of the test's 8-bit display encoding over the smooth gradients of a
           converged image (the test's own float image unless one is given)
        ─▶ FLIP (LDR) as a second opinion

Examples
--------
Two uniform neutral greys at L* = 50 and 52: ΔE00 of a pure lightness difference is
ΔL / S_L with S_L = 1 + 0.015 (L̄ - 50)² / √(20 + (L̄ - 50)²) at the mean L̄ = 51 (Sharma, Wu and
Dalal 2005, eq. 18), 2 / 1.00327 = 1.99347:

>>> from compare.core.colour import D65_XYZ
>>> def grey(L):
...     return np.broadcast_to(((L + 16) / 116) ** 3 * D65_XYZ, (8, 8, 3)).astype(np.float32)
>>> cmp = compare_images(grey(50), grey(52), banding=False, flip=False)
>>> round(cmp.stats["all"]["mean"], 4)
1.9935
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from compare.core.colour import D65_XYZ, linear_srgb_to_xyz, xyz_to_linear_srgb
from compare.core.errors import InputError, NumericalWarning
from compare.core.result import NoiseFloor, RenderResult
from compare.metrics.banding import BandingParameters, BandingResult, banding_from_lab
from compare.metrics.ciede2000_jit import lab_delta_E_CIE2000_fast
from compare.metrics.delta_e import delta_E_map, validate_method
from compare.metrics.encoding import get_encoding
from compare.metrics.flip import DEFAULT_PPD, flip_ldr
from compare.metrics.lab import XYZ_to_Lab_shared, prepare_xyz, validate_referred
from compare.metrics.masks import region_masks
from compare.metrics.pooling import JND_CIE1976, THRESHOLDS, pool

SCHEMA = "compare.metrics/1"


@dataclass(frozen=True)
class Comparison:
    """Everything :func:`compare_images` measured for one (reference, test) pair.

    Attributes
    ----------
    maps
        name -> (H, W) float32: ``delta_e`` (the chosen method), ``dL``, ``dC``, ``dH``
        (signed CIEDE2000 terms, test minus reference), ``flip`` (if computed) and
        ``banding`` (step ΔE00 at band edges, if computed). The four ΔE maps are NaN
        exactly at the pixels that are non-finite in either input (see ``non_finite``) and
        nowhere else; ``banding`` is 0 there (no band edge), ``flip`` is then absent.
    stats
        mask name -> pooled statistics of ``delta_e`` over that mask:
        ``{"n", "mean", "median", "p95", "p99", "max", "frac_above_1", "frac_above_2",
        "noise_floor": {same keys}, "resolved": {same keys -> bool | None}, "floor_source",
        "corrected": {same keys}, "ci95": {same keys -> [lo, hi]}, "noise_floor_ci95",
        "mean_abs_dL", "mean_abs_dC", "mean_abs_dH", "flip_mean"}``.
    banding
        :class:`BandingResult` of the test's quantized display encoding, or None.
    masks
        mask name -> (H, W) bool.
    flip_mean
        Mean LDR-FLIP over the whole image, or None (not requested or not computable).
    method, referred
        ΔE method and ``"display"``/``"scene"``.
    gamut
        ``{"reference": {...}, "test": {...}}`` over-range / out-of-gamut / L* > 100 counts and
        fractions (:class:`compare.metrics.lab.GamutCounts`).
    non_finite
        ``{"reference": n, "test": n, "metric": n, "excluded": n}``: pixels with a non-finite
        channel in either input, pixels whose colour difference is non-finite although both
        inputs are finite, and the union of both (excluded from every statistic).
    notes
        Human-readable notes (what was skipped and why, CIELAB extrapolation, ...).
    parameters
        Everything that chose how the figures were made.
    compute_s
        Wall time of the comparison, in seconds.
    """

    maps: dict[str, np.ndarray]
    stats: dict[str, dict[str, Any]]
    banding: BandingResult | None
    masks: dict[str, np.ndarray] = field(repr=False)
    flip_mean: float | None
    method: str
    referred: str
    gamut: dict[str, dict]
    non_finite: dict[str, int]
    notes: tuple[str, ...]
    parameters: dict[str, Any]
    compute_s: float

    def as_dict(self) -> dict:
        """JSON-ready summary (no arrays): schema, settings, gamut, counts, stats, banding, FLIP."""
        return {"schema": SCHEMA, "method": self.method, "referred": self.referred,
                "parameters": dict(self.parameters), "gamut": self.gamut,
                "non_finite": dict(self.non_finite), "stats": self.stats,
                "banding": self.banding.as_dict() if self.banding is not None else None,
                "flip_mean": self.flip_mean, "maps": sorted(self.maps), "notes": list(self.notes),
                "compute_s": self.compute_s}


# ---------------------------------------------------------------- input handling

def _unpack(name: str, x, object_id) -> tuple[np.ndarray, np.ndarray | None, NoiseFloor | None]:
    if isinstance(x, RenderResult):
        if object_id is not None:
            raise InputError(f"{name} is a RenderResult: its object_id is used; do not pass "
                             f"{name}_object_id as well")
        return np.asarray(x.xyz), np.asarray(x.object_id), x.noise_floor
    return np.asarray(x), (None if object_id is None else np.asarray(object_id)), None


def _halves(reference, given) -> tuple[np.ndarray, np.ndarray] | None:
    """The reference's two independent halves (XYZ), from ``given`` or the RenderResult's extras."""
    if given is not None:
        try:
            a, b = given
        except (TypeError, ValueError):
            raise InputError("reference_halves must be a pair (half_a_xyz, half_b_xyz) of "
                             "(H, W, 3) XYZ arrays") from None
        return np.asarray(a), np.asarray(b)
    extras = getattr(reference, "extras", None)
    if isinstance(extras, dict) and extras.get("half_a_xyz") is not None and extras.get("half_b_xyz") is not None:
        return np.asarray(extras["half_a_xyz"]), np.asarray(extras["half_b_xyz"])
    return None


def _check_image(name: str, xyz: np.ndarray, shape=None) -> None:
    if xyz.ndim != 3 or xyz.shape[-1] != 3:
        raise InputError(f"{name} must be an (H, W, 3) CIE XYZ image, got shape {xyz.shape}")
    if xyz.dtype.kind not in "fiu":
        raise InputError(f"{name} must be a real numeric array, got dtype {xyz.dtype}")
    if min(xyz.shape[:2]) < 1:
        raise InputError(f"{name} is empty: shape {xyz.shape}")
    if shape is not None and xyz.shape != shape:
        raise InputError(f"{name} has shape {xyz.shape} but reference has shape {shape}: "
                         "the two images must have the same size")


def _finite_pixels(img: np.ndarray) -> np.ndarray:
    """(H, W) bool: every channel finite. Channel by channel: a reduction over a last axis of 3
    is several times slower in numpy."""
    f = np.isfinite(img[..., 0])
    f &= np.isfinite(img[..., 1])
    f &= np.isfinite(img[..., 2])
    return f


def _floor(noise_floor, shape) -> tuple[np.ndarray | None, tuple[float, float] | None]:
    """(map, None) or (None, (mean, p95)) of the half-vs-half ΔE00, or (None, None)."""
    if noise_floor is None:
        return None, None
    if isinstance(noise_floor, NoiseFloor):
        if noise_floor.map is not None:
            return _floor(noise_floor.map, shape)
        return None, (float(noise_floor.mean), float(noise_floor.p95))
    if np.isscalar(noise_floor):
        v = float(noise_floor)
        if not (np.isfinite(v) and v >= 0):
            raise InputError(f"noise_floor must be >= 0 and finite, got {noise_floor!r}")
        return None, (v, v)
    m = np.asarray(noise_floor, dtype=np.float64)
    if m.shape != shape:
        raise InputError(f"noise_floor map has shape {m.shape}, the images are {shape}")
    bad = int(np.count_nonzero(~np.isfinite(m)))
    if bad:
        raise InputError(f"noise_floor map has {bad} non-finite pixels")
    return m, None


# ---------------------------------------------------------------- the comparison

def compare_images(reference, test, *, method: str = "CIE 2000", referred: str = "display",
                   banding: bool = True, flip: bool = True, noise_floor=None,
                   reference_object_id: np.ndarray | None = None,
                   test_object_id: np.ndarray | None = None,
                   banding_encoding: str | None = "srgb8",
                   banding_parameters: BandingParameters | None = None,
                   banding_seed: int = 0, banding_gradient_xyz: np.ndarray | None = None,
                   ppd: float = DEFAULT_PPD,
                   reference_halves: tuple[np.ndarray, np.ndarray] | None = None) -> Comparison:
    """Compare a test image with a reference: ΔE maps, pooled statistics per mask, banding, FLIP.

    Parameters
    ----------
    reference, test
        :class:`compare.core.result.RenderResult` (its ``xyz``, ``object_id`` and, for the
        reference, ``noise_floor`` are used) or (H, W, 3) CIE XYZ arrays, display white Y = 1.
    method
        ΔE of the ``delta_e`` map and the pooled statistics: ``"CIE 2000"`` (default),
        ``"CIE 1976"`` or ``"CIE 1994"`` (not symmetric: reference first). The CIEDE2000 split
        maps are computed in every case.
    referred
        ``"display"`` (default): linear sRGB clipped to [0, 1], as a monitor shows it.
        ``"scene"``: XYZ as rendered; L* > 100 in highlights (counted in ``gamut``).
    banding
        Measure banding (:mod:`compare.metrics.banding`) of the test's quantized encoding.
    flip
        Compute LDR-FLIP (needs every pixel finite; otherwise skipped, with a note).
    noise_floor
        Overrides the reference's: a :class:`NoiseFloor`, an (H, W) half-vs-half ΔE00 map, or
        a scalar half-vs-half ΔE00. Each statistic's floor is that statistic of half the
        half-vs-half ΔE (:mod:`compare.metrics.pooling`).
    reference_object_id, test_object_id
        (H, W) integer object ids (-1 background) for raw-array inputs; they build the masks.
    banding_encoding
        Encoding of the test before the banding measure (:data:`compare.metrics.encoding.ENCODINGS`,
        default ``"srgb8"``, the 8-bit display encoding), or None if the test is already quantized.
    banding_parameters
        :class:`BandingParameters`.
    banding_seed
        Seed for a dithered ``banding_encoding``.
    banding_gradient_xyz
        (H, W, 3) CIE XYZ of the **converged** image whose smooth gradients the banding measure
        examines (e.g. a reference rendered without path tracing). Default: the test's own
        float image before ``banding_encoding`` (a rasterizer's output is converged); with
        ``banding_encoding=None`` the reference, which must then be converged. Never a
        Monte Carlo image: its noise is not a gradient and leaves banding not measurable.
    ppd
        FLIP's pixels per degree.
    reference_halves
        ``(half_a_xyz, half_b_xyz)``: the reference's two independent halves (the reference is
        their mean), for raw-array references; a RenderResult reference brings its own
        (``extras["half_a_xyz"]``, ``["half_b_xyz"]``). With them every statistic gets its
        noise-corrected value and 95 % interval from the test's ΔE against each half, and the
        floor is the ΔE between the halves in this comparison's method and referral
        (:mod:`compare.metrics.pooling`).

    Returns
    -------
    Comparison

    Raises
    ------
    InputError
        Wrong shapes, mismatched sizes, bad method/referred/encoding, bad noise floor.

    Warns
    -----
    NumericalWarning
        Non-finite pixels in either image: counted and excluded from every mask, never replaced.
    """
    t0 = time.perf_counter()
    method = validate_method(method)
    validate_referred(referred)
    enc = get_encoding(banding_encoding) if (banding and banding_encoding is not None) else None
    ref_xyz, ref_id, ref_floor = _unpack("reference", reference, reference_object_id)
    test_xyz, test_id, _ = _unpack("test", test, test_object_id)
    _check_image("reference", ref_xyz)
    _check_image("test", test_xyz, ref_xyz.shape)
    shape = ref_xyz.shape[:2]
    floor_map, floor_scalar = _floor(noise_floor if noise_floor is not None else ref_floor, shape)
    halves = _halves(reference, reference_halves)
    notes: list[str] = []
    if halves is not None:
        for h, hname in zip(halves, ("half A", "half B")):
            _check_image(f"reference_halves ({hname})", h, ref_xyz.shape)
    valid, non_finite = _non_finite(ref_xyz, test_xyz, notes)
    halves = _usable_halves(halves, valid, noise_floor, notes)
    seam = _colour_seam(ref_xyz, test_xyz, referred, method, halves)
    valid = _count_metric_non_finite(seam.delta_e, valid, non_finite, notes)
    masks = region_masks(ref_id, test_id, valid)
    if referred == "scene" and (seam.ref_gamut.l_star_over_100 or seam.test_gamut.l_star_over_100):
        notes.append(f"scene-referred: {seam.ref_gamut.l_star_over_100} reference and "
                     f"{seam.test_gamut.l_star_over_100} test pixels have L* > 100, where CIELAB is "
                     "extrapolated beyond its design range")
    maps = _masked_maps(seam, valid)
    flip_mean = None
    if flip and non_finite["excluded"]:
        notes.append("FLIP skipped: it needs every pixel finite")
    elif flip:
        maps["flip"], flip_mean = _flip(seam, ppd, referred, notes)
    band = None
    if banding and min(shape) >= 2:
        band = _banding(seam, test_xyz, valid, enc, referred, banding_parameters, banding_seed,
                        banding_gradient_xyz)
        maps["banding"] = band.map
        if not band.measurable:
            notes.append(f"banding {band.not_measurable}")
    elif banding:
        notes.append("banding skipped: the image is narrower than 2 px")
    stats = _pool_masks(maps, masks, method, floor_map, floor_scalar, seam, halves)
    params = _parameters(method, referred, banding, banding_encoding, banding_parameters,
                         banding_gradient_xyz, enc, flip, ppd, halves, floor_map, floor_scalar)
    return Comparison(maps=maps, stats=stats, banding=band, masks=masks, flip_mean=flip_mean,
                      method=method, referred=referred,
                      gamut={"reference": seam.ref_gamut.as_dict(), "test": seam.test_gamut.as_dict()},
                      non_finite=non_finite, notes=tuple(notes), parameters=params,
                      compute_s=time.perf_counter() - t0)


# ---------------------------------------------------------------- the steps of compare_images

def _non_finite(ref_xyz: np.ndarray, test_xyz: np.ndarray, notes: list[str]) -> tuple[np.ndarray, dict]:
    """(H, W) bool pixels finite in both images, and the counts: non-finite pixels are counted
    and excluded, never replaced."""
    ref_ok = _finite_pixels(ref_xyz)
    test_ok = _finite_pixels(test_xyz)
    valid = ref_ok & test_ok
    non_finite = {"reference": int(ref_ok.size - np.count_nonzero(ref_ok)),
                  "test": int(test_ok.size - np.count_nonzero(test_ok)),
                  "metric": 0,
                  "excluded": int(valid.size - np.count_nonzero(valid))}
    if non_finite["excluded"]:
        warnings.warn(f"non-finite pixels: {non_finite['reference']} in the reference, "
                      f"{non_finite['test']} in the test; {non_finite['excluded']} pixels excluded "
                      "from every statistic (not replaced)", NumericalWarning, stacklevel=3)
        notes.append(f"{non_finite['excluded']} pixels with non-finite values excluded; maps are NaN there")
    return valid, non_finite


def _count_metric_non_finite(dE: np.ndarray, valid: np.ndarray, non_finite: dict[str, int],
                             notes: list[str]) -> np.ndarray:
    """Count the ΔE values that are non-finite although both inputs are finite, and exclude them.

    dE : (H, W) ΔE map; valid : (H, W) bool, both inputs finite. ``non_finite["metric"]`` and
    ``["excluded"]`` grow by their number (a warning and a note say so); returns the narrowed
    mask. The metric is written not to overflow (compare.metrics.delta_e), so a count here is
    a defect to report, never a value to hide.
    """
    bad = valid & ~np.isfinite(dE)
    n = int(np.count_nonzero(bad))
    if not n:
        return valid
    non_finite["metric"] += n
    non_finite["excluded"] += n
    warnings.warn(f"{n} pixels with finite inputs have a non-finite colour difference; excluded "
                  "from every statistic (not replaced)", NumericalWarning, stacklevel=3)
    notes.append(f"{n} pixels with a non-finite colour difference excluded; maps are NaN there")
    return valid & ~bad


def _usable_halves(halves, valid: np.ndarray, noise_floor, notes: list[str]):
    """The reference halves if they serve for the floor and intervals, else None (with a note)."""
    if halves is None:
        return None
    if noise_floor is not None:
        notes.append("noise_floor given: it replaces the reference's halves for the floor and intervals")
        return None
    halves_ok = _finite_pixels(halves[0]) & _finite_pixels(halves[1])
    if not halves_ok[valid].all():
        notes.append(f"{int(np.count_nonzero(valid & ~halves_ok))} pixels are non-finite in a "
                     "reference half: intervals from the noise floor only")
        return None
    return halves


@dataclass(frozen=True)
class _Seam:
    """Both images through the colour seam: prepared XYZ (H, W, 3) float64, gamut counts, float32
    CIELAB (H, W, 3), the CIEDE2000 split, the map of the chosen method (H, W) and, with the
    reference halves, the test's ΔE against each half and the ΔE between the halves."""

    ref_prep: np.ndarray
    test_prep: np.ndarray
    ref_gamut: Any
    test_gamut: Any
    Lab_ref32: np.ndarray
    Lab_test32: np.ndarray
    split: Any
    delta_e: np.ndarray
    half_maps: tuple | None
    halves_map: np.ndarray | None


def _colour_seam(ref_xyz, test_xyz, referred: str, method: str, halves) -> _Seam:
    """One white for both images: prepare, CIELAB, ΔE00 with its split (one fused pass, float32
    arithmetic: the renderers hand over float32 XYZ, and the ΔE00 error it adds, < 1e-4
    (tests/test_metrics_comparison.py), is far below any threshold used)."""
    with np.errstate(invalid="ignore", over="ignore"):      # only at non-finite pixels, masked later
        ref_prep, ref_gamut = prepare_xyz(ref_xyz, referred)
        test_prep, test_gamut = prepare_xyz(test_xyz, referred)
        Lab_ref32, Lab_test32, split = lab_delta_E_CIE2000_fast(ref_prep, test_prep)
        if method == "CIE 2000":
            dE = split.delta_E
        else:
            Lab_ref, Lab_test = XYZ_to_Lab_shared(ref_prep), XYZ_to_Lab_shared(test_prep)
            dE = delta_E_map(Lab_ref, Lab_test, method)
        half_maps = halves_map = None
        if halves is not None:
            # ΔE of the test against each half and between the halves, prepared exactly as the
            # reference (so a scene-referred comparison gets a scene-referred floor)
            h_prep = [prepare_xyz(h, referred)[0] for h in halves]
            if method == "CIE 2000":
                half_maps = tuple(lab_delta_E_CIE2000_fast(h, test_prep)[2].delta_E for h in h_prep)
                halves_map = lab_delta_E_CIE2000_fast(h_prep[0], h_prep[1])[2].delta_E
            else:
                Lab_h = [XYZ_to_Lab_shared(h) for h in h_prep]
                half_maps = tuple(delta_E_map(Lh, Lab_test, method) for Lh in Lab_h)
                halves_map = delta_E_map(Lab_h[0], Lab_h[1], method)
    return _Seam(ref_prep, test_prep, ref_gamut, test_gamut, Lab_ref32, Lab_test32, split, dE,
                 half_maps, halves_map)


def _masked_maps(seam: _Seam, valid: np.ndarray) -> dict[str, np.ndarray]:
    """The four ΔE maps (H, W) float32, NaN exactly where a pixel is non-finite in either image."""
    maps = {"delta_e": seam.delta_e, "dL": seam.split.dL, "dC": seam.split.dC, "dH": seam.split.dH}
    invalid = ~valid
    for k, v in maps.items():
        m = np.asarray(v, dtype=np.float32)
        m[invalid] = np.nan                                   # undefined there, and visibly so
        maps[k] = m
    return maps


def _flip(seam: _Seam, ppd: float, referred: str, notes: list[str]) -> tuple[np.ndarray, float]:
    """LDR-FLIP of the display-clipped images, a second opinion: (H, W) map and its mean."""
    ref_rgb = np.clip(xyz_to_linear_srgb(seam.ref_prep), 0.0, 1.0)
    test_rgb = np.clip(xyz_to_linear_srgb(seam.test_prep), 0.0, 1.0)
    if referred == "scene":
        notes.append("FLIP is LDR: computed on the display-clipped images")
    return flip_ldr(ref_rgb, test_rgb, ppd=ppd)


def _banding(seam: _Seam, test_xyz, valid, enc, referred, banding_parameters, banding_seed,
             banding_gradient_xyz) -> BandingResult:
    """Banding of the test's quantized encoding over a converged image's smooth gradients."""
    band_params = banding_parameters or BandingParameters()
    if banding_gradient_xyz is not None:
        grad = np.asarray(banding_gradient_xyz, dtype=np.float64)
        _check_image("banding_gradient_xyz", grad, test_xyz.shape)
        with np.errstate(invalid="ignore", over="ignore"):
            Lab_grad = XYZ_to_Lab_shared(prepare_xyz(grad, referred)[0]).astype(np.float32)
        grad_valid = valid & _finite_pixels(grad)
    elif enc is not None:
        Lab_grad, grad_valid = seam.Lab_test32, valid    # the test before quantization
    else:
        Lab_grad, grad_valid = seam.Lab_ref32, valid
    if enc is None:
        return banding_from_lab(Lab_grad, seam.test_prep, test_xyz, codes=False,
                                parameters=band_params, valid=grad_valid)
    invalid = ~valid
    with np.errstate(invalid="ignore"):
        test_rgb = np.clip(xyz_to_linear_srgb(test_xyz.astype(np.float64)), 0.0, 1.0)
    # Non-finite pixels are quantized as black and then given a code no encoding produces
    # (65535 > 2^bits - 1 for bits <= 15): they break every run, and the smooth mask
    # already excludes them, so they never count as plateau or edge.
    test_rgb[invalid] = 0.0
    rng = np.random.default_rng(banding_seed) if enc.dither else None
    codes, decoded = enc.quantize(test_rgb, rng)
    codes[invalid] = np.iinfo(np.uint16).max
    return banding_from_lab(Lab_grad, linear_srgb_to_xyz(decoded), codes, codes=True,
                            parameters=band_params, valid=grad_valid)


def _pool_masks(maps, masks, method, floor_map, floor_scalar, seam: _Seam, halves) -> dict[str, dict]:
    """Pooled statistics of the ΔE map over every mask, each with the noise floor beside it."""
    # 1 and 2 ΔE: one and two JNDs of ΔE00 (and about so of ΔE94); ΔE*ab's JND is 2.3.
    fractions = THRESHOLDS + ((JND_CIE1976,) if method == "CIE 1976" else ())
    stats = {}
    for name, mask in masks.items():
        s = pool(maps["delta_e"], mask, floor_map=floor_map, floor_scalar=floor_scalar, thresholds=fractions,
                 half_values=seam.half_maps if halves is not None else None,
                 halves_map=seam.halves_map if halves is not None else None).as_dict()
        n = s["n"]
        for k in ("dL", "dC", "dH"):
            s[f"mean_abs_{k}"] = float(np.abs(maps[k][mask]).mean()) if n else None
        s["flip_mean"] = float(maps["flip"][mask].mean()) if ("flip" in maps and n) else None
        stats[name] = s
    return stats


def _parameters(method, referred, banding, banding_encoding, banding_parameters, banding_gradient_xyz,
                enc, flip, ppd, halves, floor_map, floor_scalar) -> dict[str, Any]:
    """Everything that chose how the figures were made (``Comparison.parameters``)."""
    return {"method": method, "referred": referred, "white_XYZ": [float(v) for v in D65_XYZ],
            "banding_encoding": banding_encoding if banding else None,
            "banding_gradient_source": (None if not banding else "given" if banding_gradient_xyz is not None
                                        else "test_float" if enc is not None else "reference"),
            "banding": (banding_parameters or BandingParameters()).as_dict() if banding else None,
            "flip_ppd": float(ppd) if flip else None,
            "noise_floor": ("halves" if halves is not None else "map" if floor_map is not None
                            else "scalar" if floor_scalar is not None else None),
            "noise_floor_rule": "floor of a statistic = that statistic of (half-vs-half ΔE) / 2",
            "interval_rule": ("95 % pixel-sampling interval of the statistic, extrapolated to a "
                              "noise-free reference from the test's ΔE against each half (SIMEX) "
                              "and widened by the spread between the halves"),
            "resolved_rule": "interval of the statistic wholly above the interval of its noise floor"}
