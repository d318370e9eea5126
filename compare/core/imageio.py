"""Image and file I/O: float32 OpenEXR with metadata, sRGB PNG previews, atomic writes.

Every write goes to a temporary file in the target's directory and is moved into place with
:func:`os.replace`, so a reader sees either the old file or the complete new one, never a
half-written file (an interrupted run leaves at most a ``.tmp-*`` file that nothing trusts).
"""

from __future__ import annotations

import contextlib
import os
import tempfile
import zlib
from pathlib import Path

import numpy as np

from compare.core.colour import linear_srgb_to_xyz
from compare.core.errors import CacheError, InputError


def _umask() -> int:
    """The process umask, read without setting it (os.umask(x) would race other threads)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except OSError:
        pass
    return 0o022


@contextlib.contextmanager
def _atomic_path(path: Path):
    """Yield a temporary path beside ``path``; move it onto ``path`` only if the block succeeds."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".tmp-{path.name}-", dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        # mkstemp creates the file 0600; give it the mode an ordinary open() would (0666 & ~umask)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with _atomic_path(Path(path)) as tmp, open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Write UTF-8 ``text`` to ``path`` atomically."""
    atomic_write_bytes(path, text.encode("utf-8"))


def _as_channels(image) -> dict[str, np.ndarray]:
    if isinstance(image, dict):
        channels = {str(k): np.ascontiguousarray(v, dtype=np.float32) for k, v in image.items()}
    else:
        arr = np.asarray(image)
        if arr.ndim == 2:
            arr = arr[..., None]
        if arr.ndim != 3 or arr.shape[2] not in (1, 3, 4):
            raise InputError(f"write_exr: expected an HxW, HxWx3 or HxWx4 array, got shape {arr.shape}")
        names = {1: "Y", 3: "RGB", 4: "RGBA"}[arr.shape[2]]
        channels = {c: np.ascontiguousarray(arr[..., i], dtype=np.float32) for i, c in enumerate(names)}
    shapes = {v.shape for v in channels.values()}
    if len(shapes) != 1 or len(next(iter(shapes))) != 2:
        raise InputError(f"write_exr: channels must share one HxW shape, got {sorted(shapes)}")
    return channels


def write_exr(path: str | os.PathLike, image, metadata: dict[str, str] | None = None) -> None:
    """Write a float32 OpenEXR file atomically (ZIP compression, lossless).

    Parameters
    ----------
    path
        Target file.
    image
        (H, W), (H, W, 3) or (H, W, 4) array (channels Y / R,G,B / R,G,B,A), or a dict
        ``name -> (H, W)`` array. Stored as 32-bit float, row 0 at the top; never float16.
    metadata
        String attributes stored in the header (scene, settings as JSON, version, time...);
        the key ``chromaticities`` takes OpenEXR's standard attribute instead, 8 floats
        (e.g. :data:`SRGB_CHROMATICITIES`).
    """
    import OpenEXR

    channels = _as_channels(image)
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    for key, value in (metadata or {}).items():
        header[str(key)] = (tuple(float(x) for x in value) if key == "chromaticities" else str(value))
    with _atomic_path(Path(path)) as tmp, OpenEXR.File(header, channels) as f:
        try:
            f.write(str(tmp))
        except RuntimeError as exc:       # OpenEXR reports a failed write() as a plain RuntimeError
            raise os_error_from_text(str(exc), Path(path)) from exc


def os_error_from_text(text: str, path: Path) -> OSError:
    """An :class:`OSError` for a library's failed write whose message holds the system's words.

    OpenEXR turns ``EFBIG``/``ENOSPC``/``EACCES`` into a RuntimeError whose text ends with
    ``strerror``; the error number is recovered from that text (``EIO`` when none matches), so
    the CLI reports it as the environment fault it is (exit 3) with the file's path.
    """
    import errno as errno_

    for code in (errno_.EFBIG, errno_.ENOSPC, errno_.EDQUOT, errno_.EACCES, errno_.EPERM, errno_.EROFS,
                 errno_.ENOENT, errno_.EIO):
        if os.strerror(code) in text:
            return OSError(code, os.strerror(code), str(path))
    return OSError(errno_.EIO, f"{os.strerror(errno_.EIO)} ({text})", str(path))


