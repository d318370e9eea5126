"""The page's image viewer (compare.report.viewer): its data, and its behaviour in Chromium.

The browser computes ΔE00 itself; the independent implementation it is checked against is the
package's own (compare.metrics.delta_e, itself checked against Sharma's published table), on the
very float16 pixels the page embeds.
"""

from __future__ import annotations

import base64
import zlib

import numpy as np
import pytest

from compare.core.colour import linear_srgb_to_xyz
from compare.core.errors import InputError
from compare.report.viewer import ViewerImage, viewer_context, viewer_page

H, W = 24, 32


def _images(rng):
    ref = rng.random((H, W, 3))
    # errors from small to large, some out of gamut (< 0, > 1): every ΔE scale has something to show
    test = ref + rng.normal(0.0, 0.08, ref.shape)
    test[:4, :4] = [1.4, -0.1, 0.3]
    return [ViewerImage("test", test), ViewerImage("reference", ref, "reference"),
            ViewerImage("ladder: model", ref * 0.8, "ladder")]


def _as_shipped(a: np.ndarray) -> np.ndarray:
    """What the page embeds: float16, back to float64."""
    return np.asarray(a, dtype=np.float16).astype(np.float64)


def test_payload_round_trips_float16_and_refuses_bad_input(rng):
    ims = _images(rng)
    ctx = viewer_context("v", ims, rng.random((H, W)))
    p = ctx["payload"]
    raw = np.frombuffer(zlib.decompress(base64.b64decode(p["pixels"][0])), dtype="<f2").reshape(H, W, 3)
    np.testing.assert_array_equal(raw, ims[0].rgb.astype(np.float16))
    assert ctx["pair"] == (0, 1) and ctx["names"] == ["test", "reference", "ladder: model"]
    with pytest.raises(InputError, match="unique"):
        viewer_context("v", [ims[0], ims[0]])
    with pytest.raises(InputError, match="shape"):
        viewer_context("v", [ims[0], ViewerImage("small", np.zeros((2, 2, 3)))])
    with pytest.raises(InputError, match="id"):
        viewer_context("a b", ims)


def test_inline_data_cannot_close_its_script_element(rng):
    ims = [ViewerImage("</script><b>x", np.zeros((2, 2, 3)))]
    page = viewer_page("t", [viewer_context("v", ims)])
    assert "</script><b>" not in page and "\\u003c/script>" in page


def _canvas_px(page, x, y):
    """The canvas pixel (RGBA) at canvas coordinates (x, y) of the image view."""
    return page.evaluate(f"Array.from(document.querySelector('canvas.vw-img').getContext('2d')"
                         f".getImageData({x}, {y}, 1, 1).data)")


