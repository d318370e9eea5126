"""The report's effect-ladder section, from a summary record alone (no rendering)."""

from __future__ import annotations

import pytest

from compare.report import build_page
from compare.report.budget_section import budget_rows, ladder_context, link_cell


def _stats(mean, p95=None, resolved=True, floor=0.1):
    return {"all": {"mean": mean, "p95": p95 if p95 is not None else 2 * mean, "resolved": resolved,
                    "noise_floor_mean": floor}}


def _term(source, target, effect, mean, resolved=True, skipped=(), ci=None, floor=0.1, files=None):
    t = {"key": f"{source}-{target}", "source": source, "target": target, "effect": effect,
         "skipped": list(skipped), "stats": _stats(mean, resolved=resolved, floor=floor), "split": {},
         "non_finite": {}, "triangle": None, "group": None, "files": files}
    if ci:
        t["stats"]["all"]["ci95"] = {"mean": ci}
    return t


def _heuristic(source, target, mean):
    """A link between two noiseless heuristic images: no floor, no resolved flag, exact."""
    t = _term(source, target, f"{target} effect", mean, resolved=None, floor=None,
              files={"delta_e": "s/v/maps.exr", "channel": f"budget_{target}_delta_e"})
    t["group"] = "heuristic"
    return t


def _scene():
    """A shininess-ladder-like scene: model, brdf, lights rendered, fog skipped, shadows, global;
    a Gouraud variant with interpolation and pixel-area links, a Phong one with the area link only."""
    def step(name, rendered=True, same_as=None, reason=""):
        return {"name": name, "rendered": rendered, "reason": reason, "path_traced": name == "global",
                "same_as": same_as, "spp": 16 if rendered else None, "integrator": None,
                "noise_floor": {"mean": 0.1, "p95": 0.3} if rendered else None, "stop_reason": None,
                "wall_s": 0.2 if rendered else None, "cached": False,
                "files": {"image": f"s/ladder/{name}/missing.exr"} if rendered else None}
    ladder = [step("model"), step("brdf"), step("lights"),
              step("fog", False, "lights", "scene has no fog"), step("shadows"), step("global")]
    terms = [_term("model", "brdf", "lobe normalisation", 2.6, files={"delta_e": "s/ladder/model-brdf/delta_e.exr"}),
             _term("brdf", "lights", "light falloff / ambient / emitters", 2.2),
             _term("lights", "shadows", "shadows", 0.05, resolved=False, skipped=["fog"]),
             _term("shadows", "global", "interreflection", 3.2, resolved=False, ci=[2.0, 4.4])]

    def variant(vid, links, own, headline, renderer="heuristic"):
        b = _term(links[-1]["target"] if links else "heuristic", "model", "RGB-to-spectrum upsampling", own,
                  ci=[own - 0.1, own + 0.1])
        b["triangle"] = {"n": 64, "frac_over": 0.0, "max_over": 0.0}
        b["files"] = {"delta_e": "s/v/maps.exr", "channel": "budget_model_delta_e"}
        b["stats"]["interior"] = {"mean": own - 0.3}
        return {"id": vid, "renderer": renderer, "settings": {}, "wall_s": 0.01, "wall_s_iqr": None,
                "compile_s": None, "stats": {"all": {**_stats(headline)["all"], "ci95": {"mean": [headline - 0.2,
                                                                                             headline + 0.2]}}},
                "split": {}, "flip_mean": None, "banding": None,
                "files": {"image": "s/v/missing.exr", "delta_e": "s/v/maps.exr"}, "budget": b,
                "heuristic_links": links}
    gouraud = [_heuristic("heuristic", "perpixel", 2.4), _heuristic("perpixel", "area", 0.3)]
    phong = [_heuristic("heuristic", "area", 0.2)]
    variants = [variant("phong-legacy-blinn-t8", phong, 0.15, 7.3), variant("gouraud-linear-blinn-t8", gouraud, 0.1, 6.0),
                {**variant("reference-spp4", [], 0.0, 1.0, "reference"), "budget": None, "heuristic_links": None}]
    return {"name": "s", "file": "s.toml", "description": "", "image": {"width": 8, "height": 8},
            "features": {}, "left_out": {}, "ladder": ladder, "budget": {"terms": terms},
            "reference": {"spp": 16, "variant": "v", "integrator": "path", "wall_s": 1.0,
                          "noise_floor": {"mean": 0.1, "p95": 0.3}, "convergence": [],
                          "files": {"image": "s/ladder/global/missing.exr"}},
            "variants": variants, "encoding_study": {"encodings": {}}}


