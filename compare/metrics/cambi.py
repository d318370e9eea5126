"""CAMBI, Netflix's reference-free banding index, through the libvmaf of a bundled ffmpeg.

CAMBI (Tandon, Afonso, Sole, Krasula, "CAMBI: Contrast-aware Multiscale Banding Index",
PCS 2021; libvmaf ``feature/cambi.c``) looks for plateaus of one luma value next to plateaus a
few codes away, at five scales, and weighs each by whether the luminance step would be visible
on a BT.1886 display. 0 is no banding, about 5 "starts to become slightly annoying", about 24
is the worst seen in its authors' tests (libvmaf ``resource/doc/cambi.md``).

It runs on **luma only** (Y', BT.709 weights, 10-bit): a step in hue or chroma that leaves Y'
unchanged is invisible to it. :mod:`compare.metrics.banding` measures steps in ΔE00 and
ΔE_ITP, chroma included; CAMBI is its peer on the luminance side.

The ffmpeg binary comes from the ``imageio-ffmpeg`` wheel, built with ``--enable-libvmaf``.
When the binary or its ``libvmaf`` filter is missing, :func:`cambi` returns a result whose
``unavailable`` says why; it never raises for that.

The image handed to CAMBI is the displayed one: linear sRGB → sRGB curve → Y' = 0.2126 R' +
0.7152 G' + 0.0722 B' → 10-bit limited range (64 + 876 Y'), in a raw ``yuv420p10le`` frame with
neutral chroma. CAMBI's display model is BT.1886 (γ 2.4), ours the sRGB curve; the two differ
by a few per cent in the darks, well under CAMBI's 1.9 % visibility step after the flare term.
"""

from __future__ import annotations

import json
import math
import subprocess
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from compare.core.colour import srgb_encode
from compare.core.errors import InputError

#: libvmaf needs at least one side of this many pixels (smaller frames are refused by CAMBI).
MIN_SIDE = 216
#: Largest frame we hand over (8K UHD): the raw frame is then at most 100 MB on disk.
MAX_PIXELS = 7680 * 4320
#: CAMBI's ``max_log_contrast`` range and ``enc_bitdepth`` range (libvmaf ``cambi.c`` options).
MAX_LOG_CONTRAST_RANGE = (0, 5)
ENC_BITDEPTH_RANGE = (6, 16)
#: BT.709 luma weights on the non-linear R'G'B' (ITU-R BT.709-6 item 3.2).
_LUMA = np.array([0.2126, 0.7152, 0.0722])


@dataclass(frozen=True)
class CambiResult:
    """One CAMBI score.

    Attributes
    ----------
    score
        CAMBI of the frame (0 = no banding, ~5 slightly annoying, ~24 worst observed), or None
        when it could not be computed.
    unavailable
        Why there is no score (no ffmpeg, no libvmaf filter, time-out, ffmpeg error), else None.
    settings
        The CAMBI options used and how the frame was prepared (upscale factor, size).
    """

    score: float | None
    unavailable: str | None = None
    settings: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        return {"score": self.score, "unavailable": self.unavailable, "settings": dict(self.settings)}


def ffmpeg_exe() -> tuple[str | None, str | None]:
    """The bundled ffmpeg's path, or (None, why not)."""
    try:
        import imageio_ffmpeg
    except ImportError as exc:                                   # an optional extra on some installs
        return None, f"imageio-ffmpeg is not installed ({exc})"
    try:
        return imageio_ffmpeg.get_ffmpeg_exe(), None
    except RuntimeError as exc:                                  # raised when no binary is found
        return None, f"imageio-ffmpeg has no ffmpeg binary here ({exc})"


