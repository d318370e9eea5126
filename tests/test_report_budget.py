"""The report's effect-ladder section, from a summary record alone (no rendering)."""

from __future__ import annotations

import pytest

from compare.report import build_page
from compare.report.budget_section import budget_rows, ladder_context, link_cell


def _stats(mean, p95=None, resolved=True, floor=0.1):
    return {"all": {"mean": mean, "p95": p95 if p95 is not None else 2 * mean, "resolved": resolved,
                    "noise_floor_mean": floor}}


def _term(source, target, effect, mean, resolved=True, skipped=()):
    return {"key": f"{source}-{target}", "source": source, "target": target, "effect": effect,
            "skipped": list(skipped), "stats": _stats(mean, resolved=resolved), "split": {},
            "non_finite": {}, "triangle": None}


def _scene():
    """A shininess-ladder-like scene: model, brdf, lights rendered, fog skipped, shadows, global."""
    def step(name, rendered=True, same_as=None, reason=""):
        return {"name": name, "rendered": rendered, "reason": reason, "path_traced": name == "global",
                "same_as": same_as, "spp": 16 if rendered else None, "integrator": None,
                "noise_floor": {"mean": 0.1, "p95": 0.3} if rendered else None, "stop_reason": None,
                "wall_s": 0.2 if rendered else None, "cached": False,
                "files": {"image": f"s/ladder/{name}/missing.exr"} if rendered else None}
    ladder = [step("model"), step("brdf"), step("lights"),
              step("fog", False, "lights", "scene has no fog"), step("shadows"), step("global")]
    terms = [_term("model", "brdf", "lobe normalisation", 2.6),
             _term("brdf", "lights", "light falloff / ambient / emitters", 2.2),
             _term("lights", "shadows", "shadows", 0.05, resolved=False, skipped=["fog"]),
             _term("shadows", "global", "interreflection", 3.2)]

    def variant(vid, own, headline, renderer="heuristic"):
        b = _term("heuristic", "model", "spectral vs RGB products (and the translation)", own)
        b["triangle"] = {"n": 64, "frac_over": 0.0, "max_over": 0.0}
        b["stats"]["interior"] = {"mean": own - 0.3}
        return {"id": vid, "renderer": renderer, "settings": {}, "wall_s": 0.01, "wall_s_iqr": None,
                "compile_s": None, "stats": _stats(headline), "split": {}, "flip_mean": None,
                "banding": None, "files": {"image": "s/v/missing.exr"}, "budget": b}
    variants = [variant("phong-legacy-blinn-t8", 4.6, 7.3), variant("gouraud-linear-blinn-t8", 1.2, 6.0),
                {**variant("reference-spp4", 0.0, 1.0, "reference"), "budget": None}]
    return {"name": "s", "file": "s.toml", "description": "", "image": {"width": 8, "height": 8},
            "features": {}, "left_out": {}, "ladder": ladder, "budget": {"terms": terms},
            "reference": {"spp": 16, "variant": "v", "integrator": "path", "wall_s": 1.0,
                          "noise_floor": {"mean": 0.1, "p95": 0.3}, "convergence": [],
                          "files": {"image": "s/ladder/global/missing.exr"}},
            "variants": variants, "encoding_study": {"encodings": {}}}


def test_link_cell_marks_an_unresolved_link():
    assert link_cell(_term("a", "b", "e", 0.05, resolved=False)) == "0.05 / 0.1 ≈ noise"
    assert link_cell(_term("a", "b", "e", 2.6)) == "2.6 / 5.2"
    assert link_cell(None) == "–"


def test_budget_table_has_one_column_per_link_and_the_triangle_bound():
    header, rows, bars = budget_rows(_scene())
    assert header == ["variant", "spectral vs RGB products (and the translation)", "(interior mean)",
                      "lobe normalisation",
                      "light falloff / ambient / emitters", "shadows", "interreflection",
                      "Σ link means", "headline mean", "pixels over Σ"]
    # heuristic variants only, lowest headline mean first; the reference level has no budget
    assert [r[0] for r in rows] == ["gouraud-linear-blinn-t8", "phong-legacy-blinn-t8"]
    first = rows[0]
    assert first[1] == "1.2 / 2.4" and first[2] == pytest.approx(0.9) and first[5] == "0.05 / 0.1 ≈ noise"
    assert first[7] == pytest.approx(1.2 + 2.6 + 2.2 + 0.05 + 3.2)      # the bound of the headline
    assert first[8] == 6.0 and first[9] == 0.0
    # the lobe normalisation is its own bar, resolved
    assert bars[0]["terms"]["lobe normalisation"] == 2.6
    assert bars[0]["resolved"]["shadows"] is False and bars[0]["total"] == 6.0


def test_page_shows_the_steps_side_by_side_the_links_and_the_chart(tmp_path):
    sc = _scene()
    ctx = ladder_context(sc, type("L", (), {"xyz": lambda self, rel: None})())
    assert [c["title"] for c in ctx["cards"]] == ["model", "brdf", "lights", "fog", "shadows",
                                                  "global (headline reference)"]
    assert ctx["cards"][3]["subtitle"] == "not rendered: the same image as lights (scene has no fog)"
    assert [r[:3] for r in ctx["links"]][2] == ["shadows", "lights → shadows", "fog"]
    page = build_page({"schema_version": 2, "provenance": {}, "settings": {}, "scenes": [sc]}, tmp_path)
    assert "Effect ladder and error budget" in page
    assert "the error budget of 2 variants as stacked bars" in page
    assert page.count("lobe normalisation") >= 2                         # links table and budget table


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


def test_the_summary_table_names_the_default_variant_s_largest_effect(tmp_path):
    from compare.report.budget_section import largest_effect
    sc = _scene()
    dflt = next(v for v in sc["variants"] if v["id"] == "gouraud-linear-blinn-t8")
    assert largest_effect(sc, dflt) == "interreflection 3.2"           # of 1.2, 2.6, 2.2, 0.05, 3.2
    assert largest_effect(sc, None) is None
    page = build_page({"schema_version": 2, "provenance": {}, "settings": {}, "scenes": [sc]}, tmp_path)
    assert "interreflection 3.2" in page
