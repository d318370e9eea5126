"""The stability study: its statistics, its verdicts and the command."""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest

from compare.cli import main
from compare.core.records import GLCheck, HeuristicCheck, PairStats, ReferenceCheck, to_json
from compare.stability.cases import CASES, get_case
from compare.stability.study import (
    F32_DE,
    convergence_slope,
    nonfinite_pixels,
    pair_stats,
    run_case,
    run_stability,
    verdict,
)


def _case(**fields):
    """A loaded case's record in its JSON form, as ``verdict`` reads it from ``stability.json``."""
    rec = {"loaded": True, "load_error": None, "perturbation_load_error": None, "heuristic": {},
           "gl": GLCheck(outcome="not_run"), "reference": ReferenceCheck(outcome="not_run"), **fields}
    return to_json(rec)


def _result(xyz, oid=None):
    xyz = np.asarray(xyz, np.float32)
    oid = np.zeros(xyz.shape[:2], np.int32) if oid is None else oid
    return SimpleNamespace(xyz=xyz, framebuffer=xyz, object_id=oid)


def test_slope_of_monte_carlo_noise_is_minus_half():
    spp = [4, 16, 64, 256]
    assert convergence_slope(spp, [0.8 * s ** -0.5 for s in spp]) == pytest.approx(-0.5, abs=1e-12)
    assert convergence_slope(spp, [0.0] * 4) is None                  # noise-free: no slope


def test_pair_stats_identity_and_coverage(rng):
    xyz = rng.uniform(0.05, 0.9, (8, 8, 3))
    a = _result(xyz)
    s = pair_stats(a, a)
    assert s.max == 0.0 and s.coverage_changed == 0                # ΔE(x, x) = 0
    oid = np.zeros((8, 8), np.int32)
    oid[0, 0] = -1
    xyz2 = xyz.copy()
    xyz2[0, 0] = 0.0
    xyz2[1, 1, 0] = np.nan
    s = pair_stats(a, _result(xyz2, oid))
    # the coverage flip and the NaN pixel are excluded and counted, nothing else differs
    assert s.coverage_changed == 1 and s.nonfinite_excluded == 1 and s.max == 0.0
    assert nonfinite_pixels(_result(xyz2)) == 1


def test_nonfinite_pixels_make_a_case_unstable():
    case = get_case("baseline")
    h = HeuristicCheck(nonfinite_f32=3, f32_vs_f64=PairStats(max=0.0), perturbation=PairStats(max=0.0))
    v, reason = verdict(case, _case(heuristic={"gouraud": h}, reference=ReferenceCheck(outcome="unavailable", reason="x")))
    assert v == "unstable" and reason.startswith("3 non-finite pixels")


def test_invalid_input_accepted_is_flagged():
    v, reason = verdict(get_case("invalid_nan_colour"), _case())
    assert v == "unstable" and "accepted" in reason


def test_slow_reference_convergence_is_flagged():
    h = HeuristicCheck(f32_vs_f64=PairStats(max=0.0), perturbation=PairStats(max=0.0))
    v, reason = verdict(get_case("baseline"), _case(heuristic={"phong": h}, reference=ReferenceCheck(slope=-0.1)))
    assert v == "unstable" and "spp^-0.10" in reason


def test_every_valid_case_renders_finite_heuristic_images():
    """For valid input the non-finite count must be 0, in float32 and float64 (docs/stability.md)."""
    study = run_stability([c.name for c in CASES], spp=(), shadings=("flat", "gouraud", "phong"))
    for c in study["cases"]:
        if not c["loaded"]:
            assert get_case(c["name"]).expect_valid is not True, c["reason"]
            continue
        for shading, h in c["heuristic"].items():
            assert h["outcome"] == "ok", (c["name"], shading, h)
            assert h["nonfinite_f32"] == 0 and h["nonfinite_f64"] == 0, (c["name"], shading)


