"""Files for other tools: image EXRs in linear sRGB with chromaticities, the CSVs, the pandas
example of docs/report.md, and the page's summary logic (ranking, best among resolved)."""

from __future__ import annotations

import csv
import io
import re
from pathlib import Path

import numpy as np

from compare.core.colour import SRGB_TO_XYZ, linear_srgb_to_xyz
from compare.core.imageio import SRGB_CHROMATICITIES, image_xyz, read_exr

DOC = Path(__file__).resolve().parents[1] / "docs" / "report.md"


def _rgb_to_xyz_from_chromaticities(c) -> np.ndarray:
    """The RGB -> XYZ matrix that primaries and white xy define (SMPTE RP 177-1993, §3.3)."""
    xy = np.array(c, dtype=np.float64).reshape(4, 2)
    cols = np.array([[x / y, 1.0, (1 - x - y) / y] for x, y in xy[:3]]).T
    white = np.array([xy[3, 0] / xy[3, 1], 1.0, (1 - xy[3, 0] - xy[3, 1]) / xy[3, 1]])
    return cols * np.linalg.solve(cols, white)


def test_image_exr_is_linear_srgb_with_the_chromaticities_of_its_matrix(tmp_path, rng):
    from types import SimpleNamespace

    from compare.experiment.images import write_image
    xyz = linear_srgb_to_xyz(rng.uniform(-0.1, 1.5, (5, 7, 3))).astype(np.float32)
    write_image(tmp_path / "image.exr", SimpleNamespace(xyz=xyz), {"compare:scene": "s"})
    ch, _ = read_exr(tmp_path / "image.exr")
    assert {"R", "G", "B"} <= set(ch) and not {"X", "Y", "Z"} & set(ch)
    # float32 storage of the RGB, then the 3x3 matrix back: a few float32 steps
    np.testing.assert_allclose(image_xyz(ch), xyz, rtol=0, atol=4e-7 * 1.5 * 3)
    import OpenEXR
    with OpenEXR.File(str(tmp_path / "image.exr")) as f:
        chrom = f.header()["chromaticities"]
    # the attribute a viewer reads describes the very space the pixels are in: the matrix the
    # primaries and white derive equals the colour seam's (stored as float32: 1e-6)
    np.testing.assert_allclose(_rgb_to_xyz_from_chromaticities(chrom), SRGB_TO_XYZ, atol=1e-6)
    np.testing.assert_allclose(_rgb_to_xyz_from_chromaticities(SRGB_CHROMATICITIES), SRGB_TO_XYZ, atol=1e-12)
    # an older report's X, Y, Z still reads
    assert image_xyz({"X": xyz[..., 0], "Y": xyz[..., 1], "Z": xyz[..., 2]}) is not None


def _summary() -> dict:
    def st(mean, lo, hi, resolved):
        return {"mean": mean, "p95": 2 * mean, "resolved": resolved, "n": 100,
                "ci95": {"mean": [lo, hi], "p95": [2 * lo, 2 * hi]}, "corrected": {"mean": mean - 0.1}}

    def var(vid, mean, resolved, renderer="heuristic", tess=8):
        return {"id": vid, "renderer": renderer, "wall_s": 0.01, "settings": {"effective_tessellation": tess},
                "stats": {"all": st(mean, mean - 0.2, mean + 0.1, resolved),
                          "interior": st(mean / 2, mean / 2 - 0.1, mean / 2 + 0.1, resolved)},
                "banding": {"banding_score": 0.4, "banded": False, "cambi": {"score": 1.5}}}
    a = {"name": "a", "reference": {"spp": 4}, "variants": [
        var("gouraud-linear-blinn-t8", 3.0, True), var("phong-linear-blinn-t8", 0.2, False),
        var("phong-linear-blinn-t32", 1.0, True, tess="obj"), var("flat-linear-blinn-t8", 6.0, True)]}
    b = {"name": "b", "reference": {"spp": 4}, "variants": [var("gouraud-linear-blinn-t8", 5.0, True)]}
    return {"scenes": [a, b]}


