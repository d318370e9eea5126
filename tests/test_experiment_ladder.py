"""The runner's ladder integration, end to end with a stand-in ladder (this test's own, never the
product's): the steps' images and records, the budget terms and each variant's first link, all
checked against the EXR files the run wrote (each heuristic link against the two heuristic images it
joins, rendered again here), and a cached variant's budget."""

from __future__ import annotations

import itertools
import json
from dataclasses import replace

import numpy as np
import pytest
from _scenes import small_sweep_scene

from compare.reference.ladder import STEP_NAMES, LadderStep

pytestmark = pytest.mark.reference

SCENE = small_sweep_scene("ladder_run")

#: The stand-in's steps: XYZ scale of the real full reference (None: not rendered).
STAND_IN = {"model": 0.8, "brdf": None, "coating": None, "lights": 0.9, "fog": None, "shadows": None,
            "global": 1.0, "scattering": None}


def _stand_in_ladder(scene, **kwargs):
    """model and lights as scaled copies of the real full reference; brdf, fog, shadows skipped."""
    from compare.reference import render_reference
    kwargs.pop("step_max_time_s", None)          # the ladder's own budget of the lower steps
    full = render_reference(scene, **kwargs)
    steps, prev = [], None
    for name in STEP_NAMES:
        k = STAND_IN[name]
        if k is None:
            steps.append(LadderStep(name, False, prev.result, reason=f"stand-in skips {name}"))
        else:
            r = full if k == 1.0 else replace(full, xyz=(full.xyz * np.float32(k)).astype(np.float32))
            steps.append(LadderStep(name, True, r, path_traced=name == "global"))
        prev = steps[-1]
    return tuple(steps)


def _xyz(path):
    from compare.core.imageio import image_xyz, read_exr
    ch = read_exr(path)[0]
    return image_xyz(ch), ch