def libvmaf_missing(exe: str, timeout_s: float = 30.0) -> str | None:
    """None if ``exe`` has the ``libvmaf`` filter, else the reason (a sentence)."""
    try:
        out = subprocess.run([exe, "-hide_banner", "-filters"], capture_output=True, text=True,
                             timeout=timeout_s, check=False)
    except (OSError, subprocess.TimeoutExpired) as exc:
        return f"ffmpeg could not list its filters ({exc})"
    if not any(line.split()[1:2] == ["libvmaf"] for line in out.stdout.splitlines()):
        return "this ffmpeg was built without libvmaf (no 'libvmaf' filter), so CAMBI cannot run"
    return None


def display_luma10(linear_rgb: np.ndarray) -> np.ndarray:
    """10-bit limited-range luma of the displayed image.

    Parameters
    ----------
    linear_rgb
        (H, W, 3) linear sRGB, clipped to [0, 1] (display-referred).

    Returns
    -------
    numpy.ndarray
        (H, W) uint16 Y' codes in [64, 940]: 64 + 876 · (BT.709 weights · sRGB-encoded RGB),
        rounded half to even (ITU-R BT.709-6 items 3.2 and 6.10 for 10-bit quantisation).
    """
    rgb = np.asarray(linear_rgb, dtype=np.float64)
    if rgb.ndim != 3 or rgb.shape[-1] != 3:
        raise InputError(f"linear_rgb must have shape (H, W, 3), got {rgb.shape}")
    if not np.isfinite(rgb).all():
        raise InputError(f"linear_rgb has {int(np.count_nonzero(~np.isfinite(rgb)))} non-finite values; "
                         "CAMBI needs a finite image")
    y = srgb_encode(np.clip(rgb, 0.0, 1.0)) @ _LUMA
    return np.rint(64.0 + 876.0 * y).astype(np.uint16)


def _frame(luma: np.ndarray) -> tuple[np.ndarray, int]:
    """Upscale (nearest, integer factor) until one side reaches :data:`MIN_SIDE`, pad to even.

    Nearest-neighbour upscaling keeps every plateau and every step: it shows the picture larger,
    which is how a small render is looked at. Returns the frame and the factor."""
    h, w = luma.shape
    k = max(1, math.ceil(MIN_SIDE / max(h, w)))
    big = np.repeat(np.repeat(luma, k, axis=0), k, axis=1)
    H, W = big.shape
    return np.pad(big, ((0, H % 2), (0, W % 2)), mode="edge"), k