class _Maps:
    """A loader whose maps files hold a constant map in every channel asked for."""

    def xyz(self, rel):
        return None

    def channels(self, rel):
        import numpy as np
        m = np.full((8, 8), 1.5, np.float32)
        return {"delta_e": m, **{f"budget_{t}_delta_e": m for t in ("perpixel", "area", "model")}}


def test_link_cell_marks_an_unresolved_link():
    assert link_cell(_term("a", "b", "e", 0.05, resolved=False)) == "0.05 / 0.1 ≈ noise"
    assert link_cell(_term("a", "b", "e", 2.6)) == "2.6 / 5.2"
    assert link_cell(None) == "–"


def test_budget_table_has_each_variant_s_own_links_and_the_cancellation():
    from compare.analysis.heuristic_chain import HEURISTIC_LINKS
    header, rows, bars = budget_rows(_scene())
    assert header == ["variant", "headline mean [95 %]", *(lk.effect for lk in HEURISTIC_LINKS),
                      "RGB-to-spectrum upsampling", "(interior mean)", "Σ all link means",
                      "cancellation (Σ − headline)", "pixels over Σ"]
    # heuristic variants only, lowest headline mean first; the reference level has no budget
    assert [r[0] for r in rows] == ["gouraud-linear-blinn-t8", "phong-legacy-blinn-t8"]
    col = {lk.name: 2 + i for i, lk in enumerate(HEURISTIC_LINKS)}
    g, p = rows
    assert g[1] == "6 [5.8, 6.2]"
    assert g[col["perpixel"]] == "2.4 / 4.8" and g[col["fine"]] == "not taken"
    assert p[col["perpixel"]] == "not taken" and p[col["area"]] == "0.2 / 0.4"   # absent, not zero
    spectral = 2 + len(HEURISTIC_LINKS)
    assert g[spectral] == "0.1 / 0.2" and g[spectral + 1] == pytest.approx(-0.2)
    total = 2.4 + 0.3 + 0.1 + 2.6 + 2.2 + 0.05 + 3.2                    # own links + the scene's
    assert g[spectral + 2] == pytest.approx(total)
    assert g[spectral + 3] == pytest.approx(total - 6.0) and g[spectral + 4] == 0.0
    # the chart's rows carry only the variant's own links; the scene's are drawn once
    assert bars[0]["links"] == {"perpixel": 2.4, "area": 0.3, "model": 0.1}
    assert bars[1]["links"] == {"area": 0.2, "model": 0.15}
    assert bars[0]["total"] == 6.0 and bars[0]["total_ci"] == [5.8, 6.2]


def test_the_cancellation_sentence_gives_the_triangle_inequality_s_excess():
    from compare.report.budget_section import cancellation, cancellation_sentence
    sc = _scene()
    g = sc["variants"][1]
    c = cancellation(sc, g)
    assert c["sum"] == pytest.approx(10.85) and c["excess"] == pytest.approx(4.85)
    text = cancellation_sentence(sc, g)
    assert "7 links sum to 10.9" in text and "headline of 6" in text and "excess of 4.85" in text


