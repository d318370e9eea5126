"""Baseline format, tolerances and the comparison of statistics (no rendering)."""

from __future__ import annotations

import json

import pytest

from compare.core.errors import InputError
from compare.experiment.regression import (
    MIN_ABS,
    allowed,
    compare_summary,
    default_tolerance,
    moved_table,
    read_baseline,
    write_baseline,
)


def _summary(tmp_path, mean=1.0, p95=2.0, nf=(0.05, 0.2)):
    scene = tmp_path / "s.toml"
    scene.write_text('name = "s"\n')
    return {"schema_version": 1, "provenance": {"git": {"commit": "abc"}},
            "settings": {"quick": True, "quick_width": 32},
            "scenes": [{"name": "s", "file": str(scene),
                        "reference": {"noise_floor": {"mean": nf[0], "p95": nf[1]}},
                        "variants": [{"id": "gouraud-linear-blinn-t32", "files": {"delta_e": "s/v/maps.exr"},
                                      "stats": {"all": {"mean": mean, "p95": p95, "frac_above_1": 0.3,
                                                        "resolved": True, "n": 1024}}}]}]}


def test_default_tolerance_is_the_noise_floor():
    nf = {"mean": 0.05, "p95": 0.2}
    assert default_tolerance("mean", {}, nf)["abs"] == 0.05
    assert default_tolerance("p99", {}, nf)["abs"] == 0.2
    # the mask's own floor wins over the scene's
    assert default_tolerance("mean", {"noise_floor_mean": 0.01}, nf)["abs"] == 0.01
    assert default_tolerance("mean", {}, {"mean": 0.0, "p95": 0.0})["abs"] == MIN_ABS
    assert default_tolerance("resolved", {}, nf) is None            # not a statistic that is checked
    assert default_tolerance("frac_above_1", {"n": 1024}, nf)["abs"] == 0.01
    assert default_tolerance("frac_above_1", {"n": 20}, nf)["abs"] == 0.05   # one pixel of 20
    assert allowed(10.0, {"abs": 0.1, "rel": 0.05}) == 0.5          # max(abs, rel·|value|)


def test_round_trip_and_unchanged_summary_holds(tmp_path):
    s = _summary(tmp_path)
    path = tmp_path / "base" / "b.json"
    doc = write_baseline(s, path)
    assert doc["scenes"][0]["file"] == "../s.toml"                  # relative to the baseline's folder
    back = read_baseline(path)
    assert back["settings"]["quick"] is True and back["provenance"]["packages"]
    stats = back["scenes"][0]["variants"]["gouraud-linear-blinn-t32"]["all"]
    assert set(stats) == {"mean", "p95", "frac_above_1"}
    moved, checked = compare_summary(back, s)
    assert moved == [] and checked == 3


def test_a_move_beyond_the_floor_is_reported(tmp_path):
    base = read_baseline_from(tmp_path, _summary(tmp_path))
    # within the mean floor 0.05: holds; 0.06 beyond: moves
    assert compare_summary(base, _summary(tmp_path, mean=1.04))[0] == []
    moved, _ = compare_summary(base, _summary(tmp_path, mean=1.06))
    assert [(m.scene, m.variant, m.mask, m.statistic) for m in moved] == [
        ("s", "gouraud-linear-blinn-t32", "all", "mean")]
    assert moved[0].difference == pytest.approx(0.06)
    table = moved_table(moved)
    assert "mean" in table and "+0.06" in table and "s/v/maps.exr" in table


def test_missing_variant_is_a_move(tmp_path):
    base = read_baseline_from(tmp_path, _summary(tmp_path))
    s = _summary(tmp_path)
    s["scenes"][0]["variants"][0]["id"] = "other"
    moved, _ = compare_summary(base, s)
    assert len(moved) == 3 and all(m.new is None for m in moved)


def test_user_tolerances_survive_an_update(tmp_path):
    path = tmp_path / "b.json"
    doc = write_baseline(_summary(tmp_path), path)
    doc["scenes"][0]["variants"]["gouraud-linear-blinn-t32"]["all"]["mean"]["tolerance"] = {
        "abs": 0.5, "rel": 0.0, "source": "user"}
    path.write_text(json.dumps(doc))
    new = write_baseline(_summary(tmp_path, mean=1.2), path, previous=read_baseline(path))
    entry = new["scenes"][0]["variants"]["gouraud-linear-blinn-t32"]["all"]["mean"]
    assert entry["value"] == 1.2 and entry["tolerance"]["abs"] == 0.5


