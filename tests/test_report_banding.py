"""The encoding study's answer on the report page, from figures the study computes."""

from __future__ import annotations

import numpy as np

from compare.core.jsonutil import jsonable
from compare.core.records import to_json
from compare.experiment.tasks import encoding_study_record
from compare.report.page import _banding_text, encoding_answer


def _study(rgb):
    left_out: dict[str, str] = {}
    rec = encoding_study_record(rgb, seed=0, left_out=left_out, source="test image")
    return to_json(rec)["encodings"], left_out


def test_dark_gradient_answer_is_more_bits():
    """A dark 192x144 gradient (the banding scene's range, linear 0.007-0.04): 8-bit sRGB bands
    by both measures, 10 bits removes more of it than the L* curve does, so the page says
    'more bits' and quotes both measures."""
    t = np.linspace(0.007, 0.04, 192)
    rgb = np.repeat(np.repeat(t[None, :, None], 144, 0), 3, 2).astype(np.float32)
    enc, left_out = _study(rgb)
    assert "encoding_study.cambi" not in left_out
    assert enc["srgb8"]["banding"]["banded"] and enc["srgb8"]["cambi"]["score"] > 5
    text = encoding_answer(enc)
    assert "Answer: more bits" in text and "CAMBI" in text


def test_flat_image_is_not_measurable_on_the_page():
    """A flat grey has no smooth gradient: the banding cell and the answer say 'not measurable'
    with the smooth fraction, never 'no band edges'."""
    enc, _ = _study(np.full((64, 96, 3), 0.18, dtype=np.float32))
    cell = _banding_text(jsonable(enc["srgb8"]["banding"]))
    assert cell.startswith("not measurable") and "smooth gradient 0 % of the image" in cell
    assert "no band edges" not in cell
    assert "Not measurable" in encoding_answer(enc)


def test_variant_cambi_of_the_display_encoding():
    """A variant's 8-bit display encoding is scored by CAMBI: the dark gradient bands (> 5, the
    'slightly annoying' level), a NaN pixel gives no score and says why."""
    from compare.core.colour import linear_srgb_to_xyz
    from compare.experiment.tasks import display_cambi
    t = np.linspace(0.007, 0.04, 192)
    xyz = linear_srgb_to_xyz(np.repeat(np.repeat(t[None, :, None], 144, 0), 3, 2))
    assert display_cambi(xyz)["score"] > 5
    xyz[0, 0] = np.nan
    r = display_cambi(xyz)
    assert r["score"] is None and "non-finite" in r["unavailable"]