def cambi(linear_rgb: np.ndarray | None = None, *, luma10: np.ndarray | None = None,
          enc_bitdepth: int = 8, max_log_contrast: int = 2, timeout_s: float = 120.0) -> CambiResult:
    """CAMBI of a displayed image, computed by libvmaf in an ffmpeg subprocess.

    Parameters
    ----------
    linear_rgb
        (H, W, 3) linear sRGB of the displayed (already quantized) image, or None with
        ``luma10``.
    luma10
        (H, W) 10-bit limited-range Y' codes (:func:`display_luma10`), instead of ``linear_rgb``.
    enc_bitdepth
        Bit depth the image was encoded at (6-16; below 10 CAMBI first averages 2×2 to undo
        dither). Encodings below 6 bits are passed as 6, the smallest CAMBI accepts.
    max_log_contrast
        CAMBI's largest contrast, 2^m 10-bit codes (0-5; libvmaf's default 2 is one 8-bit code,
        which treats coarser steps as edges: 5 also sees 6-bit and linear-8-bit posterisation).
    timeout_s
        Wall-clock limit of the subprocess.

    Returns
    -------
    CambiResult
        ``score`` None and ``unavailable`` set when ffmpeg, its libvmaf or the run failed.

    Raises
    ------
    InputError
        Bad shape, non-finite pixels, a frame above :data:`MAX_PIXELS`, options out of range.
    """
    if (linear_rgb is None) == (luma10 is None):
        raise InputError("pass exactly one of linear_rgb and luma10")
    if not (isinstance(max_log_contrast, int)
            and MAX_LOG_CONTRAST_RANGE[0] <= max_log_contrast <= MAX_LOG_CONTRAST_RANGE[1]):
        raise InputError(f"max_log_contrast must be an integer in {list(MAX_LOG_CONTRAST_RANGE)}, "
                         f"got {max_log_contrast!r}")
    if not (isinstance(enc_bitdepth, int) and 1 <= enc_bitdepth <= ENC_BITDEPTH_RANGE[1]):
        raise InputError(f"enc_bitdepth must be an integer in [1, 16], got {enc_bitdepth!r}")
    if not (timeout_s > 0):
        raise InputError(f"timeout_s must be > 0, got {timeout_s!r}")
    y = np.asarray(luma10) if luma10 is not None else display_luma10(linear_rgb)
    if y.ndim != 2 or min(y.shape) < 1:
        raise InputError(f"luma10 must have shape (H, W), got {y.shape}")
    if y.dtype.kind not in "iu" or y.min() < 0 or y.max() > 1023:
        raise InputError("luma10 must hold integer 10-bit codes in [0, 1023]")
    frame, k = _frame(y.astype(np.uint16))
    H, W = frame.shape
    if H * W > MAX_PIXELS:
        raise InputError(f"image of {W}x{H} px (after upscaling x{k}) is above CAMBI's limit here, "
                         f"{MAX_PIXELS} px")
    bd = max(ENC_BITDEPTH_RANGE[0], enc_bitdepth)
    settings = {"enc_bitdepth": bd, "max_log_contrast": max_log_contrast, "upscale": k,
                "frame_px": [W, H], "display_model": "BT.1886 (CAMBI's)"}
    exe, why = ffmpeg_exe()
    if exe is None:
        return CambiResult(None, why, settings)
    why = libvmaf_missing(exe)
    if why is not None:
        return CambiResult(None, why, settings)
    with tempfile.TemporaryDirectory(prefix="cambi-") as tmp:
        raw, log = Path(tmp) / "frame.yuv", Path(tmp) / "cambi.json"
        chroma = np.full((H // 2, W // 2), 512, dtype="<u2")        # neutral: CAMBI reads luma only
        with open(raw, "wb") as f:
            f.write(frame.astype("<u2").tobytes())
            f.write(chroma.tobytes())
            f.write(chroma.tobytes())
        # The filter graph is parsed by ffmpeg twice: the ':' between CAMBI's own options must
        # reach it as '\\:' (escaped once for the option list, once for the feature string).
        feature = f"name=cambi\\\\:enc_bitdepth={bd}\\\\:max_log_contrast={max_log_contrast}"
        graph = f"[0:v]split[a][b];[a][b]libvmaf=feature={feature}:log_fmt=json:log_path={log.as_posix()}"
        cmd = [exe, "-hide_banner", "-nostdin", "-loglevel", "error", "-f", "rawvideo",
               "-pix_fmt", "yuv420p10le", "-s", f"{W}x{H}", "-i", str(raw), "-lavfi", graph, "-f", "null", "-"]
        try:
            run = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s, check=False)
        except subprocess.TimeoutExpired:
            return CambiResult(None, f"ffmpeg/libvmaf took longer than {timeout_s:g} s", settings)
        except OSError as exc:
            return CambiResult(None, f"ffmpeg could not be started ({exc})", settings)
        if run.returncode != 0 or not log.exists():
            tail = (run.stderr or "").strip().splitlines()[-1:] or ["no message"]
            return CambiResult(None, f"ffmpeg/libvmaf failed (exit {run.returncode}: {tail[0]})", settings)
        metrics = json.loads(log.read_text())["frames"][0]["metrics"]
    names = [n for n in metrics if n.startswith("cambi")]
    if len(names) != 1:
        return CambiResult(None, f"libvmaf's log has no single CAMBI score (keys {sorted(metrics)})", settings)
    return CambiResult(float(metrics[names[0]]), None, settings)