@pytest.mark.parametrize("text, message", [
    ("{", "not a JSON baseline"),
    ('{"kind": "x"}', "not a compare baseline"),
    ('{"kind": "compare-baseline", "schema_version": 99, "scenes": []}', "schema_version 99"),
    (('{"kind": "compare-baseline", "schema_version": 1, "scenes": [{"name": "a", "file": "a.toml", '
     '"variants": {"v": {"all": {"mean": {"value": 1, "tolerance": {"abs": -1}}}}}}]}'), "tolerance.abs"),
])
def test_bad_baselines_name_the_problem(tmp_path, text, message):
    p = tmp_path / "b.json"
    p.write_text(text)
    with pytest.raises(InputError, match=message):
        read_baseline(p)
    with pytest.raises(InputError, match="not found"):
        read_baseline(tmp_path / "missing.json")


def read_baseline_from(tmp_path, summary):
    path = tmp_path / "b.json"
    write_baseline(summary, path)
    return read_baseline(path)


def test_committed_baseline_is_valid(repo_root):
    """baselines/quick.json (what CI checks) parses, and every scene it names exists."""
    from compare.experiment.regression import scene_paths

    path = repo_root / "baselines" / "quick.json"
    doc = read_baseline(path)
    assert doc["settings"]["quick"] is True
    assert len(scene_paths(doc, path)) == len(doc["scenes"])


def _with_budget(s, link_mean=2.0, step_mean=5.0, floor=0.1, interp_mean=None):
    """The summary with a ladder budget: one link between steps, the variant's spectral link (with
    its pair's noise floor in its statistics) and, with ``interp_mean``, its interpolation link
    (two noiseless heuristic images: no floor of its own)."""
    sc = s["scenes"][0]
    sc["budget"] = {"terms": [{"key": "model-brdf", "stats": {"all": {
        "mean": step_mean, "noise_floor_mean": floor, "n": 1024}}}]}
    sc["variants"][0]["budget"] = {"key": "heuristic-model", "stats": {"all": {
        "mean": link_mean, "noise_floor_mean": floor, "n": 1024}}}
    if interp_mean is not None:
        sc["variants"][0]["heuristic_links"] = [{"key": "heuristic-perpixel", "stats": {"all": {
            "mean": interp_mean, "noise_floor_mean": None, "n": 1024}}}]
    return s


def test_a_variant_s_heuristic_links_are_checked_too(tmp_path):
    base = read_baseline_from(tmp_path, _with_budget(_summary(tmp_path), interp_mean=1.5))
    v = base["scenes"][0]["variants"]
    assert v["budget:heuristic-perpixel:gouraud-linear-blinn-t32"]["all"]["mean"]["value"] == 1.5
    moved, _ = compare_summary(base, _with_budget(_summary(tmp_path), interp_mean=2.5))
    assert [m.variant for m in moved] == ["budget:heuristic-perpixel:gouraud-linear-blinn-t32"]


def test_budget_links_are_checked_with_their_pair_floor(tmp_path):
    base = read_baseline_from(tmp_path, _with_budget(_summary(tmp_path)))
    v = base["scenes"][0]["variants"]
    link, step = v["budget:heuristic-model:gouraud-linear-blinn-t32"]["all"]["mean"], v["budget:model-brdf"]["all"]["mean"]
    assert (link["value"], step["value"]) == (2.0, 5.0)
    assert link["tolerance"]["abs"] == step["tolerance"]["abs"] == 0.1      # the pair's floor
    assert compare_summary(base, _with_budget(_summary(tmp_path), 2.09, 4.91))[0] == []
    moved, checked = compare_summary(base, _with_budget(_summary(tmp_path), 2.0, 5.2))
    assert checked == 3 + 2
    assert [(m.variant, m.statistic, m.maps) for m in moved] == [("budget:model-brdf", "mean", None)]
    # a run whose scene lost its ladder: both links are missing, reported as moved
    moved, _ = compare_summary(base, _summary(tmp_path))
    assert sorted(m.variant for m in moved) == ["budget:heuristic-model:gouraud-linear-blinn-t32",
                                                "budget:model-brdf"]