def test_control_case_is_stable_and_precise():
    rec = run_case({"name": "baseline", "spp": (), "seed": 0, "shadings": ("gouraud", "phong")})
    assert rec["verdict"] == "stable", rec["reason"]
    for h in rec["heuristic"].values():
        # float32 rounding (eps 6e-8) must stay far below the study's own threshold
        assert h["f32_vs_f64"]["max"] < F32_DE / 10


def test_scale_cases_match_their_control():
    """Scaling every length by s and k2 by 1/s² leaves the image unchanged (analytic identity)."""
    for name in ("scale_1e-4", "scale_1e4"):
        rec = run_case({"name": name, "spp": (), "seed": 0, "shadings": ("gouraud", "phong")})
        for h in rec["heuristic"].values():
            # float32 framebuffer: relative rounding 6e-8 -> ΔE00 ~1e-5; 1e-3 leaves margin for the
            # 1e4 range of the coordinates in float64 intermediates
            assert h["vs_control"]["max"] < 1e-3
            assert h["vs_control"]["coverage_changed"] == 0


def test_command_writes_json_markdown_html(tmp_path, capsys):
    out = tmp_path / "stab"
    rc = main(["stability", "--no-reference", "--case", "baseline", "--case", "invalid_spot_cutoff_120",
               "--out", str(out)])
    assert rc == 0
    data = json.loads((out / "stability.json").read_text())
    assert [c["name"] for c in data["cases"]] == ["baseline", "invalid_spot_cutoff_120"]
    assert data["cases"][1]["verdict"] == "rejected (invalid input)"
    assert "spot_cutoff_deg" in data["cases"][1]["reason"]
    md = (out / "stability.md").read_text()
    assert "| baseline | stable |" in md
    page = (out / "index.html").read_text()
    assert "<table class=\"stability\">" in page and page.count("<tr>") == 3        # header + 2 cases
    # the file reads back typed, and as the same JSON
    from compare.core.records import StabilityCaseRecord, StabilityStudyRecord, from_json, to_json
    study = from_json(StabilityStudyRecord, data)
    assert isinstance(study.cases[1], StabilityCaseRecord) and study.cases[1].verdict == "rejected (invalid input)"
    assert to_json(study) == data


def test_command_rejects_bad_arguments(tmp_path, capsys):
    assert main(["stability", "--no-reference", "--case", "nope", "--out", str(tmp_path)]) == 2
    assert "valid cases" in capsys.readouterr().err
    assert main(["stability", "--spp", "16", "4", "--case", "baseline", "--out", str(tmp_path)]) == 2


@pytest.mark.reference
def test_reference_converges_on_the_control_case(tmp_path):
    rec = run_case({"name": "baseline", "spp": (4, 16, 64), "seed": 0, "shadings": ("gouraud",),
                    "cache": False, "cache_dir": str(tmp_path)})
    ref = rec["reference"]
    assert ref["outcome"] == "ok", ref["reason"]        # Mitsuba is a hard dependency
    assert ref["nonfinite"] == 0
    # Monte Carlo: -1/2; a stratified/low-discrepancy sampler converges faster, never slower
    assert ref["slope"] is None or ref["slope"] < -0.35


#: Cases where Mesa and the heuristic renderer legitimately part: a singular input (d = 0), a knife
#: edge (the empty cone of cutoff 0, decided by rounding) and zero vertex normals (see docs/stability.md).
MESA_KNIFE_EDGES = {"point_light_on_surface", "spot_cutoff_0", "degenerate_mesh",
                    # Mesa interpolates a sliver's colours with float weights E / area, area ≈ 0
                    # (its UNORM framebuffer clamps the ±1e3 results); the heuristic renderer
                    # uses the snapped triangle's weights there (docs/stability.md)
                    "collinear_slivers"}