def read_exr(path: str | os.PathLike) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """Read an OpenEXR file written by :func:`write_exr`.

    Returns
    -------
    channels, metadata
        ``name -> (H, W) float32`` and the string attributes of the header.

    Raises
    ------
    CacheError
        The file is missing, truncated or not a readable EXR.
    """
    import OpenEXR

    path = Path(path)
    try:
        with OpenEXR.File(str(path), separate_channels=True) as f:
            header = dict(f.header())
            channels = {name: np.array(ch.pixels, dtype=np.float32, copy=True)
                        for name, ch in f.channels().items()}
    except Exception as exc:  # OpenEXR raises plain RuntimeError/OSError on damage
        raise CacheError(f"{path}: unreadable OpenEXR file ({exc})") from exc
    if not channels:
        raise CacheError(f"{path}: OpenEXR file has no channels")
    metadata = {k: v for k, v in header.items() if isinstance(v, str)}
    return channels, metadata


def exr_rgb(channels: dict[str, np.ndarray], names: str = "RGB") -> np.ndarray:
    """Stack channels ``names`` (e.g. ``"RGB"`` or ``("X", "Y", "Z")``) into an (H, W, len) array."""
    try:
        return np.stack([channels[c] for c in names], axis=-1)
    except KeyError as exc:
        raise CacheError(f"EXR lacks channel {exc.args[0]!r}; has {sorted(channels)}") from exc


#: The ``chromaticities`` header attribute of an image stored as linear sRGB: the BT.709 / sRGB
#: primaries and the D65 white as CIE 1931 xy (IEC 61966-2-1; OpenEXR's standard attribute
#: ``chromaticities``: red, green, blue, white), so a viewer such as tev shows the right colours.
SRGB_CHROMATICITIES = (0.64, 0.33, 0.30, 0.60, 0.15, 0.06, 0.3127, 0.3290)


def image_xyz(channels: dict[str, np.ndarray]) -> np.ndarray:
    """The (H, W, 3) float32 CIE XYZ (white Y = 1) of an image EXR's channels.

    Reads both layouts the package has written: ``R, G, B`` in linear sRGB (with
    :data:`SRGB_CHROMATICITIES`; converted with :data:`compare.core.colour.SRGB_TO_XYZ`) and the
    older ``X, Y, Z``. :class:`CacheError` when the channels are neither.
    """
    if all(c in channels for c in "RGB"):
        rgb = np.stack([channels[c] for c in "RGB"], axis=-1).astype(np.float64)
        return linear_srgb_to_xyz(rgb).astype(np.float32)
    if all(c in channels for c in "XYZ"):
        return np.stack([channels[c] for c in "XYZ"], axis=-1).astype(np.float32)
    raise CacheError(f"image EXR has neither R, G, B nor X, Y, Z channels; has {sorted(channels)}")


def _png_chunk(kind: bytes, data: bytes) -> bytes:
    return (len(data).to_bytes(4, "big") + kind + data
            + zlib.crc32(kind + data).to_bytes(4, "big"))


def png_bytes(rgb8: np.ndarray) -> bytes:
    """Encode an (H, W, 3) uint8 image (sRGB-encoded, row 0 at the top) as PNG bytes."""
    arr = np.asarray(rgb8)
    if arr.dtype != np.uint8 or arr.ndim != 3 or arr.shape[2] != 3:
        raise InputError(f"png: expected an HxWx3 uint8 array, got {arr.dtype} {arr.shape}")
    h, w, _ = arr.shape
    raw = np.concatenate([np.zeros((h, 1), np.uint8), arr.reshape(h, w * 3)], axis=1).tobytes()
    ihdr = w.to_bytes(4, "big") + h.to_bytes(4, "big") + bytes([8, 2, 0, 0, 0])
    srgb = bytes([0])   # sRGB chunk, perceptual intent: the pixels are sRGB-encoded
    return (b"\x89PNG\r\n\x1a\n" + _png_chunk(b"IHDR", ihdr) + _png_chunk(b"sRGB", srgb)
            + _png_chunk(b"IDAT", zlib.compress(raw, 6)) + _png_chunk(b"IEND", b""))


def write_png(path: str | os.PathLike, rgb8: np.ndarray) -> None:
    """Write an (H, W, 3) uint8 sRGB image as PNG, atomically."""
    atomic_write_bytes(path, png_bytes(rgb8))