def test_run_writes_the_ladder_and_its_budget(tmp_path, monkeypatch):
    import jsonschema

    import compare.experiment.ladder_run as ladder_mod
    from compare.analysis.budget import triangle_excess
    from compare.core.imageio import read_exr
    from compare.experiment.run import run_scenes
    from compare.experiment.summary_file import load_schema
    from compare.metrics import compare_images

    monkeypatch.setenv("COMPARE_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setattr(ladder_mod, "reference_ladder", _stand_in_ladder)
    p = tmp_path / "s.toml"
    p.write_text(SCENE)
    out = tmp_path / "out"
    s = run_scenes([p], quick=True, out_dir=out, progress=False)
    jsonschema.Draft202012Validator(load_schema()).validate(json.loads((out / "summary.json").read_text()))
    sc = s["scenes"][0]

    # the steps, in order, with the skipped ones pointing at the image they equal
    lad = {st["name"]: st for st in sc["ladder"]}
    assert [st["name"] for st in sc["ladder"]] == list(STEP_NAMES)
    assert [n for n, st in lad.items() if st["rendered"]] == ["model", "lights", "global"]
    assert {n: st["same_as"] for n, st in lad.items() if not st["rendered"]} == {
        "brdf": "model", "coating": "model", "fog": "lights", "shadows": "lights", "scattering": "global"}
    assert sc["left_out"]["ladder.fog"] == "stand-in skips fog"
    assert lad["global"]["files"] == sc["reference"]["files"]          # the headline reference
    ref_xyz, _ = _xyz(out / sc["reference"]["files"]["image"])
    model_xyz, model_ch = _xyz(out / lad["model"]["files"]["image"])
    lights_xyz, _ = _xyz(out / lad["lights"]["files"]["image"])
    # the EXRs hold linear sRGB: XYZ -> RGB -> XYZ in float32 rounds each value by a few ulp
    np.testing.assert_allclose(model_xyz, ref_xyz * np.float32(0.8), rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(lights_xyz, ref_xyz * np.float32(0.9), rtol=1e-6, atol=1e-7)
    assert "object_id" in model_ch

    # the terms between steps, named by the effect of their upper step
    terms = sc["budget"]["terms"]
    assert [(t["key"], t["effect"], t["skipped"]) for t in terms] == [
        ("model-lights", "light falloff / ambient / emitters", ["brdf", "coating"]),
        ("lights-global", "interreflection", ["fog", "shadows"])]
    step_maps = []
    for t, (a, b) in zip(terms, [(model_xyz, lights_xyz), (lights_xyz, ref_xyz)], strict=True):
        cmp = compare_images(b, a, banding=False, flip=False)       # recomputed from the files
        assert t["stats"]["all"]["mean"] == pytest.approx(cmp.stats["all"]["mean"], rel=1e-6)
        assert t["group"] == "physical"
        # the link's own map, written once per scene
        # recomputed from the step images read back through their RGB EXRs (a float32 round trip)
        np.testing.assert_allclose(read_exr(out / t["files"]["delta_e"])[0]["delta_e"], cmp.maps["delta_e"],
                                   atol=1e-5)
        step_maps.append(cmp.maps["delta_e"])

    # each heuristic variant's own links: its heuristic shortcuts, then the spectral link to model
    from compare.analysis.heuristic_chain import chain_settings, render_chain_image
    from compare.experiment.plan import ExperimentSettings, quick_scene
    from compare.scene.load import load_scene
    scene = quick_scene(load_scene(p), ExperimentSettings(quick=True))
    heur = [v for v in sc["variants"] if v["renderer"] == "heuristic"]
    assert heur
    for v in heur:
        v_xyz, _ = _xyz(out / v["files"]["image"])
        maps = read_exr(out / v["files"]["delta_e"])[0]
        settings = {k: v["settings"][k] for k in ("shading", "workflow", "specular", "tessellation")}
        entries = chain_settings(scene, settings)
        images = [v_xyz] + [render_chain_image(scene, st).xyz for _, st in entries[1:]]
        links = v["heuristic_links"]
        assert [t["target"] for t in links] == [name for name, _ in entries[1:]]
        assert all(t["group"] == "heuristic" for t in links)
        for t, (a, b) in zip(links, itertools.pairwise(images), strict=True):
            direct = compare_images(b, a, banding=False, flip=False)
            assert t["stats"]["all"]["mean"] == pytest.approx(direct.stats["all"]["mean"], rel=1e-5, abs=1e-6)
            np.testing.assert_allclose(maps[t["files"]["channel"]], direct.maps["delta_e"], atol=1e-5)
        b = v["budget"]
        assert (b["source"], b["target"], b["group"]) == (entries[-1][0], "model", "spectral")
        direct = compare_images(model_xyz, images[-1], banding=False, flip=False)
        assert b["stats"]["all"]["mean"] == pytest.approx(direct.stats["all"]["mean"], rel=1e-5)
        np.testing.assert_allclose(maps["budget_model_delta_e"], direct.maps["delta_e"], atol=1e-5)
        chain = [maps[t["files"]["channel"]] for t in links] + [maps["budget_model_delta_e"], *step_maps]
        assert b["triangle"] == pytest.approx(triangle_excess(maps["delta_e"], chain))
        assert b["triangle"]["n"] == 24 * 18
    assert all(v["budget"] is None and v["heuristic_links"] is None
               for v in sc["variants"] if v["renderer"] == "reference")

    # summary.csv: one column per link, by the image it ends at; empty where a link is absent
    import csv
    rows = {r["variant"]: r for r in csv.DictReader((out / "summary.csv").open())}
    for v in heur:
        r = rows[v["id"]]
        assert float(r["budget_model_mean"]) == pytest.approx(v["budget"]["stats"]["all"]["mean"], rel=1e-9)
        for t in v["heuristic_links"]:
            assert float(r[f"budget_{t['target']}_mean"]) == pytest.approx(t["stats"]["all"]["mean"], rel=1e-9)
        if v["settings"]["shading"] == "phong":
            assert r["budget_perpixel_mean"] == ""
        assert float(r["budget_lights_mean"]) == pytest.approx(terms[0]["stats"]["all"]["mean"], rel=1e-9)
        assert float(r["budget_global_mean"]) == pytest.approx(terms[1]["stats"]["all"]["mean"], rel=1e-9)
        assert r["budget_brdf_mean"] == r["budget_fog_mean"] == r["budget_shadows_mean"] == ""


def test_a_cached_variant_keeps_its_budget(tmp_path, monkeypatch):
    import compare.experiment.ladder_run as ladder_mod
    from compare.experiment.run import run_scenes

    monkeypatch.setenv("COMPARE_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setattr(ladder_mod, "reference_ladder", _stand_in_ladder)
    p = tmp_path / "s.toml"
    p.write_text(SCENE)
    cold = run_scenes([p], quick=True, out_dir=tmp_path / "a", progress=False)["scenes"][0]
    warm = run_scenes([p], quick=True, out_dir=tmp_path / "b", progress=False)["scenes"][0]
    heur = [(c, w) for c, w in zip(cold["variants"], warm["variants"], strict=True)
            if c["renderer"] == "heuristic"]
    assert heur and all(w["cached"] and w["budget"] == c["budget"]
                        and w["heuristic_links"] == c["heuristic_links"] for c, w in heur)
