"""``compare diff``: image files read by their tags, statistics that agree with colour-science,
one-line refusals that write nothing, and a renderer's image against a scene's reference."""

from __future__ import annotations

import json
import struct
import zlib
from pathlib import Path

import colour
import numpy as np
import pytest

from compare.cli import main
from compare.core.errors import InputError
from compare.core.image_files import read_image
from compare.core.imageio import write_exr

CORNELL = Path(__file__).resolve().parent / "data" / "cornell" / "CornellBox-Original.obj"


def _pair(tmp_path: Path) -> tuple[Path, Path, np.ndarray, np.ndarray]:
    from PIL import Image
    rng = np.random.default_rng(7)
    x = np.linspace(0, 1, 64)[None, :, None] * np.ones((40, 1, 3))
    a = (x * np.array([200, 120, 60]) + 20).astype(np.uint8)
    b = np.clip(a.astype(int) + rng.integers(-9, 10, a.shape), 0, 255).astype(np.uint8)
    Image.fromarray(a).save(tmp_path / "a.png")
    Image.fromarray(b).save(tmp_path / "b.png")
    return tmp_path / "a.png", tmp_path / "b.png", a, b


def _png(path: Path, rows: np.ndarray, *, bits: int, chunks: tuple = ()) -> None:
    """A minimal RGB PNG (filter 0) with extra chunks before IDAT, written by hand."""
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)
    dtype = ">u2" if bits == 16 else "u1"
    raw = b"".join(b"\x00" + r.astype(dtype).tobytes() for r in rows)
    h, w = rows.shape[:2]
    body = chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, bits, 2, 0, 0, 0)) + b"".join(chunk(k, d) for k, d in chunks)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + body + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


def test_delta_e00_mean_agrees_with_colour_science(tmp_path: Path, capsys):
    ref, test, a, b = _pair(tmp_path)
    out = tmp_path / "out"
    assert main(["diff", str(ref), str(test), "--out", str(out), "--no-cambi"]) == 0
    line = capsys.readouterr().out.strip().splitlines()
    assert len(line) == 1 and "ΔE00 mean" in line[0]
    got = json.loads((out / "diff.json").read_text())["summary"]["mean"]
    # independent: colour-science's sRGB decoding, XYZ and Lab under D65, and its CIEDE2000
    d65 = colour.CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"]["D65"]
    lab = [colour.XYZ_to_Lab(colour.sRGB_to_XYZ(im / 255.0), d65) for im in (a, b)]
    expected = float(colour.delta_E(lab[0], lab[1], method="CIE 2000").mean())
    assert got == pytest.approx(expected, rel=0.02)         # the acceptance bound; measured far tighter
    assert got == pytest.approx(expected, rel=1e-3)         # float32 pipeline vs colour's float64
    for name in ("index.html", "maps.exr", "delta_e.png", "reference.png", "test.png"):
        assert (out / name).is_file()
    assert 'data-images="reference,test,delta_e' in (out / "index.html").read_text()


@pytest.mark.browser
def test_the_diff_page_has_the_report_s_viewer_with_its_delta_e(tmp_path: Path, capsys, parts):
    """The one-pair page flips the pair on click and reads out the ΔE00 of ``diff.json``'s map."""
    from _playwright import chromium_page

    from compare.core.imageio import read_exr
    ref, test, _, _ = _pair(tmp_path)
    out = tmp_path / "out"
    assert main(["diff", str(ref), str(test), "--out", str(out), "--no-cambi"]) == 0
    capsys.readouterr()
    delta_e = read_exr(out / "maps.exr")[0]["delta_e"]
    with chromium_page(parts) as (page, errors):
        page.goto((out / "index.html").as_uri())
        page.wait_for_selector(".viewer[data-ready='1']", timeout=20000)
        canvas = page.locator("canvas.vw-img")
        shown = page.locator(".viewer").get_attribute("data-showing")
        canvas.click()
        assert page.locator(".viewer").get_attribute("data-showing") != shown          # flipped
        canvas.hover(position={"x": 1, "y": 1})
        got = float(page.locator(".vw-readout").get_attribute("data-de"))
        # the readout shows the caller's map in float16: within its rounding of the map's values
        assert np.isclose(delta_e, got, rtol=1e-3, atol=1e-3).any()
        assert errors == [], errors


