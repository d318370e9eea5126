"""The stability cases: the loader's verdict on each, and the perturbation of inputs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from compare.core.errors import InputError, SceneError
from compare.scene.load import load_scene
from compare.stability.cases import CASES, get_case, perturb_document, write_case


@pytest.mark.parametrize("case", [c for c in CASES if c.expect_valid is True], ids=lambda c: c.name)
def test_valid_cases_load(case, tmp_path):
    scene = load_scene(write_case(case, tmp_path))
    assert scene.name == case.name
    assert scene.image.width <= 48 and scene.image.height <= 48       # "each small"


@pytest.mark.parametrize("case", [c for c in CASES if c.expect_valid is False], ids=lambda c: c.name)
def test_invalid_cases_are_rejected_naming_the_key(case, tmp_path):
    with pytest.raises(SceneError) as exc:
        load_scene(write_case(case, tmp_path))
    # the message names the file and a key path (docs/design.md §3)
    assert f"{case.name}.toml" in str(exc.value)
    assert exc.value.key


def test_case_list_covers_every_named_stiff_case():
    names = {c.name for c in CASES}
    for required in ("shininess_0", "shininess_1e6", "grazing_light", "backfacing_light", "zero_half_vector",
                     "point_light_on_surface", "scale_1e-4", "scale_1e4", "degenerate_mesh", "spot_cutoff_0",
                     "spot_cutoff_90", "spot_cutoff_180", "spot_exponent_0", "spot_exponent_1e4",
                     "fog_end_equals_start", "fog_density_1e3", "overbright_100x", "negative_light_colour",
                     "near_black"):
        assert required in names


def test_unknown_case_lists_valid_names():
    with pytest.raises(InputError, match="baseline"):
        get_case("no_such_case")


def test_perturbation_is_relative_and_reproducible():
    doc = {"a": 2.0, "b": [0.0, 1.0, -3.0], "n": 40, "flag": True, "s": "x", "t": {"cut": 90.0}}
    rel = 1e-6
    p1 = perturb_document(doc, rel, np.random.default_rng(1), skip=lambda path: path[-1] == "cut")
    p2 = perturb_document(doc, rel, np.random.default_rng(1), skip=lambda path: path[-1] == "cut")
    assert p1 == p2
    # each float moves by exactly rel relative (to double rounding, 1e-15), zeros stay, ints stay
    assert math.isclose(abs(p1["a"] / 2.0 - 1.0), rel, rel_tol=1e-9)
    assert p1["b"][0] == 0.0
    assert p1["b"][1] == pytest.approx(1.0 - rel, abs=1e-15)         # 1 moves inwards
    assert math.isclose(abs(p1["b"][2] / -3.0 - 1.0), rel, rel_tol=1e-9)
    assert p1["n"] == 40 and p1["flag"] is True and p1["s"] == "x"
    assert p1["t"]["cut"] == 90.0
    assert doc["a"] == 2.0                                            # the input is not modified


def test_perturbed_cases_still_load(tmp_path):
    for case in CASES:
        if case.expect_valid is not True:
            continue
        from compare.stability.study import PERTURBATION_REL, _skip_perturbation
        doc = perturb_document(case.document, PERTURBATION_REL, np.random.default_rng(0), skip=_skip_perturbation)
        load_scene(write_case(case, tmp_path / case.name, doc))
