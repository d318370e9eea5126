"""Variant probe, stopping rule, noise floor and cache of the reference renderer."""

from __future__ import annotations

import glob
import json
import os
import warnings

import numpy as np
import pytest

from compare.core.errors import VariantWarning
from compare.core.llvm import MIN_LLVM_MAJOR
from compare.scene.model import ImageSpec, Light, LightModel, Material, Scene, SceneObject

pytestmark = pytest.mark.reference


def small_scene(px=24, **kw):
    mat = Material(name="g", ambient=(0, 0, 0), diffuse=(0.5, 0.5, 0.5))
    return Scene(name="s", image=ImageSpec(px, px), light_model=LightModel(ambient=(0, 0, 0)),
                 lights=(Light(kind="directional", direction=(-1.0, -1.0, -1.0), specular=(0, 0, 0)),),
                 materials=(mat,), objects=(SceneObject("sphere", material="g"),), **kw)


@pytest.fixture(scope="module")
def selector():
    from compare.reference import VariantSelector
    return VariantSelector()


# ---------------------------------------------------------------------------------------- probe

def test_probe_finds_llvm_here(parts):
    from compare.reference.variant import choose_variant, run_probe
    p = run_probe()
    assert p.mitsuba_version == "3.9.1"
    if not p.llvm:
        parts.missing("reference", f"no usable LLVM on this machine: {p.detail.get('llvm')}")
    c = choose_variant(p)
    assert c.variant in ("llvm_ad_spectral", "cuda_ad_spectral") and c.warning is None
    assert p.llvm_version[0] >= MIN_LLVM_MAJOR


def test_probe_falls_back_without_llvm():
    from compare.reference.variant import VariantSelector
    env = dict(os.environ, DRJIT_LIBLLVM_PATH="/nonexistent/libLLVM.so")
    sel = VariantSelector(env=env)
    with pytest.warns(VariantWarning) as rec:
        c = sel.choice()
    assert c.variant == "scalar_spectral"
    text = str(rec[0].message)
    assert "scalar_spectral" in text and "libllvm19" in text and "DRJIT_LIBLLVM_PATH" in text
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert sel.choice() is c          # probed once, warned once


def test_probe_refuses_llvm_15_before_it_aborts():
    # LLVM 15 loads but aborts the process on the first dr.minimum kernel with drjit 1.5
    # (docs/mitsuba.md §7); the probe must refuse it by version, in its subprocess.
    libs = sorted(glob.glob("/usr/lib/*/libLLVM-15.so.1"))
    if not libs:
        pytest.skip("libLLVM-15 is not installed here")
    from compare.reference.variant import choose_variant, run_probe
    p = run_probe(dict(os.environ, DRJIT_LIBLLVM_PATH=libs[0]))
    assert not p.llvm and p.llvm_version[0] == 15
    assert "too old" in p.detail["llvm"]
    from compare.reference.variant import VariantSelector
    assert choose_variant(p).variant == "scalar_spectral"
    with pytest.warns(VariantWarning):
        VariantSelector(env=dict(os.environ, DRJIT_LIBLLVM_PATH=libs[0])).choice()


def test_prefer_unusable_variant_is_a_clear_error():
    from compare.core.errors import ReferenceUnavailableError
    from compare.reference.variant import ProbeResult, choose_variant
    p = ProbeResult(cuda=False, llvm=False, llvm_version=None, mitsuba_version="3.9.1",
                    variants=("scalar_spectral", "llvm_ad_spectral"), detail={"llvm": "missing"})
    with pytest.raises(ReferenceUnavailableError, match="missing"):
        choose_variant(p, prefer="llvm_ad_spectral")
    with pytest.raises(ReferenceUnavailableError, match="allowed"):
        choose_variant(p, prefer="scalar_rgb")


# ------------------------------------------------------------------------------ passes and noise

def test_noise_floor_of_identical_halves_is_zero(rng):
    from compare.reference.passes import noise_floor
    a = rng.uniform(0.1, 0.9, (8, 8, 3))
    nf, bad = noise_floor(a, a.copy(), None)
    assert nf.mean == 0.0 and nf.p95 == 0.0 and bad == 0


def test_noise_floor_counts_nonfinite(rng):
    from compare.reference.passes import noise_floor
    a = rng.uniform(0.1, 0.9, (8, 8, 3))
    b = a.copy()
    b[0, 0, 1] = np.nan
    nf, bad = noise_floor(a, b, np.ones((8, 8), bool))
    assert bad == 1 and np.isfinite(nf.mean)