@pytest.mark.browser
def test_viewer_in_chromium_reads_flips_zooms_and_scales(tmp_path, rng, parts):
    from _playwright import chromium_page

    from compare.metrics.delta_e import delta_E_CIE2000_XYZ
    ims = _images(rng)
    noise = rng.random((H, W)).astype(np.float32)
    html = tmp_path / "viewer.html"
    html.write_text(viewer_page("viewer", [viewer_context("v1", ims, noise)]))
    ref, test = _as_shipped(ims[1].rgb), _as_shipped(ims[0].rgb)
    de = delta_E_CIE2000_XYZ(linear_srgb_to_xyz(ref), linear_srgb_to_xyz(test))   # display-referred
    with chromium_page(parts) as (page, errors):
        page.goto(html.as_uri())
        page.wait_for_selector(".viewer[data-ready='1']", timeout=20000)
        canvas = page.locator("canvas.vw-img")
        box = canvas.bounding_box()
        scale = box["width"] / W                         # fit: the 400 px canvas over 32 columns
        oy = (box["height"] - H * scale) / 2
        for x, y in [(0, 0), (2, 3), (17, 11), (31, 23), (9, 20)]:
            page.mouse.move(box["x"] + (x + 0.5) * scale, box["y"] + oy + (y + 0.5) * scale)
            d = page.locator(".vw-readout").evaluate("e => ({...e.dataset})")
            assert (int(d["x"]), int(d["y"])) == (x, y)
            # the same formula in float64 on the same float16 pixels, the map kept as float32:
            # agreement to one float32 step (2**-23 relative; the float64 parts differ ~1e-15)
            assert float(d["de"]) == pytest.approx(de[y, x], rel=2.0**-23)
            assert float(d["noise"]) == pytest.approx(float(np.float16(noise[y, x])), abs=0)
            assert [float(v) for v in d["aRgb"].split(",")] == list(test[y, x])
        root = page.locator(".viewer")
        # flip on click and on space; the caption says what is shown
        assert root.get_attribute("data-showing") == "0"
        canvas.click()
        assert root.get_attribute("data-showing") == "1"
        assert "reference" in page.locator(".vw-showing").inner_text()
        root.focus()
        page.keyboard.press(" ")
        assert root.get_attribute("data-showing") == "0"
        # tev's keys: 3 picks the third image, shift+1 the first as the one compared with
        page.keyboard.press("3")
        assert page.locator("select.vw-a").input_value() == "2"
        page.keyboard.press("Shift+Digit1")
        assert page.locator("select.vw-b").input_value() == "0"
        page.keyboard.press("1")
        page.keyboard.press("Shift+Digit2")
        page.keyboard.press("e")
        assert "+0.5 EV" in page.locator(".vw-exposure").inner_text()
        page.keyboard.press("Shift+E")
        page.keyboard.press("Shift+E")
        assert "-0.5 EV" in page.locator(".vw-exposure").inner_text()
        page.keyboard.press("r")
        # saturated fraction of the fixed scale: the share of pixels above ΔE00 = 10
        sat = float(root.get_attribute("data-saturated"))
        assert sat == pytest.approx(float(np.mean(de > 10.0)), abs=1e-12)
        page.keyboard.press("l")
        assert "p99" in page.locator(".vw-scale").inner_text()
        page.keyboard.press("l")
        assert "log" in page.locator(".vw-scale").inner_text()
        # zoom with the key: each + doubles the scale; the pixels stay square blocks of one
        # colour (nearest neighbour, no smoothing)
        z0 = float(root.get_attribute("data-zoom"))
        page.keyboard.press("+")
        page.keyboard.press("+")
        z = float(root.get_attribute("data-zoom"))
        assert z == pytest.approx(4 * z0)
        block = [_canvas_px(page, 200 + dx, 200 + dy) for dx in range(-2, 3) for dy in range(-2, 3)
                 if (200 + dx) % z > 2 and (200 + dy) % z > 2]   # away from block edges
        assert block and all(b == block[0] for b in block)
        page.keyboard.press("f")
        assert float(root.get_attribute("data-zoom")) == pytest.approx(z0)
        # the slider shows the reference on the right half
        page.keyboard.press("m")
        assert page.locator("input.vw-split").is_visible()
        assert errors == [], errors


@pytest.mark.browser
def test_a_given_map_is_shown_for_the_default_pair_only(tmp_path, rng, parts):
    from _playwright import chromium_page

    ims = _images(rng)
    given = np.full((H, W), 7.25, np.float32)           # exact in float16
    html = tmp_path / "viewer.html"
    html.write_text(viewer_page("viewer", [viewer_context("v1", ims, delta_e=given)]))
    with chromium_page(parts) as (page, errors):
        page.goto(html.as_uri())
        page.wait_for_selector(".viewer[data-ready='1']", timeout=20000)
        canvas = page.locator("canvas.vw-img")
        canvas.hover()
        assert float(page.locator(".vw-readout").get_attribute("data-de")) == 7.25
        page.locator(".viewer").focus()
        page.keyboard.press("Shift+Digit3")             # against the ladder image: computed
        canvas.hover(position={"x": 200, "y": 210})
        assert float(page.locator(".vw-readout").get_attribute("data-de")) != 7.25
        assert errors == [], errors
