"""The Jinja2 page shell (compare.report.html) and build_page: escaping, self-containment, tables."""

from __future__ import annotations

import re

from compare.report import build_page
from compare.report.html import environment, esc, fmt


def _summary(description: str) -> dict:
    stats = {"all": {"mean": 1.5, "median": 1.0, "p95": 4.0, "p99": 6.0, "max": 9.0}}
    v = {"id": "gouraud-linear-blinn-t8", "renderer": "heuristic",
         "settings": {"shading": "gouraud", "effective_shading": "gouraud"}, "wall_s": 0.01,
         "wall_s_iqr": 0.001, "compile_s": 0.0, "stats": stats, "split": {"dL": 1.0},
         "flip_mean": 0.1, "banding": None, "files": {"image": "x/missing.exr"}}
    return {"schema_version": 1, "provenance": {"git": {"commit": "abc", "dirty": True}},
            "settings": {"quick": True},
            "scenes": [{"name": "evil", "file": "evil.toml", "description": description,
                        "image": {"width": 8, "height": 8}, "features": {"has_fog": False},
                        "left_out": {"fog": "<b>no fog</b>"},
                        "reference": {"spp": 4, "variant": "v", "integrator": "direct", "wall_s": 1.0,
                                      "noise_floor": {"mean": 0.1, "p95": 0.2}, "convergence": [],
                                      "files": {"image": "x/missing.exr"}},
                        "variants": [v], "encoding_study": {"encodings": {}}}]}


def test_script_in_description_is_text(tmp_path):
    page = build_page(_summary('<script>alert("x")</script> & more'), tmp_path)
    assert "<script>" not in page
    # markupsafe's escaping (Jinja2 autoescape): & < > " ' as entities
    assert "&lt;script&gt;alert(&#34;x&#34;)&lt;/script&gt; &amp; more" in page
    assert "<b>no fog</b>" not in page and "&lt;b&gt;no fog&lt;/b&gt;" in page


def test_page_is_self_contained(tmp_path):
    page = build_page(_summary("plain"), tmp_path)
    # no external resource of any kind: every src/href is a data URI, an in-page anchor or a
    # file inside the report directory (relative, no scheme, never above the page)
    for attr in re.findall(r'(?:src|href)="([^"]*)"', page):
        inside = not re.match(r"^[a-z]+:|^/", attr) and ".." not in attr.split("/")
        assert attr.startswith(("data:image/png;base64,", "#")) or inside, attr
    assert "http://" not in page and "https://" not in page
    # every image carries alt text
    imgs = re.findall(r"<img[^>]*>", page)
    assert imgs and all(re.search(r'alt="[^"]+"', i) for i in imgs)


def test_table_escapes_cells_and_formats_numbers():
    table = environment().get_template("macros.html.j2").module.table
    t = str(table(["a", "b"], [["<x>", 0.123456], ["y", None]]))
    assert "&lt;x&gt;" in t and "<x>" not in t
    assert ">0.123<" in t and ">–<" in t


def test_fmt_and_esc():
    assert fmt(True) == "yes" and fmt(3) == "3" and fmt(12345.6) == "12346"
    assert esc('"') == "&#34;" and esc(None) == ""


def test_stability_and_check_pages_escape_record_text(tmp_path):
    from compare.report.check_page import check_html
    from compare.report.stability_page import stability_html

    evil = '<script>alert("x")</script>'
    study = {"cases": [{"name": evil, "verdict": "unstable", "loaded": False, "reason": evil,
                        "heuristic": {}, "gl": {"vs_heuristic": None},
                        "reference": {"outcome": "not_run", "slope": None, "nonfinite": 0}}],
             "settings": {"shadings": ["gouraud"], "spp": [], "perturbation_rel": 1e-6},
             "thresholds": {"f32_de": 0.1, "jump_de": 0.05, "min_slope": -0.35}, "counts": {"unstable": 1},
             "provenance": {"git": {"commit": evil}}}
    from compare.core.records import CheckRecord, MovedRow
    report = CheckRecord(schema_version=1, baseline=evil, checked=1, run="run", notes=[evil],
                         moved=[MovedRow(scene=evil, variant="v", mask="all", statistic="mean", baseline=1.0,
                                         new=2.0, difference=1.0, allowed=0.1, maps=None)])
    for page in (stability_html(study), check_html(report, tmp_path)):
        assert "<script>" not in page and "&lt;script&gt;" in page
        assert page.count("<style>") == 1           # the one style sheet of the page shell