def test_stop_rule_on_synthetic_noise(rng):
    # Synthetic renderer whose noise falls as 1/spp: the loop must stop at the first pass whose
    # p95 is below the target, and never exceed the spp budget.
    from compare.reference.passes import run_passes
    base = np.full((16, 16, 3), 0.4)
    calls = []

    def render(n, seed):
        calls.append(n)
        g = np.random.default_rng(seed)
        return base * (1 + g.normal(0, 0.5 / n, base.shape))

    r = run_passes(render, mask=None, to_xyz=lambda f: f, seed=0, noise_target_p95=0.5,
                   max_spp=1 << 20, max_time_s=None, progress=False)
    assert r.stop_reason.startswith("noise target")
    assert r.noise.p95 <= 0.5 and r.passes[-1].total_spp_per_half == r.spp_per_half
    assert all(p.p95 > 0.5 for p in r.passes[:-1])
    assert calls == [n for p in r.passes for n in (p.spp_per_half, p.spp_per_half)]
    r = run_passes(render, mask=None, to_xyz=lambda f: f, seed=0, noise_target_p95=1e-9,
                   max_spp=600, max_time_s=None, progress=False)
    assert 2 * r.spp_per_half <= 600 and r.stop_reason == "spp budget reached"


def test_accumulating_passes_on_monte_carlo_noise():
    # Synthetic Monte Carlo renderer (noise ∝ n^-1/2): accumulating passes must combine the
    # samples by count (the estimate's noise is that of the total), predict the next size from
    # the measured p95 and reach the target in few passes without exceeding the budget.
    from compare.reference.passes import run_passes
    base = np.full((32, 32, 3), 0.4)
    sizes = []

    def render(n, seed):
        sizes.append(n)
        g = np.random.default_rng(seed)
        return base * (1 + g.normal(0, 0.2 / np.sqrt(n), base.shape))

    r = run_passes(render, mask=None, to_xyz=lambda f: f, seed=3, noise_target_p95=0.5,
                   max_spp=1 << 22, max_time_s=None, progress=False, accumulate=True)
    assert r.stop_reason.startswith("noise target") and r.noise.p95 <= 0.5
    assert r.spp_per_half == sum(sizes) // 2 and len(r.passes) <= 4
    # The combined halves have the noise of the total count: relative std 0.2/sqrt(total).
    rel = (r.half_a / base - 1).std()
    assert rel == pytest.approx(0.2 / np.sqrt(r.spp_per_half), rel=0.1)   # 3072 values: ±~3 %
    r = run_passes(render, mask=None, to_xyz=lambda f: f, seed=3, noise_target_p95=1e-6,
                   max_spp=5000, max_time_s=None, progress=False, accumulate=True)
    assert 2 * r.spp_per_half <= 5000 and r.stop_reason == "spp budget reached"


def test_reference_reports_passes_and_noise(selector):
    from compare.reference import render_reference
    r = render_reference(small_scene(), selector=selector, cache=False, progress=False,
                         noise_target_p95=0.5, spp=4096)
    assert r.noise_floor.p95 <= 0.5 or r.extras["stop_reason"] == "spp budget reached"
    assert len(r.extras["pass_times_s"]) == len(r.extras["passes"]) >= 1
    assert r.spp == 2 * r.extras["passes"][-1]["total_spp_per_half"]
    # The estimate is the mean of the halves (an identity of the implementation's contract).
    np.testing.assert_allclose(r.xyz, 0.5 * (r.extras["half_a_xyz"] + r.extras["half_b_xyz"]),
                               atol=1e-6)
    assert r.object_id.dtype == np.int32 and set(np.unique(r.object_id)) == {-1, 0}
    json.dumps(r.settings)                             # JSON-serialisable, as the contract says


# ----------------------------------------------------------------------------------------- cache