@pytest.mark.gl
def test_mesa_agrees_with_the_heuristic_on_stiff_cases():
    from compare.stability.study import MESA_DE
    names = [c.name for c in CASES if c.expect_valid is not False and c.name not in MESA_KNIFE_EDGES]
    study = run_stability(names, spp=(), shadings=("gouraud",))
    for c in study["cases"]:
        gl = c["gl"]
        assert gl["outcome"] == "ok", gl["reason"]          # the gl marker checked OSMesa works
        assert gl["nonfinite"] == 0, c["name"]
        # the oracle tolerance of an 8-bit step (~0.4 ΔE00) is met with a wide margin on these
        assert gl["vs_heuristic"]["max"] < MESA_DE, (c["name"], gl["vs_heuristic"])


def _quick(name):
    return run_case({"name": name, "spp": (), "seed": 0, "shadings": ("gouraud", "phong"), "gl": False})


def test_collinear_slivers_give_a_bounded_framebuffer():
    """Before: float barycentrics E / area with area ≈ 0 gave a clamped framebuffer from -2452 to 95.
    The exactly collinear faces are dropped (counted); the slivers' pixels use the snapped
    triangle's weights, so every colour is a convex combination of clamped vertex colours."""
    from compare.stability.study import FB_ROUNDING
    rec = _quick("collinear_slivers")
    assert rec["verdict"] == "stable", rec["reason"]
    assert rec["dropped_faces"] == 60 and "60 zero-area faces dropped" in rec["reason"]
    for h in rec["heuristic"].values():
        assert h["nonfinite_f32"] == h["nonfinite_f64"] == 0
        assert 0.0 <= h["framebuffer_min"] and h["framebuffer_max"] <= 1.0 + FB_ROUNDING


def test_far_spot_of_exponent_1e4_is_finite_and_precise_in_float64():
    """s^1e4 ≈ 2^-1023.75 across the floor: Dr.Jit's float64 exp2 gave -inf there (the float32 and
    float64 images then differed by 17.5 ΔE00); the true value is ~1e-308, i.e. black."""
    rec = _quick("spot_exponent_1e4_cutoff_89_999")
    assert rec["verdict"] == "stable", rec["reason"]
    for h in rec["heuristic"].values():
        assert h["nonfinite_f64"] == 0 and h["f32_vs_f64"]["max"] < F32_DE


def test_tiny_direction_renders_as_its_unit_direction():
    rec = _quick("tiny_direction")
    assert rec["verdict"] == "stable", rec["reason"]
    for h in rec["heuristic"].values():
        # the loader's power-of-two scaling is exact: the same light as the baseline's (-1, -1, -1)
        # up to the last bit of the normalisation (1e-3: 10x float32 rounding through ΔE00)
        assert h["vs_control"]["max"] < 1e-3 and h["vs_control"]["coverage_changed"] == 0


def test_bright_scene_referred_comparison_is_finite():
    """k2 = 1e-15: scene-referred C* ~ 1e7, where C*^7 overflowed float32 (NaN, uncounted)."""
    rec = _quick("bright_red_k2_1e-15")
    assert rec["verdict"] == "stable", rec["reason"]
    for h in rec["heuristic"].values():
        st = h["f32_vs_f64"]
        assert st["nonfinite_metric"] == 0 and np.isfinite(st["max"]) and st["pixels"] > 0


@pytest.mark.reference
@pytest.mark.parametrize("name", ["shadow_1e-6", "shadow_1e6"])
def test_shadowed_scene_reference_does_not_depend_on_scale(name, tmp_path):
    """The reference of the contact-shadow scene scaled by 1e-6 (1e6) against the unit scene, same
    spp and seed: before the translation rescaled the scene, 19 % of the 1e-6 scene's pixels
    differed by more than 5 ΔE00 (max 52.8; the shadow vanished)."""
    from compare.stability.study import SCALE_FRAC_ABOVE_5
    rec = run_case({"name": name, "spp": (4, 16), "seed": 0, "shadings": ("gouraud",), "gl": False,
                    "cache": False, "cache_dir": str(tmp_path)})
    vs = rec["reference_vs_control"]
    assert vs["outcome"] == "ok", vs["reason"]
    assert vs["coverage_changed"] == 0 and vs["frac_above_5"] <= SCALE_FRAC_ABOVE_5
    assert rec["verdict"] == "stable", rec["reason"]
