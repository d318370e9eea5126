"""Framebuffer encodings and the encoding study: "more bits or another gamma?".

An encoding turns a float linear-sRGB image into integer codes and back. The study quantizes
one float image with each encoding and reports, against the float image, its banding
(:mod:`compare.metrics.banding`) and its per-pixel ΔE00 (pooled).

========================  =====================================================================
``srgb8``                 8-bit codes of the sRGB curve (IEC 61966-2-1): what a monitor gets
``linear8``               8-bit codes of the linear values (no transfer curve)
``srgb10``                10-bit codes of the sRGB curve
``srgb8_dither``          8-bit sRGB with TPDF dither of ±1 code before rounding
``lstar8``                8-bit codes of CIE L*/100 (CIE 15:2004 eq. 8.1): a tone curve uniform in
                          lightness, the "other gamma" the study sets against more bits
``srgb6``, ``srgb5``      6- and 5-bit codes of the sRGB curve (coarse posterisation; the ramp set)
``linear8_dither``        8-bit linear codes with the same TPDF dither (the ramp set)
========================  =====================================================================

:data:`STUDY_ENCODINGS` are the ones the encoding study runs by default.

Rounding is round-half-even of ``v · (2^bits − 1)`` (numpy ``rint``; the OpenGL 2.1
specification, §2.14.9, converts each colour component to fixed point by rounding to nearest). Values are clipped to [0, 1] first: the study is display-referred.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from compare.core.colour import linear_srgb_to_xyz, srgb_decode, srgb_encode

CURVES = ("srgb", "linear", "lstar")


def lstar_encode(linear: np.ndarray) -> np.ndarray:
    """CIE 1976 lightness L*/100 of a luminance in [0, 1] (CIE 15:2004 eq. 8.1, with the exact
    CIE constants 216/24389 and 24389/27 for the linear toe). Same shape, float64."""
    y = np.asarray(linear, dtype=np.float64)
    return np.where(y > 216 / 24389, 1.16 * np.cbrt(y) - 0.16, y * (24389 / 27) / 100)


def lstar_decode(encoded: np.ndarray) -> np.ndarray:
    """Inverse of :func:`lstar_encode`: L*/100 in [0, 1] -> luminance."""
    v = np.asarray(encoded, dtype=np.float64)
    return np.where(v > 0.08, ((v + 0.16) / 1.16) ** 3, v * 100 / (24389 / 27))
from compare.core.errors import InputError
from compare.metrics.banding import BandingParameters, BandingResult, banding_from_lab
from compare.metrics.delta_e import delta_E_CIE2000
from compare.metrics.lab import XYZ_to_Lab_shared
from compare.metrics.pooling import PooledStats, pool


@dataclass(frozen=True)
class Encoding:
    """A framebuffer encoding: ``bits`` per channel, a transfer ``curve`` and optional dither."""

    name: str
    bits: int
    curve: str                 # one of CURVES
    dither: bool = False

    def __post_init__(self):
        if self.curve not in CURVES:
            raise InputError(f"encoding {self.name!r}: curve must be one of {list(CURVES)}, got {self.curve!r}")
        if not (isinstance(self.bits, int) and 1 <= self.bits <= 16):
            raise InputError(f"encoding {self.name!r}: bits must be an integer in [1, 16], got {self.bits!r}")

    def quantize(self, linear_rgb: np.ndarray, rng: np.random.Generator | None = None
                 ) -> tuple[np.ndarray, np.ndarray]:
        """Quantize linear sRGB.

        Parameters
        ----------
        linear_rgb
            (..., 3) float linear sRGB; clipped to [0, 1].
        rng
            Generator for the dither (required when ``dither``; the seed is the caller's).

        Returns
        -------
        codes : numpy.ndarray
            (..., 3) uint16 codes in [0, 2^bits − 1].
        decoded : numpy.ndarray
            (..., 3) float64 linear sRGB the codes stand for.
        """
        top = float(2 ** self.bits - 1)
        v = np.clip(np.asarray(linear_rgb, dtype=np.float64), 0.0, 1.0)
        if not np.isfinite(v).all():
            raise InputError(f"encoding {self.name!r}: {int(np.count_nonzero(~np.isfinite(v)))} "
                             "non-finite values cannot be quantized")
        if self.curve == "srgb":
            v = srgb_encode(v)
        elif self.curve == "lstar":
            v = lstar_encode(v)
        scaled = v * top
        if self.dither:
            if rng is None:
                raise InputError(f"encoding {self.name!r} dithers: pass rng=np.random.default_rng(seed)")
            # TPDF: the sum of two uniform ±1/2-code variates, triangular on ±1 code. It makes
            # the mean of the quantization error independent of the signal (Lipshitz & Vanderkooy
            # 1992), which is what breaks plateaus into noise.
            scaled = scaled + (rng.random(scaled.shape) - rng.random(scaled.shape))
        codes = np.clip(np.rint(scaled), 0, top).astype(np.uint16)
        return codes, self.decode_table()[codes]

    def decode_table(self) -> np.ndarray:
        """(2^bits,) float64 linear value of every code: decoding is a table look-up, the
        transfer curve is evaluated 2^bits times instead of once per pixel."""
        table = np.arange(2 ** self.bits, dtype=np.float64) / (2 ** self.bits - 1)
        if self.curve == "srgb":
            return srgb_decode(table)
        return lstar_decode(table) if self.curve == "lstar" else table


ENCODINGS = {
    "srgb8": Encoding("srgb8", 8, "srgb"),
    "linear8": Encoding("linear8", 8, "linear"),
    "srgb10": Encoding("srgb10", 10, "srgb"),
    "srgb8_dither": Encoding("srgb8_dither", 8, "srgb", dither=True),
    "lstar8": Encoding("lstar8", 8, "lstar"),
    "srgb6": Encoding("srgb6", 6, "srgb"),
    "srgb5": Encoding("srgb5", 5, "srgb"),
    "linear8_dither": Encoding("linear8_dither", 8, "linear", dither=True),
}
#: The encoding study's default set: the display's encoding, the two answers to the seed's
#: question (more bits: ``srgb10``; another curve: ``lstar8``), the linear-framebuffer mistake
#: and dither.
STUDY_ENCODINGS = ("srgb8", "linear8", "srgb10", "lstar8", "srgb8_dither")


def get_encoding(name: str) -> Encoding:
    """The :class:`Encoding` called ``name`` or :class:`InputError` listing :data:`ENCODINGS`."""
    if name not in ENCODINGS:
        raise InputError(f"encoding {name!r} is invalid, it must be one of {list(ENCODINGS)}")
    return ENCODINGS[name]


@dataclass(frozen=True)
class EncodingFigures:
    """One encoding's result in the study: its banding and its ΔE00 against the float image."""

    encoding: Encoding
    banding: BandingResult
    delta_e: PooledStats

    def as_dict(self) -> dict:
        e = self.encoding
        return {"bits": e.bits, "curve": e.curve, "dither": e.dither,
                "banding": self.banding.as_dict(), "delta_e": self.delta_e.as_dict()}


def encoding_study(linear_rgb: np.ndarray, encodings=STUDY_ENCODINGS, *, seed: int = 0,
                   parameters: BandingParameters | None = None) -> dict[str, EncodingFigures]:
    """Quantize a float image with each encoding; banding and ΔE00 against the float image.

    Parameters
    ----------
    linear_rgb
        (H, W, 3) float linear sRGB (white 1), finite, H, W ≥ 2; values outside [0, 1] are
        clipped (display-referred) for the reference as well as for the encodings.
    encodings
        Names from :data:`ENCODINGS`.
    seed
        Seed of the dither's generator (one generator per dithered encoding, same seed).
    parameters
        :class:`BandingParameters`.

    Returns
    -------
    dict
        encoding name -> :class:`EncodingFigures`, in the order given.

    Examples
    --------
    >>> ramp = np.repeat(np.linspace(0, 0.05, 256)[None, :, None], 16, 0).repeat(3, 2)
    >>> out = encoding_study(ramp, ["srgb8", "linear8"])
    >>> out["linear8"].banding.step_max > 2 * out["srgb8"].banding.step_max
    True
    """
    rgb = np.asarray(linear_rgb, dtype=np.float64)
    if rgb.ndim != 3 or rgb.shape[-1] != 3 or min(rgb.shape[:2]) < 2:
        raise InputError(f"linear_rgb must have shape (H, W, 3) with H, W >= 2, got {rgb.shape}")
    if not np.isfinite(rgb).all():
        raise InputError(f"linear_rgb has {int(np.count_nonzero(~np.isfinite(rgb)))} non-finite values; "
                         "the encoding study needs a finite float image")
    p = parameters or BandingParameters()
    ref = np.clip(rgb, 0.0, 1.0)
    Lab_ref = XYZ_to_Lab_shared(linear_srgb_to_xyz(ref))
    out = {}
    smooth = None
    for name in encodings:
        enc = get_encoding(name)
        codes, decoded = enc.quantize(ref, np.random.default_rng(seed) if enc.dither else None)
        xyz_test = linear_srgb_to_xyz(decoded)
        band = banding_from_lab(Lab_ref, xyz_test, codes, codes=True, parameters=p, smooth_mask=smooth)
        smooth = band.smooth_mask                  # one reference: compute its mask once
        dE = delta_E_CIE2000(Lab_ref, XYZ_to_Lab_shared(xyz_test))
        out[name] = EncodingFigures(enc, band, pool(dE, np.ones(dE.shape, dtype=bool)))
    return out