def test_cache_hit_and_corruption(selector, tmp_path):
    from compare.reference import render_reference
    scene = small_scene()
    kw = {"selector": selector, "progress": False, "spp": 32, "cache_dir": tmp_path}
    r1 = render_reference(scene, **kw)
    assert r1.extras["cache"]["hit"] is False
    exrs = list(tmp_path.glob("*/image.exr"))
    assert len(exrs) == 1 and (exrs[0].parent / "entry.json").exists()
    r2 = render_reference(scene, **kw)
    assert r2.extras["cache"]["hit"] is True
    np.testing.assert_array_equal(r1.xyz, r2.xyz)
    np.testing.assert_array_equal(r1.object_id, r2.object_id)
    assert r2.noise_floor.p95 == pytest.approx(r1.noise_floor.p95)
    # A different seed is a different key.
    r3 = render_reference(scene, seed=7, **kw)
    assert r3.extras["cache"]["hit"] is False and len(list(tmp_path.glob("*/image.exr"))) == 2
    # Truncate the first entry: detected, re-rendered, never trusted.
    data = exrs[0].read_bytes()
    exrs[0].write_bytes(data[: len(data) // 2])
    r4 = render_reference(scene, **kw)
    assert r4.extras["cache"]["hit"] is False and "corrupt" in r4.extras["cache"]
    np.testing.assert_array_equal(r4.xyz, r1.xyz)        # same seed: bitwise identical render
    assert render_reference(scene, **kw).extras["cache"]["hit"] is True   # repaired
    # A sidecar that does not parse is corrupt too, and so is one that parses but is wrong.
    (exrs[0].parent / "entry.json").write_text("{not json")
    assert "corrupt" in render_reference(scene, **kw).extras["cache"]
    doc = json.loads((exrs[0].parent / "entry.json").read_text())
    (exrs[0].parent / "entry.json").write_text(json.dumps({**doc, "record": {}}))
    note = render_reference(scene, **kw).extras["cache"]
    assert "'wall_s' is a required property" in note["corrupt"]
    assert render_reference(scene, **kw).extras["cache"]["hit"] is True   # replaced


def test_no_cache_writes_nothing(selector, tmp_path):
    from compare.reference import render_reference
    render_reference(small_scene(), selector=selector, progress=False, spp=8, cache=False,
                     cache_dir=tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_cache_key_changes_with_scene():
    from dataclasses import replace

    from compare.reference.reference_cache import cache_key
    s = small_scene()
    assert cache_key({"scene": s}) == cache_key({"scene": replace(s)})
    assert cache_key({"scene": s}) != cache_key({"scene": replace(s, background=(0.0, 0.0, 0.1))})


def test_bad_arguments_are_input_errors(selector):
    from compare.core.errors import InputError
    from compare.reference import render_reference
    for kw in ({"spp": 1}, {"max_time_s": -1.0}, {"noise_target_p95": 0.0}):
        with pytest.raises(InputError):
            render_reference(small_scene(), selector=selector, cache=False, **kw)


def test_scalar_fallback_renders_correctly():
    # The fallback must give the same physics, including the Python spot plugin run per sample:
    # a white plate under a k2-only spot on its axis, E = π·Ld·cos^e(0)/h² -> Y = Kd·Ld/h².
    from compare.reference import VariantSelector, render_reference
    from compare.scene.model import Camera
    h = 2.0
    light = Light(kind="spot", position=(0.0, h, 0.0), spot_direction=(0.0, -1.0, 0.0),
                  spot_exponent=4.0, spot_cutoff_deg=60.0, attenuation=(0.0, 0.0, 1.0), specular=(0, 0, 0))
    mat = Material(name="m", ambient=(0, 0, 0), diffuse=(1.0, 1.0, 1.0))
    scene = Scene(name="s", image=ImageSpec(9, 9), light_model=LightModel(ambient=(0, 0, 0)),
                  camera=Camera(eye=(0.0, 3.0, 0.0), target=(0.0, 0.0, 0.0), up=(0.0, 0.0, -1.0),
                                fov_y_deg=10.0),
                  lights=(light,), materials=(mat,),
                  objects=(SceneObject("plane", material="m", size=(4.0, 1.0, 4.0), tessellation=1),))
    r = render_reference(scene, selector=VariantSelector(prefer="scalar_spectral"), spp=32,
                         cache=False, progress=False)
    assert r.variant == "scalar_spectral"
    # The centre pixel spans ±0.03 units: cos^5 falls by < 0.1 % there; D65 round trip 2e-4;
    # noise of a flat, white, 16-spp-per-half ldsampler pixel < 1e-3 (measured).
    assert float(r.xyz[4, 4, 1]) == pytest.approx(1.0 / h ** 2, rel=5e-3)
