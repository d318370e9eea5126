"""compare.core.imageio: lossless float32 EXR round trip, metadata, corrupt-file detection, PNG."""

from __future__ import annotations

import zlib

import numpy as np
import pytest

from compare.core.errors import CacheError, InputError
from compare.core.imageio import exr_rgb, png_bytes, read_exr, write_exr, write_png


def test_exr_round_trip_is_bit_exact_float32(tmp_path, rng):
    # float32 values that a float16 file would round: a lossless float32 file returns them exactly.
    image = (rng.standard_normal((6, 9, 3)) * 1e3).astype(np.float32)
    write_exr(tmp_path / "a.exr", image, {"scene": "s", "settings": '{"x": 1}'})
    channels, meta = read_exr(tmp_path / "a.exr")
    assert all(c.dtype == np.float32 for c in channels.values())
    np.testing.assert_array_equal(exr_rgb(channels), image)
    assert meta["scene"] == "s" and meta["settings"] == '{"x": 1}'


def test_exr_truncated_file_is_detected(tmp_path, rng):
    write_exr(tmp_path / "a.exr", rng.random((16, 16, 3)).astype(np.float32))
    data = (tmp_path / "a.exr").read_bytes()
    (tmp_path / "t.exr").write_bytes(data[: len(data) // 2])
    with pytest.raises(CacheError):
        read_exr(tmp_path / "t.exr")
    with pytest.raises(CacheError):
        read_exr(tmp_path / "missing.exr")


def test_exr_rejects_bad_shapes(tmp_path):
    with pytest.raises(InputError):
        write_exr(tmp_path / "a.exr", np.zeros((4, 4, 2), np.float32))
    assert not any(tmp_path.iterdir())  # nothing half-written left behind


def test_png_is_decodable_and_exact(tmp_path, rng):
    rgb8 = rng.integers(0, 256, (5, 7, 3), dtype=np.uint8)
    write_png(tmp_path / "p.png", rgb8)
    data = (tmp_path / "p.png").read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    import matplotlib.image as mpimg  # an independent decoder
    decoded = np.rint(mpimg.imread(tmp_path / "p.png")[..., :3] * 255).astype(np.uint8)
    np.testing.assert_array_equal(decoded, rgb8)
    assert zlib.crc32(png_bytes(rgb8)) == zlib.crc32(data)


def test_atomic_writes_get_the_ordinary_file_mode(tmp_path):
    import os

    from compare.core.imageio import atomic_write_text
    umask = os.umask(0o022)
    try:
        atomic_write_text(tmp_path / "index.html", "<p>x</p>")
    finally:
        os.umask(umask)
    assert (tmp_path / "index.html").stat().st_mode & 0o777 == 0o644   # readable by a web server
