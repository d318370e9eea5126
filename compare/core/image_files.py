"""Any user's image file as CIE XYZ (display white Y = 1), with how it was encoded.

Formats and how their colour is read (each rule recorded in :attr:`ImageFile.notes`):

-   **OpenEXR** (OpenEXR's own reader): scene-linear. Channels ``R,G,B`` in the primaries and
    white of the ``chromaticities`` attribute (Rec. 709 / D65 when absent, as the OpenEXR
    documentation "Technical Introduction" defines), or ``X,Y,Z`` (the comparator's older files),
    or ``Y`` alone (grey).
-   **PNG, JPEG, TIFF** (Pillow; 16-bit RGB samples through OpenCV, which keeps all 16 bits where
    Pillow reduces them to 8): integer samples are display-encoded sRGB (IEC 61966-2-1) unless
    tagged otherwise. An ICC profile whose description names sRGB is sRGB; any other ICC
    profile of an 8-bit image is converted to sRGB by LittleCMS (Pillow's ``ImageCms``) and
    16-bit ones are refused. A PNG ``gAMA`` without an ``sRGB`` chunk is honoured as the pure
    power law it states (PNG specification, 11.3.3.2), a ``cHRM`` chunk as the primaries; float
    TIFF samples are linear.
-   **PFM** (Portable Float Map, read here: a three-line header and raw float32 rows, bottom
    row first) and **Radiance HDR** (OpenCV): linear, Rec. 709 primaries (neither format
    records any).

``exposure`` (stops) scales the linear values by 2^exposure and ``white`` is the linear value
shown as display white (Y = 1 after the conversion). An alpha channel is not composited: it is
dropped, and said so. Every problem is an :class:`~compare.core.errors.InputError` naming the
file: unreadable, unsupported, or non-finite values (counted).
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from compare.core.colour import linear_srgb_to_xyz, srgb_decode
from compare.core.errors import InputError

#: Rec. 709 / sRGB primaries and D65 white, (xr, yr, xg, yg, xb, yb, xw, yw) (ITU-R BT.709-6, table 1).
REC709 = (0.64, 0.33, 0.30, 0.60, 0.15, 0.06, 0.3127, 0.3290)
SUFFIXES = (".exr", ".png", ".jpg", ".jpeg", ".tif", ".tiff", ".pfm", ".hdr")


@dataclass(frozen=True)
class ImageFile:
    """An image file read for comparison.

    Attributes
    ----------
    xyz : (H, W, 3) float32
        CIE 1931 XYZ, display white Y = 1 (after ``exposure`` and ``white``).
    bits : int or None
        Bits per sample of an integer (quantized) file; None for float files.
    encoding : str
        How the samples were encoded: ``"srgb"``, ``"gamma <g>"``, ``"linear"``, ``"icc <name>"``.
    notes : tuple of str
        Every rule applied (primaries, assumed encodings, dropped alpha, ICC conversion).
    """

    path: Path
    xyz: np.ndarray
    bits: int | None
    encoding: str
    notes: tuple[str, ...]

    @property
    def quantized(self) -> bool:
        return self.bits is not None


def _fail(path: Path, why: str) -> InputError:
    return InputError(f"{path}: {why}")


def rgb_to_xyz_matrix(chromaticities) -> np.ndarray:
    """(3, 3) matrix from linear RGB of the given primaries to XYZ, RGB = 1 -> the white with Y = 1,
    then adapted to D65 by the Bradford transform when the white differs (SMPTE RP 177-1993
    for the matrix; the Bradford cone matrix as colour-science gives it).

    Parameters
    ----------
    chromaticities : length-8
        xr, yr, xg, yg, xb, yb, xw, yw (CIE 1931 xy).
    """
    xr, yr, xg, yg, xb, yb, xw, yw = (float(c) for c in chromaticities)
    prim = np.array([[x / y, 1.0, (1 - x - y) / y] for x, y in ((xr, yr), (xg, yg), (xb, yb))]).T
    white = np.array([xw / yw, 1.0, (1 - xw - yw) / yw])
    m = prim * np.linalg.solve(prim, white)
    d65 = np.array([REC709[6] / REC709[7], 1.0, (1 - REC709[6] - REC709[7]) / REC709[7]])
    if np.allclose(white, d65, atol=1e-4):
        return m
    from colour.adaptation import matrix_chromatic_adaptation_VonKries
    return matrix_chromatic_adaptation_VonKries(white, d65, transform="Bradford") @ m


def _to_xyz(rgb: np.ndarray, chromaticities=REC709) -> np.ndarray:
    if tuple(round(c, 4) for c in chromaticities) == REC709:
        return linear_srgb_to_xyz(rgb)
    return (rgb @ rgb_to_xyz_matrix(chromaticities).T).astype(np.float32)


# ------------------------------------------------------------------------------------------- EXR

def _read_exr(path: Path) -> tuple[np.ndarray, list[str]]:
    import OpenEXR
    try:
        with OpenEXR.File(str(path), separate_channels=True) as f:
            header = dict(f.header())
            ch = {n: np.array(c.pixels, dtype=np.float32) for n, c in f.channels().items()}
    except Exception as exc:        # noqa: BLE001 - OpenEXR raises plain RuntimeError/OSError on damage
        raise _fail(path, f"unreadable OpenEXR file ({exc})") from None
    if all(c in ch for c in "RGB"):
        chrom = header.get("chromaticities")
        rgb = np.stack([ch[c] for c in "RGB"], -1)
        if chrom is None:
            return _to_xyz(rgb), ["EXR R,G,B without chromaticities: Rec. 709 primaries, D65 white"]
        return _to_xyz(rgb, chrom), [f"EXR R,G,B in its chromaticities {tuple(round(c, 4) for c in chrom)}"]
    if all(c in ch for c in "XYZ"):
        return np.stack([ch[c] for c in "XYZ"], -1), ["EXR X,Y,Z channels: CIE XYZ as stored"]
    if "Y" in ch:
        return (ch["Y"][..., None] * linear_srgb_to_xyz(np.ones(3, np.float32))).astype(np.float32), \
            ["EXR Y channel only: a grey image, D65 white"]
    raise _fail(path, f"OpenEXR channels {sorted(ch)}: expected R,G,B, X,Y,Z or Y")


# ------------------------------------------------------------------------------------ PFM, HDR

def _read_pfm(path: Path, data: bytes) -> np.ndarray:
    """(H, W, 3) float32 of a PFM file (``PF`` colour or ``Pf`` grey; the sign of the scale gives
    the byte order, negative = little-endian; rows are stored bottom first)."""
    parts = data.split(maxsplit=4)
    if len(parts) < 5 or parts[0] not in (b"PF", b"Pf"):
        raise _fail(path, "not a PFM file (no 'PF'/'Pf' header)")
    try:
        w, h, scale = int(parts[1]), int(parts[2]), float(parts[3])
    except ValueError:
        raise _fail(path, "PFM header: width, height and scale must be numbers") from None
    nc = 3 if parts[0] == b"PF" else 1
    offset = len(data) - len(parts[4]) if len(parts[4]) else len(data)
    need = w * h * nc * 4
    if w <= 0 or h <= 0 or scale == 0 or len(data) - offset < need:
        raise _fail(path, f"PFM {w}x{h}: truncated or bad header (needs {need} bytes of pixels)")
    arr = np.frombuffer(data, "<f4" if scale < 0 else ">f4", w * h * nc, offset).reshape(h, w, nc)
    arr = arr[::-1].astype(np.float32)
    return np.repeat(arr, 3, axis=2) if nc == 1 else arr


def _read_hdr(path: Path) -> np.ndarray:
    import cv2
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None or img.ndim != 3:
        raise _fail(path, "unreadable Radiance HDR file")
    return np.ascontiguousarray(img[..., ::-1], dtype=np.float32)


# ------------------------------------------------------------------------------ PNG/JPEG/TIFF

def _png_bit_depth(data: bytes) -> int | None:
    """The IHDR bit depth of a PNG (byte 24), or None for other formats."""
    return data[24] if data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 25 else None


def _sixteen_bit_rgb(path: Path) -> np.ndarray:
    import cv2
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None or img.dtype != np.uint16:
        raise _fail(path, "unreadable 16-bit image")
    if img.ndim == 2:
        return np.repeat(img[..., None], 3, 2)
    return np.ascontiguousarray(img[..., [2, 1, 0]])


def _icc(path: Path, im, bits: int, notes: list[str]):
    """``im`` in sRGB if its ICC profile is sRGB or convertible; else an InputError."""
    from PIL import ImageCms
    try:
        prof = ImageCms.ImageCmsProfile(io.BytesIO(im.info["icc_profile"]))
        name = ImageCms.getProfileDescription(prof).strip()
    except Exception as exc:        # noqa: BLE001 - LittleCMS raises its own types on a bad profile
        raise _fail(path, f"an ICC profile LittleCMS cannot read ({exc}); refused rather than ignored") from None
    if "srgb" in name.lower():
        notes.append(f"ICC profile {name!r}: sRGB")
        return im, f"icc {name}"
    if bits != 8 or im.mode not in ("RGB", "RGBA", "L"):
        raise _fail(path, f"ICC profile {name!r} on a {bits}-bit {im.mode} image: only 8-bit images are "
                          "converted to sRGB; refused rather than ignored")
    try:
        out = ImageCms.profileToProfile(im.convert("RGB"), prof, ImageCms.createProfile("sRGB"), outputMode="RGB")
    except ImageCms.PyCMSError as exc:
        raise _fail(path, f"ICC profile {name!r}: LittleCMS cannot convert it to sRGB ({exc}); refused "
                          "rather than ignored") from None
    notes.append(f"ICC profile {name!r}: converted to sRGB by LittleCMS (8-bit, perceptual intent)")
    return out, f"icc {name}"


def _decode(path: Path, codes: np.ndarray, bits: int, info: dict, notes: list[str]) -> tuple[np.ndarray, str]:
    """Linear RGB of integer samples: sRGB, or the gAMA power law / cHRM primaries they state."""
    v = codes.astype(np.float64) / (2**bits - 1)
    gamma = info.get("gamma")
    if gamma is not None and info.get("srgb") is None:
        if not 0.01 <= float(gamma) <= 100:
            raise _fail(path, f"gAMA {gamma}: expected a gamma in [0.01, 100]")
        notes.append(f"PNG gAMA {float(gamma):g} without an sRGB chunk: decoded as value^(1/{float(gamma):g})")
        return v ** (1.0 / float(gamma)), f"gamma {float(gamma):g}"
    if info.get("srgb") is not None:
        notes.append("PNG sRGB chunk: the sRGB curve")
    return srgb_decode(v), "srgb"


def _read_pillow(path: Path, data: bytes) -> tuple[np.ndarray, tuple, int | None, str, list[str]]:
    """(linear RGB, its chromaticities, bits, encoding, notes) of a PNG, JPEG or TIFF file."""
    from PIL import Image, UnidentifiedImageError
    notes: list[str] = []
    try:
        im = Image.open(io.BytesIO(data))
        im.load()
    except (UnidentifiedImageError, OSError, ValueError, SyntaxError) as exc:
        raise _fail(path, f"unreadable image ({exc})") from None
    if im.mode in ("F", "I;16F"):
        notes.append("float samples: linear, Rec. 709 primaries")
        a = np.asarray(im, dtype=np.float32)
        return np.repeat(a[..., None], 3, 2), REC709, None, "linear", notes
    bits = 16 if im.mode.startswith("I;16") or _png_bit_depth(data) == 16 or _tiff16(im) else 8
    if im.mode in ("CMYK", "YCbCr", "LAB", "HSV", "I", "1") and bits == 8 and im.mode != "1":
        raise _fail(path, f"{im.mode} images are not supported (expected RGB, RGBA, L or LA)")
    if "A" in im.mode or (im.mode == "P" and "transparency" in im.info):
        notes.append("alpha channel dropped (not composited)")
    encoding = "srgb"
    if im.info.get("icc_profile"):
        im, encoding = _icc(path, im, bits, notes)
    if bits == 16:
        codes = _sixteen_bit_rgb(path) if im.mode not in ("I;16", "I;16B", "I;16L") else \
            np.repeat(np.asarray(im, dtype=np.uint16)[..., None], 3, 2)
    else:
        codes = np.asarray(im.convert("RGB"), dtype=np.uint8)
    rgb, enc = _decode(path, codes, bits, im.info, notes)
    if encoding == "srgb":
        encoding = enc
        if enc == "srgb" and "gamma" not in im.info:
            notes.append(f"{bits}-bit samples without colour tags: sRGB")
    chrom = im.info.get("chromaticity")
    if chrom is not None and im.info.get("srgb") is None:
        notes.append(f"PNG cHRM {tuple(round(c, 4) for c in chrom)}: its primaries and white")
        return rgb.astype(np.float32), tuple(chrom[2:]) + tuple(chrom[:2]), bits, encoding, notes
    return rgb.astype(np.float32), REC709, bits, encoding, notes


def _tiff16(im) -> bool:
    tags = getattr(im, "tag_v2", None)
    return bool(tags) and 16 in tuple(tags.get(258, ()) or ())


# ---------------------------------------------------------------------------------- entry point

def _read_regular(p: Path, max_bytes: int) -> bytes:
    """The bytes of a regular file (never a FIFO or a device, which could block or never end)."""
    import stat
    try:
        st = p.stat()
    except OSError as exc:
        raise _fail(p, f"cannot read ({exc.strerror or exc})") from None
    if not stat.S_ISREG(st.st_mode):
        raise _fail(p, "not a regular file")
    if st.st_size > max_bytes:
        raise _fail(p, f"{st.st_size} bytes, expected at most {max_bytes}")
    try:
        return p.read_bytes()
    except OSError as exc:
        raise _fail(p, f"cannot read ({exc.strerror or exc})") from None


def read_image(path: str | Path, *, exposure: float = 0.0, white: float = 1.0, max_bytes: int = 1 << 31) -> ImageFile:
    """Read an image file as XYZ with display white Y = 1 (see the module notes).

    Parameters
    ----------
    path
        ``.exr``, ``.png``, ``.jpg``/``.jpeg``, ``.tif``/``.tiff``, ``.pfm`` or ``.hdr``.
    exposure
        Stops: the linear values are multiplied by 2^exposure.
    white
        The linear value shown as display white (> 0); values are divided by it.

    Raises
    ------
    InputError
        Missing, unreadable or unsupported file, an unsupported colour tag, non-finite values.
    """
    p = Path(path)
    if p.suffix.lower() not in SUFFIXES:
        raise _fail(p, f"unsupported image type {p.suffix!r} (expected {', '.join(SUFFIXES)})")
    if not (math.isfinite(exposure) and math.isfinite(white) and white > 0):
        raise InputError(f"exposure {exposure} / white {white}: expected finite numbers, white > 0")
    data = _read_regular(p, max_bytes)
    suffix = p.suffix.lower()
    bits, encoding = None, "linear"
    if suffix == ".exr":
        xyz, notes = _read_exr(p)
    elif suffix in (".pfm", ".hdr"):
        rgb = _read_pfm(p, data) if suffix == ".pfm" else _read_hdr(p)
        xyz, notes = _to_xyz(rgb), [f"{suffix[1:].upper()}: linear, Rec. 709 primaries (the format records none)"]
    else:
        rgb, chrom, bits, encoding, notes = _read_pillow(p, data)
        xyz = _to_xyz(rgb, chrom)
    bad = int((~np.isfinite(xyz)).any(axis=-1).sum())
    if bad:
        raise _fail(p, f"{bad} pixels with non-finite (NaN/Inf) values; expected finite values")
    scale = 2.0**exposure / white
    if scale != 1.0:
        notes.append(f"scaled by 2^{exposure:g} / {white:g} = {scale:g}")
    return ImageFile(p, (xyz * scale).astype(np.float32), bits, encoding, tuple(notes))
