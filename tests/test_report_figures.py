"""compare.report.figures: Pareto front, fixed-scale maps, display conversion, PNG output."""

from __future__ import annotations

import io

import numpy as np
import pytest

from compare.core.colour import D65_XYZ
from compare.report import figures


def _brute_front(t, e):
    # independent definition: i is on the front iff no j is at least as good in both and
    # strictly better in one
    out = []
    for i in range(len(t)):
        if not any((t[j] <= t[i] and e[j] <= e[i]) and (t[j] < t[i] or e[j] < e[i]) for j in range(len(t))):
            out.append(i)
    return sorted(out, key=lambda i: t[i])


def test_pareto_front_matches_brute_force(rng):
    for _ in range(50):
        n = int(rng.integers(1, 30))
        t = list(rng.random(n))
        e = list(rng.random(n))
        assert figures.pareto_front(t, e) == _brute_front(t, e)


def test_pareto_front_ignores_non_finite():
    assert figures.pareto_front([1.0, np.nan, 3.0], [5.0, 0.0, 1.0]) == [0, 2]


def test_map_scale_is_fixed_and_saturates():
    m = np.array([[0.0, 5.0, 10.0, 25.0, np.nan]])
    rgb = figures.map_rgb8(m)
    from matplotlib import colormaps
    cm = colormaps[figures.CMAP]
    assert tuple(rgb[0, 0]) == tuple(cm(0.0, bytes=True)[:3])
    assert tuple(rgb[0, 1]) == tuple(cm(0.5, bytes=True)[:3])   # 5 is mid-scale: scale is 0..10
    assert tuple(rgb[0, 2]) == tuple(rgb[0, 3])                   # above 10 saturates
    assert tuple(rgb[0, 4]) == figures.NONFINITE_RGB              # NaN is never painted as 0
    # the same value maps to the same colour whatever the other pixels hold (no per-image scaling)
    assert tuple(figures.map_rgb8(np.array([[5.0, 0.1]]))[0, 0]) == tuple(rgb[0, 1])


def test_display_rgb8_white_black_and_clipping():
    xyz = np.array([[D65_XYZ, [0.0, 0.0, 0.0], 2.0 * D65_XYZ, [np.inf, 0.0, 0.0]]])
    rgb = figures.display_rgb8(xyz)
    assert rgb[0, 0].tolist() == [255, 255, 255]       # display white, Y = 1
    assert rgb[0, 1].tolist() == [0, 0, 0]
    assert rgb[0, 2].tolist() == [255, 255, 255]       # over-range clipped, display-referred
    assert tuple(rgb[0, 3]) == figures.NONFINITE_RGB
    # 18 % grey: sRGB code round(255 * (1.055 * 0.18^(1/2.4) - 0.055)) = 118 (IEC 61966-2-1)
    assert figures.display_rgb8(np.array([[0.18 * D65_XYZ]]))[0, 0].tolist() == [118, 118, 118]


def _decode(png: bytes) -> np.ndarray:
    import matplotlib.image as mpimg
    return mpimg.imread(io.BytesIO(png), format="png")


@pytest.mark.parametrize("make", [
    lambda: figures.colorbar_png("ΔE00", 10.0, [(2.3, "JND")]),
    lambda: figures.histogram_png({"a": np.linspace(0, 12, 400).reshape(20, 20)}),
    lambda: figures.error_time_png([{"wall_s": 0.01, "error": 2.0, "group": "g"},
                                    {"wall_s": 0.02, "error": 1.0, "group": "h"}],
                                   [{"spp": 4, "wall_s": 0.1, "error": 1.5}], noise_floor=0.2),
])
def test_plots_are_decodable_non_blank_pngs(make):
    a = _decode(make())
    assert a.ndim == 3 and a.shape[0] > 50 and a.shape[1] > 300
    assert float(a[..., :3].std()) > 0.01            # something was drawn on the white figure


def test_plots_share_one_size():
    h = figures.histogram_png({"a": np.ones((4, 4))})
    e = figures.error_time_png([{"wall_s": 1.0, "error": 1.0, "group": "g"}], [], noise_floor=None)
    assert _decode(h).shape == _decode(e).shape == (400, 640, 4)   # FIGSIZE x DPI


def test_jnd_mark_has_a_colour_of_its_own():
    """The JND is ΔE00 = 1 and is drawn in a colour that no magma value and not the non-finite
    colour (cyan) takes: its distance to every one of magma's 256 colours is > 30 in 8-bit RGB."""
    from matplotlib import colormaps
    from matplotlib.colors import to_rgb

    from compare.core.colour import NONFINITE_RGB
    assert figures.JND == 1.0
    jnd = np.array(to_rgb(figures.JND_COLOUR)) * 255
    lut = colormaps[figures.CMAP](np.linspace(0, 1, 256))[:, :3] * 255
    assert np.linalg.norm(lut - jnd, axis=1).min() > 30
    assert np.linalg.norm(np.array(NONFINITE_RGB) - jnd) > 30
    assert figures.delta_e_colorbar_png()[:8] == b"\x89PNG\r\n\x1a\n"