def test_page_shows_the_steps_a_map_per_link_and_the_chart(tmp_path):
    sc = _scene()
    ctx = ladder_context(sc, _Maps(), "gouraud-linear-")
    assert [c["title"] for c in ctx["cards"]] == ["model", "brdf", "lights", "fog", "shadows",
                                                  "global (headline reference)"]
    assert ctx["cards"][3]["subtitle"] == "not rendered: the same image as lights (scene has no fog)"
    assert [r[:3] for r in ctx["links"]][2] == ["shadows", "lights → shadows", "fog"]
    # a map for each link: the scene's (those that name a file) and the default variant's own
    assert ctx["default"] == "gouraud-linear-blinn-t8"
    assert [bool(c["parts"]) for c in ctx["scene_link_cards"]] == [True, False, False, False]
    assert [c["title"] for c in ctx["variant_link_cards"]] == ["perpixel effect", "area effect",
                                                               "RGB-to-spectrum upsampling"]
    assert all(c["parts"] for c in ctx["variant_link_cards"])
    page = build_page({"schema_version": 2, "provenance": {}, "settings": {}, "scenes": [sc]}, tmp_path)
    assert "Effect ladder and error budget" in page
    assert "the scene&#39;s physical links once (top), then each of 2 variants&#39; own links" in page
    assert page.count("lobe normalisation") >= 2                         # links table and its card


def test_an_unrendered_global_step_says_its_stand_in_is_the_headline_reference():
    sc = _scene()
    sc["ladder"][-1] = {**sc["ladder"][-1], "rendered": False, "same_as": "shadows",
                        "reason": "nothing can see anything else", "files": None}
    ctx = ladder_context(sc, type("L", (), {"xyz": lambda self, rel: None})())
    assert ctx["cards"][-1]["subtitle"] == ("not rendered: the same image as shadows, the headline "
                                            "reference (nothing can see anything else)")


def test_a_scene_without_a_ladder_has_no_section(tmp_path):
    sc = {**_scene(), "ladder": None, "budget": None}
    assert ladder_context(sc, None) is None
    page = build_page({"schema_version": 2, "provenance": {}, "settings": {}, "scenes": [sc]}, tmp_path)
    assert "Effect ladder and error budget" not in page


def test_the_summary_table_names_the_default_variant_s_largest_resolved_effect(tmp_path):
    from compare.report.budget_section import largest_effect
    sc = _scene()
    dflt = next(v for v in sc["variants"] if v["id"] == "gouraud-linear-blinn-t8")
    # interreflection (3.2) is not resolved; the lobe normalisation (2.6) is the largest resolved
    assert largest_effect(sc, dflt) == "lobe normalisation 2.6"
    sc["budget"]["terms"][0]["stats"]["all"]["resolved"] = False
    # a heuristic link between noiseless images is exact, hence resolved: interpolation 2.4
    assert largest_effect(sc, dflt) == "perpixel effect 2.4"
    sc["budget"]["terms"][3]["stats"]["all"]["resolved"] = True
    assert largest_effect(sc, dflt) == "interreflection 3.2 [2, 4.4]"   # with its interval
    assert largest_effect(sc, None) is None
    page = build_page({"schema_version": 2, "provenance": {}, "settings": {}, "scenes": [sc]}, tmp_path)
    assert "interreflection 3.2 [2, 4.4]" in page


def test_the_chart_draws_each_taken_link_as_its_own_bar_and_no_bar_for_an_absent_one():
    from compare.report.figures import budget_links_png, link_bars
    rows = [{"links": {"perpixel": 2.4, "area": 0.3, "model": 0.1}, "resolved": {"model": False}},
            {"links": {"area": 0.2, "model": 0.15}}]
    bars = link_bars(rows, ["perpixel", "area", "model"])
    assert bars[0] == ([-0.4 + 0.8 / 6], [2.4], [""])                   # the Phong row takes none
    assert bars[1][0] == pytest.approx([0.0, 1.0]) and bars[1][1] == [0.3, 0.2]   # centred in each row
    assert bars[2][2] == ["//", ""]                                      # not resolved: hatched
    from compare.report.figures import BUDGET_COLOURS
    too_many = [f"l{i}" for i in range(len(BUDGET_COLOURS) + 1)]
    with pytest.raises(ValueError, match="at most"):
        budget_links_png([], rows, too_many, too_many)