@pytest.mark.parametrize("case", ["size", "unreadable", "nonfinite", "missing"])
def test_bad_input_is_one_line_exit_2_and_nothing_written(tmp_path: Path, capsys, case):
    ref, test, a, _ = _pair(tmp_path)
    if case == "size":
        from PIL import Image
        Image.fromarray(a[:20]).save(test)
        needle = "size mismatch"
    elif case == "unreadable":
        test.write_bytes(b"\x89PNG\r\n\x1a\n not really")
        needle = "unreadable image"
    elif case == "nonfinite":
        img = np.full((40, 64, 3), 0.5, np.float32)
        img[3, 4, 1] = np.nan
        img[5, 6, 0] = np.inf
        test = tmp_path / "b.exr"
        write_exr(test, img)
        needle = "2 pixels with non-finite"
    else:
        test = tmp_path / "nothing.png"
        needle = "cannot read"
    out = tmp_path / "out"
    assert main(["diff", str(ref), str(test), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and needle in err
    assert not out.exists()


def test_exr_layouts_and_chromaticities_give_the_same_xyz(tmp_path: Path):
    import OpenEXR
    rng = np.random.default_rng(3)
    rgb2020 = rng.random((8, 9, 3)).astype(np.float32)
    cs = colour.RGB_COLOURSPACES["ITU-R BT.2020"]
    xyz = colour.RGB_to_XYZ(rgb2020, cs, illuminant=cs.whitepoint).astype(np.float32)
    write_exr(tmp_path / "xyz.exr", {"X": xyz[..., 0], "Y": xyz[..., 1], "Z": xyz[..., 2]})
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage,
              "chromaticities": (*cs.primaries.ravel(), *cs.whitepoint)}
    with OpenEXR.File(header, {c: rgb2020[..., i].copy() for i, c in enumerate("RGB")}) as f:
        f.write(str(tmp_path / "rgb2020.exr"))
    a, b = read_image(tmp_path / "xyz.exr"), read_image(tmp_path / "rgb2020.exr")
    # the BT.2020 primaries' matrix (SMPTE RP 177) against colour-science's; float32 storage
    np.testing.assert_allclose(b.xyz, a.xyz, rtol=2e-5, atol=1e-6)
    assert "chromaticities" in b.notes[0] and a.bits is None


def test_png_gamma_and_16_bit_samples_are_honoured(tmp_path: Path):
    rows = np.array([[[0, 32768, 65535], [1000, 2000, 3000]]], dtype=np.uint16)
    _png(tmp_path / "g1.png", rows, bits=16, chunks=((b"gAMA", struct.pack(">I", 100000)),))
    img = read_image(tmp_path / "g1.png")
    assert img.bits == 16 and img.encoding == "gamma 1"
    from compare.core.colour import linear_srgb_to_xyz  # the seam's one matrix: the decoding is tested
    lin = rows.astype(np.float64) / 65535                    # gAMA 1.0: the samples are linear
    np.testing.assert_allclose(img.xyz, linear_srgb_to_xyz(lin), rtol=1e-5, atol=1e-7)   # float32 output
    _png(tmp_path / "s16.png", rows, bits=16)
    untagged = read_image(tmp_path / "s16.png")
    # all 16 bits kept: 1000/65535 and 2000/65535 differ by far more than an 8-bit code would allow
    expected = linear_srgb_to_xyz(colour.cctf_decoding(rows / 65535.0, function="sRGB"))
    np.testing.assert_allclose(untagged.xyz, expected, rtol=1e-5, atol=1e-7)


def test_pfm_is_read_bottom_row_first(tmp_path: Path):
    img = np.arange(2 * 3 * 3, dtype="<f4").reshape(2, 3, 3) / 17
    (tmp_path / "x.pfm").write_bytes(b"PF\n3 2\n-1.0\n" + img[::-1].tobytes())
    from compare.core.colour import linear_srgb_to_xyz
    np.testing.assert_allclose(read_image(tmp_path / "x.pfm").xyz, linear_srgb_to_xyz(img), rtol=1e-6)


def test_an_icc_profile_that_is_not_srgb_is_converted_or_refused(tmp_path: Path):
    from PIL import Image, ImageCms
    lab_profile = ImageCms.ImageCmsProfile(ImageCms.createProfile("LAB"))
    im = Image.fromarray(np.full((4, 4, 3), 128, np.uint8))
    im.save(tmp_path / "lab.png", icc_profile=lab_profile.tobytes())
    try:
        img = read_image(tmp_path / "lab.png")
    except InputError as exc:
        assert "ICC" in str(exc) and "refused" in str(exc)
    else:
        assert any("ICC" in n for n in img.notes)


def test_exposure_and_white_scale_the_linear_values(tmp_path: Path):
    img = np.full((4, 5, 3), 0.25, np.float32)
    write_exr(tmp_path / "x.exr", img)
    base = read_image(tmp_path / "x.exr").xyz
    np.testing.assert_allclose(read_image(tmp_path / "x.exr", exposure=1, white=0.5).xyz, base * 4, rtol=1e-6)


@pytest.mark.reference
def test_a_renderer_image_against_the_scene_reference(tmp_path: Path, capsys):
    """The heuristic's own image of the Cornell box, compared with the reference rendered at its size."""
    from dataclasses import replace

    import compare
    from compare.report.figures import image_png
    from compare.testing import assert_image_within_reference
    scene = compare.load_scene(CORNELL)
    scene = replace(scene, image=replace(scene.image, width=40, height=30))
    (tmp_path / "h.png").write_bytes(image_png(compare.render_heuristic(scene).xyz))
    out = tmp_path / "out"
    assert main(["diff", str(CORNELL), str(tmp_path / "h.png"), "--spp", "32", "--out", str(out), "--no-cambi"]) == 0
    record = json.loads((out / "diff.json").read_text())
    stats = record["comparison"]["stats"]["all"]
    assert stats["noise_floor"]["mean"] > 0 and stats["ci95"]["mean"][0] <= stats["corrected"]["mean"]
    assert "noise floor" in capsys.readouterr().out
    summary = assert_image_within_reference(CORNELL, tmp_path / "h.png", mean=100, spp=32)
    assert summary["mean"] == pytest.approx(record["summary"]["mean"])          # same cached reference
    with pytest.raises(pytest.fail.Exception, match="mean"):
        assert_image_within_reference(CORNELL, tmp_path / "h.png", mean=0.01, spp=32)


def test_png_chrm_primaries_and_white_are_honoured(tmp_path: Path):
    """cHRM with Rec. 709 primaries and an Illuminant A white: the RGB are in that colour space,
    adapted to D65 by Bradford — colour-science's RGB_to_XYZ of the same colourspace says the same."""
    xy_a = colour.CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"]["A"]
    prim = (0.64, 0.33, 0.30, 0.60, 0.15, 0.06)
    chrm = struct.pack(">8I", *(round(v * 100000) for v in (*xy_a, *prim)))
    rows = np.array([[[200, 40, 90], [10, 250, 128]]], dtype=np.uint8)
    _png(tmp_path / "a.png", rows, bits=8, chunks=((b"gAMA", struct.pack(">I", 100000)), (b"cHRM", chrm)))
    img = read_image(tmp_path / "a.png")
    cs = colour.RGB_Colourspace("A-white 709", np.reshape(prim, (3, 2)), np.round(xy_a, 5))
    d65 = colour.CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"]["D65"]
    expected = colour.RGB_to_XYZ(rows / 255.0, cs, illuminant=d65, chromatic_adaptation_transform="Bradford")
    # cHRM stores xy to 1e-5; float32 output
    np.testing.assert_allclose(img.xyz, expected, rtol=2e-4, atol=2e-5)
    assert any("cHRM" in n for n in img.notes)


def test_radiance_hdr_and_an_srgb_icc_profile(tmp_path: Path):
    import cv2
    from PIL import Image, ImageCms

    from compare.core.colour import linear_srgb_to_xyz
    rgb = np.random.default_rng(5).random((6, 7, 3)).astype(np.float32) * 4
    cv2.imwrite(str(tmp_path / "x.hdr"), rgb[..., ::-1])
    # RGBE keeps 8 bits of mantissa per channel: 1/256 of the largest channel of the pixel
    err = np.abs(read_image(tmp_path / "x.hdr").xyz - linear_srgb_to_xyz(rgb))
    assert (err <= 3 * linear_srgb_to_xyz(rgb).max(axis=-1, keepdims=True) / 256).all()
    srgb = ImageCms.ImageCmsProfile(ImageCms.createProfile("sRGB")).tobytes()
    Image.fromarray((rgb * 60).astype(np.uint8)).save(tmp_path / "x.jpg", icc_profile=srgb)
    assert any("ICC profile" in n and "sRGB" in n for n in read_image(tmp_path / "x.jpg").notes)