def test_csv_has_intervals_banding_cambi_and_a_numeric_tessellation():
    from compare.experiment.summary_file import summary_csv
    rows = list(csv.DictReader(io.StringIO(summary_csv(_summary()))))
    r = rows[0]
    assert (float(r["all_mean_ci95_lo"]), float(r["all_mean_ci95_hi"])) == (2.8, 3.1)
    assert (r["banding_score"], r["banded"], r["cambi_score"]) == ("0.4", "False", "1.5")
    assert r["tessellation"] == "8" and r["tessellation_source"] == ""
    obj = rows[2]
    assert obj["tessellation"] == "" and obj["tessellation_source"] == "obj"


def test_long_csv_has_one_row_per_variant_mask_statistic_with_the_json_names():
    from compare.experiment.summary_file import summary_long_csv
    s = _summary()
    rows = list(csv.DictReader(io.StringIO(summary_long_csv(s))))
    # per variant and mask: n, mean, p95, resolved (numbers) and corrected_mean
    n_variants = sum(len(sc["variants"]) for sc in s["scenes"])
    assert len(rows) == n_variants * 2 * 5
    for row in rows:
        st = next(v for sc in s["scenes"] if sc["name"] == row["scene"] for v in sc["variants"]
                  if v["id"] == row["variant"])["stats"][row["mask"]]
        key = row["statistic"]
        want = st["corrected"][key[10:]] if key.startswith("corrected_") else float(st[key])
        assert float(row["value"]) == want
        if key in st["ci95"]:
            assert [float(row["ci95_lo"]), float(row["ci95_hi"])] == st["ci95"][key]


def test_the_pandas_example_of_the_docs_runs(tmp_path):
    import subprocess
    import sys

    from compare.experiment.summary_file import summary_long_csv
    (tmp_path / "summary_long.csv").write_text(summary_long_csv(_summary()))
    code = re.search(r"run by tests/test_report_files.py.*?```python\n(.*?)```", DOC.read_text(),
                     re.DOTALL).group(1)
    (tmp_path / "example.py").write_text(code.replace("reports/latest/", f"{tmp_path}/"))
    r = subprocess.run([sys.executable, str(tmp_path / "example.py")], capture_output=True, text=True,
                       timeout=120, check=False)
    assert r.returncode == 0, r.stderr[-2000:]
    out = r.stdout.split("\n")
    # the worst variant per scene by mean: flat (6.0) in a, the only one (5.0) in b
    assert "flat-linear-blinn-t8" in out[1] and "6.0" in out[1] and "gouraud-linear-blinn-t8" in out[2]


def test_summary_ranks_by_the_default_and_picks_the_best_among_resolved():
    from compare.report.summary_section import best_resolved_variant, findings, ranked_scenes, summary_row
    s = _summary()
    assert [x["name"] for x in ranked_scenes(s["scenes"])] == ["b", "a"]    # 5.0 before 3.0
    a = s["scenes"][0]
    # phong-t8 has the lowest mean (0.2) but is within the noise: not the best
    assert best_resolved_variant(a)["id"] == "phong-linear-blinn-t32"
    assert "1 within noise" in str(summary_row(1, a)[5])
    text = findings(s["scenes"])
    assert text.startswith("The default variant (Gouraud, linear) is furthest from the reference in b")
    assert "2 of 2 scenes" in text and "lowers the mean by 67 %" in text   # 1 - 1.0 / 3.0


def test_left_out_is_grouped_by_reason_with_indices_folded():
    from compare.report.page import group_left_out
    g = group_left_out({f"objects[{i}].material.specular_lobe": "no  lobe" for i in range(7)}
                       | {"fog": "scene has no fog", "variant.gl-x": "no lobe"})
    assert g == [{"reason": "no lobe", "keys": [("objects[i].material.specular_lobe", 7), ("variant.gl-x", 1)], "n": 8},
                 {"reason": "scene has no fog", "keys": [("fog", 1)], "n": 1}]
