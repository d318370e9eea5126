"""Adaptive passes (samples where the noise is): allocation, unbiasedness, the budget, and the
pixel renderer against stock ``mi.render``.

The statistical tests use a stand-in renderer whose samples are skewed like a path tracer's
(fireflies): each sample is base·X with X ~ Gamma(k, 1/k) (mean 1, relative variance 1/k), so
the sum of s samples of a pixel is base·Gamma(s·k, 1/k) exactly, drawn in one call.
"""

from __future__ import annotations

import numpy as np
import pytest

from compare.core.result import NoiseFloor
from compare.reference.adaptive import (
    MIN_GAIN,
    MIN_GAIN_SLOTS,
    allocate_extra,
    expected_gain,
    slot_order,
    tile_p95,
)
from compare.reference.passes import run_passes


class GammaRenderer:
    """Stand-in renderer: per-pixel shape ``k`` (H, W) (small k: a noisy pixel), base 0.4 grey
    (one draw for the three channels: luminance noise); a simulated clock advances ``rate`` s
    per pixel-sample."""

    def __init__(self, k: np.ndarray, rate: float = 1e-7):
        self.k = k
        self.base = 0.4
        self.now = 0.0
        self.rate = rate
        self.samples = 0

    def clock(self) -> float:
        return self.now

    def film(self, n: int, seed: int) -> np.ndarray:
        g = np.random.default_rng(seed)
        draw = g.gamma(n * self.k, 1.0 / self.k) / n
        self.now += self.rate * n * self.k.size
        self.samples += n * self.k.size
        return np.repeat(self.base * draw[..., None], 3, axis=-1).astype(np.float32)

    def pixels(self, pixels: np.ndarray, spp: int, seed: int):
        g = np.random.default_rng(seed)
        p = self.k.size
        k = self.k.ravel()[pixels]
        draws = self.base * g.gamma(spp * k, 1.0 / k)
        sums = np.repeat(np.bincount(pixels, draws, p)[:, None], 3, axis=-1)
        self.now += self.rate * spp * len(pixels)
        self.samples += spp * len(pixels)
        return sums, np.bincount(pixels, minlength=p).astype(np.float64) * spp


def _k_map(size: int = 32) -> np.ndarray:
    """A quarter of the image 64x noisier than the rest (relative variance 1/100 vs 1/6400 per
    sample: about 200 and 3 spp per half reach p95 ΔE00 0.5 on this grey)."""
    k = np.full((size, size), 6400.0)
    k[: size // 2, : size // 2] = 100.0
    return k


def _run(r: GammaRenderer, adaptive: bool, seed: int, **kw):
    args = {"mask": None, "to_xyz": lambda f: f, "seed": seed, "noise_target_p95": 0.5,
            "max_spp": None, "max_time_s": None, "accumulate": True, "chunk_spp": 64,
            "render_pixels": r.pixels if adaptive else None, "clock": r.clock}
    args.update(kw)
    return run_passes(r.film, **args)


def test_allocation_goes_to_the_noisy_tiles_in_proportion_to_need():
    counts = np.full((16, 16), 64)
    de = np.full((16, 16), 0.3)               # below the target 0.5: nothing more
    de[:8, :8] = 1.0                          # (1/0.5)^2 = 4x the samples: +3n, capped at +3n
    de[8:, 8:] = 0.7                          # (0.7/0.5)^2·1.2 = 2.35x: +1.35n, rounded up to 16s
    extra = allocate_extra(counts, de, None, 0.5, tile=8, step=16)
    assert (extra[8:, :8] == 0).all() and (extra[:8, 8:] == 0).all()
    assert (extra[:8, :8] == 192).all()
    assert (extra[8:, 8:] == 16 * np.ceil(64 * (0.7 / 0.5) ** 2 * 1.2 / 16 - 4)).all()
    # A budget too small for both: the noisiest tile is brought down first.
    small = allocate_extra(counts, de, None, 0.5, tile=8, step=16, budget=64 * 64)
    assert small[:8, :8].min() > 0 and small[8:, 8:].max() == 0 and small.sum() <= 64 * 64
    # Rounds: every noisy pixel's first slot comes before any pixel's second.
    order = slot_order(extra, 16)
    assert len(order) == extra.sum() // 16
    first = order[: np.count_nonzero(extra)]
    assert len(set(first.tolist())) == len(first)


def test_expected_gain_of_even_and_uneven_noise():
    # Even noise: every tile needs what the image needs, gain 1 (plain passes are kept). A
    # quarter at ΔE 2, the rest at 0.25, target 0.5: plain needs n·16 everywhere, the tiles
    # 0.25·16n + 0.75·n: gain 16 / 4.75 = 3.37.
    counts = np.full((16, 16), 64)
    assert expected_gain(counts, np.full((16, 16), 2.0), None, 0.5, tile=8) == pytest.approx(1.0)
    de = np.full((16, 16), 0.25)
    de[:8, :8] = 2.0
    g = expected_gain(counts, de, None, 0.5, tile=8)
    assert g == pytest.approx(16 / 4.75) and g >= MIN_GAIN


def test_the_gate_asks_less_where_plain_passes_are_slots_of_the_same_kernel(monkeypatch):
    # A predicted gain between the two thresholds: plain where the plain passes are mi.render
    # calls (their large stratified sets sample a smooth integrand better than 16-spp slots),
    # adaptive where they are slots of the same kernel (the same samples, allocated by need).
    from compare.reference import passes
    st = passes._State(slot_kernel=True)
    st.sums = passes.HalfSums.empty((16, 16, 3))
    st.noise = NoiseFloor(1.0, 1.0, np.ones((16, 16), np.float32))
    gain = 0.5 * (MIN_GAIN + MIN_GAIN_SLOTS)
    monkeypatch.setattr(passes, "expected_gain", lambda *a, **k: gain)
    assert MIN_GAIN_SLOTS < gain < MIN_GAIN
    assert passes._adaptive_pays(st, None, 0.5, 8, None, slots=True)
    assert not passes._adaptive_pays(st, None, 0.5, 8, None, slots=False)


def test_tile_p95_ignores_uncovered_and_nonfinite_pixels():
    de = np.arange(64, dtype=float).reshape(8, 8)
    mask = np.zeros((8, 8), bool)
    mask[:4, :4] = True
    de[0, 0] = np.nan
    q = tile_p95(de, mask, tile=4)
    assert q[0, 0] == pytest.approx(np.percentile(de[:4, :4].ravel()[1:], 95))
    assert np.isnan(q[1, 1]) and np.isnan(q[0, 1])


def test_adaptive_passes_spend_samples_where_the_noise_is_and_reach_the_target_sooner():
    # The same stand-in, plain vs adaptive, until p95 <= 0.5: the plain passes render every
    # pixel at the count the noisy quarter needs (n), the adaptive ones leave the clean three
    # quarters at the 16-spp pilot, which already meets the target there: samples in the ratio
    # (0.25·n + 0.75·16) / n, 0.44 at n = 64; the bound 0.5 allows for the passes' rounding.
    plain, adapt = GammaRenderer(_k_map()), GammaRenderer(_k_map())
    rp, ra = _run(plain, False, 1), _run(adapt, True, 1)
    assert rp.stop_reason.startswith("noise target") and ra.stop_reason.startswith("noise target")
    m = ra.spp_map
    assert m[:16, :16].mean() > 3 * m[16:, 16:].mean()
    assert adapt.samples < 0.5 * plain.samples, (adapt.samples, plain.samples)
    assert any(p.kind == "adaptive" for p in ra.passes)


def test_adaptive_estimate_is_unbiased():
    # 48 independent adaptive renders of a stand-in whose noisy quarter is strongly skewed
    # (Gamma shape 1 per sample: fireflies), capped at 1024 spp: the per-pixel mean with its own
    # count, averaged over the quarter, must match the true value 0.4 within 4 standard errors
    # (SE from the spread of the 48 renders' averages, about 0.05 %; 4 SE: a false alarm rate
    # of 6e-5). That quarter is where an allocation driven by a pixel's own samples would give
    # fireflies more samples and dilute them (a bias); the same check against the plain
    # estimator gives its reference spread.
    k = np.full((16, 16), 6400.0)
    k[:8, :8] = 1.0
    rel = {True: [], False: []}
    for seed in range(48):
        for adaptive in (True, False):
            res = _run(GammaRenderer(k), adaptive, seed, max_spp=1024)
            est = 0.5 * (res.half_a + res.half_b)
            rel[adaptive].append(est[:8, :8].mean() / 0.4 - 1)
            if adaptive:
                assert res.spp_map[:8, :8].min() > res.spp_map[8:, 8:].max()
    for adaptive, values in rel.items():
        v = np.array(values)
        se = v.std(ddof=1) / np.sqrt(len(v))
        assert abs(v.mean()) < 4 * se, (adaptive, v.mean(), se)


def test_slots_only_renders_every_pass_on_the_pixel_renderer_and_stays_unbiased():
    # With slots_only the pilot and the plain passes are pixel-renderer slots too (mi.render's
    # film is never asked for), every pass adds to each pixel's own mean: over 24 renders the
    # noisy quarter's estimate is within 4 standard errors of the truth (as the test above).
    k = np.full((16, 16), 6400.0)
    k[:8, :8] = 1.0
    rel = []
    for seed in range(24):
        r = GammaRenderer(k)
        res = run_passes(_no_film, mask=np.ones((16, 16), bool), to_xyz=lambda f: f[..., :3], seed=seed,
                         noise_target_p95=0.5, max_spp=1024, max_time_s=None, accumulate=True,
                         render_pixels=_with_alpha(r), slots_only=True, clock=r.clock)
        assert all(p.slots for p in res.passes) and res.passes[0].kind == "fresh"
        est = 0.5 * (res.half_a + res.half_b)
        rel.append(est[:8, :8, :3].mean() / 0.4 - 1)
    v = np.array(rel)
    assert abs(v.mean()) < 4 * v.std(ddof=1) / np.sqrt(len(v)), (v.mean(), v.std(ddof=1))


def test_slots_only_without_a_noise_target_fills_its_time_budget():
    # No target, a 20-s budget: the plain slot passes grow until the budget ends them (the
    # simulated clock is exact, so the render ends within 2 % of it and uses at least 90 %).
    r = GammaRenderer(_k_map(64), rate=2e-6)
    res = run_passes(_no_film, mask=np.ones((64, 64), bool), to_xyz=lambda f: f[..., :3], seed=1,
                     noise_target_p95=None, max_spp=None, max_time_s=20.0, accumulate=True,
                     render_pixels=_with_alpha(r), slots_only=True, clock=r.clock)
    assert res.stop_reason.startswith("time budget 20 s"), res.stop_reason
    assert 0.9 * 20 <= r.now <= 20.0 * 1.02, r.now
    assert all(p.slots and p.kind in ("fresh", "add") for p in res.passes)


def _no_film(n, seed):
    raise AssertionError("slots_only rendered a whole film")


def _with_alpha(r: GammaRenderer):
    """The stand-in's pixel renderer with the film's alpha channel added to its (P, 3) sums
    (every sample covers its pixel)."""
    def render_pixels(pixels, spp, seed):
        sums, counts = r.pixels(pixels, spp, seed)
        return np.concatenate([sums, counts[:, None]], axis=1), counts
    return render_pixels


def test_adaptive_budget_holds_and_the_reason_says_so():
    # Target out of reach: adaptive passes fill the budget and end within it (the simulated
    # clock is exact for this renderer, so the only slack is the prediction of a call pair).
    r = GammaRenderer(_k_map(64), rate=2e-6)
    res = _run(r, True, 1, noise_target_p95=1e-3, max_time_s=20.0)
    assert res.stop_reason.startswith("time budget 20 s")
    assert 0.75 * 20 <= r.now <= 20.0 * 1.02, (r.now, res.stop_reason)


def test_a_slot_pass_cut_by_the_budget_spends_the_time_left_on_part_of_its_next_pair(monkeypatch):
    # Call pairs of 2^21 pixel-samples per half that take 4 s each against a 30-s budget, on a
    # machine that gets 1.5x slower at 8 s, after the pass was planned: the pass no longer fits,
    # and its whole pairs would leave up to a pair's time unused; the pair that does not fit is
    # rendered in part (as many slots as the rate measured in the pass says the time left
    # holds), so the render ends within 10 % of the budget and the stop reason says so. With
    # the partial pair disabled the same render ends 4 s earlier (at 26.0 s, against 29.6).
    from compare.reference import passes

    class Slowing(GammaRenderer):
        def pixels(self, pixels, spp, seed):
            if self.now >= 8.0:
                self.rate = base_rate * 1.5
            return super().pixels(pixels, spp, seed)

    base_rate = 4.0 / (2 * passes.ADAPTIVE_CALL_SAMPLES)

    def run():
        r = Slowing(_k_map(64), rate=base_rate)
        res = _run(r, True, 1, noise_target_p95=1e-3, max_time_s=30.0)
        return r.now, res.stop_reason
    now, reason = run()
    assert 0.9 * 30 <= now <= 30.0 * 1.02 and "of the next" in reason, (now, reason)
    monkeypatch.setattr(passes, "MIN_PARTIAL_CALL_SAMPLES", 1 << 40)
    now_whole, _ = run()
    assert now_whole < now - 2.0, (now_whole, now)


# ------------------------------------------------------------------- the pixel renderer, Mitsuba

def _suite_scene(name: str, width: int, height: int):
    import dataclasses
    from pathlib import Path

    from compare.scene.load import load_scene
    sc = load_scene(Path(__file__).resolve().parents[1] / "scenes" / f"{name}.toml")
    return dataclasses.replace(sc, image=dataclasses.replace(sc.image, width=width, height=height))


def _small_cornell(px: int):
    return _suite_scene("cornell_box", px, px)


def _loaded(sc, step: str = "global"):
    """Mitsuba (in the selected variant), ``sc``'s step loaded as a Mitsuba scene, and its
    pixel renderer."""
    import mitsuba as mi

    from compare.reference import VariantSelector
    from compare.reference.pixel_render import make_pixel_renderer
    from compare.reference.steps import plan_step
    from compare.reference.translate import build_scene_dict
    mi.set_variant(VariantSelector().choice().variant)
    mscene = mi.load_dict(build_scene_dict(mi, plan_step(sc, step), 16))
    return mi, mscene, make_pixel_renderer(mi, mscene)


@pytest.mark.reference
def test_pixel_renderer_agrees_with_stock_mitsuba_render():
    # The same loaded cornell_box (path, multijitter) at 16 px: 8 calls of 64 spp through
    # mi.render and 8 through the pixel renderer (every pixel one slot of 64 spp). The image
    # means of X, Y, Z and alpha must agree within 4 standard errors of their difference (SE
    # from the spread of the 8 calls of each). Per-pixel counts are what was asked.
    mi, mscene, render_pixels = _loaded(_small_cornell(16))
    assert "path" in str(mscene.integrator()).lower()
    every = np.arange(16 * 16)
    stock = np.array([np.array(mi.render(mscene, spp=64, seed=s))[..., :4].reshape(-1, 4).mean(0)
                      for s in range(8)])
    mine = []
    for s in range(8):
        sums, counts = render_pixels(every, 64, 100 + s)
        assert (counts == 64).all()
        mine.append((sums / counts[:, None]).mean(0))
    mine = np.array(mine)
    se = np.sqrt(stock.var(0, ddof=1) / 8 + mine.var(0, ddof=1) / 8)
    assert (np.abs(stock.mean(0) - mine.mean(0)) < 4 * se + 1e-7).all(), (stock.mean(0), mine.mean(0), se)
    # a pixel listed twice gets twice the samples, the others none
    sums, counts = render_pixels(np.array([3, 3, 7]), 16, 5)
    assert counts[3] == 32 and counts[7] == 16 and counts.sum() == 48 and (sums[counts == 0] == 0).all()


@pytest.mark.reference
def test_pixel_renderer_samples_as_stock_render_does():
    # A freshly loaded cornell_box at 24 px, the pixel renderer called first (it must set the
    # sampler up itself, not inherit what an earlier mi.render left): over 8 seeds, every pixel
    # one 16-spp slot, the per-pixel variance of Y must match mi.render's at 16 spp (the same
    # randomised point sets, stratified within each pixel, independent across seeds). Measured
    # 1.10x; with each lane left as sample 0 of a sequence of its own, 0.33x (renders correlated
    # across seeds: two halves would under-state their noise). Bounds 0.75–1.35: the ratio of
    # two 576-pixel means of 8-sample variances of correlated pixels, about ±10 % at 2σ.
    mi, mscene, render_pixels = _loaded(_small_cornell(24))
    every = np.arange(24 * 24)
    mine = []
    for s in range(8):
        sums, counts = render_pixels(every, 16, 100 + s)
        mine.append(sums[:, 1] / counts)
    mine = np.array(mine)
    stock = np.array([np.array(mi.render(mscene, spp=16, seed=s))[..., 1].ravel() for s in range(8)])
    ratio = mine.var(0, ddof=1).mean() / stock.var(0, ddof=1).mean()
    assert 0.75 < ratio < 1.35, ratio


@pytest.mark.reference
@pytest.mark.parametrize("name, step", [("cornell_box", "global"), ("fog_exp", "scattering")])
def test_pixel_renderer_calls_of_any_size_and_seed_share_one_kernel(name, step):
    # After one call, calls of other sizes and seeds compile nothing: one kernel serves a whole
    # render. A literal seed, a pixel buffer at another alignment, or a constant of the call's
    # width inside the integrator (dr.mean over a Spectrum) would each compile a new one, 2–3 s
    # of a 15-s budget here.
    import drjit as dr

    _, _, render_pixels = _loaded(_suite_scene(name, 16, 12), step)
    render_pixels(np.arange(16 * 12), 16, 1)
    with dr.scoped_set_flag(dr.JitFlag.KernelHistory, True):
        dr.kernel_history()
        for n, seed in ((16 * 12, 7), (101, 8), (3 * 16 * 12 + 13, 9)):
            render_pixels(np.arange(n) % (16 * 12), 16, seed)
        compiled = [k for k in dr.kernel_history()
                    if not k.get("cache_hit") and k.get("operation_count", 0) > 1000]
    assert compiled == [], [(k.get("size"), k.get("operation_count")) for k in compiled]


@pytest.mark.reference
def test_a_path_traced_reference_records_its_sample_count_map():
    # Capped by spp, not by the clock: whether a pass goes adaptive then depends on the noise
    # only (under a time budget the gate also weighs the slot kernel's compilation, which a
    # cold kernel cache makes longer than a 4-s budget can repay).
    from compare.reference import VariantSelector, render_reference
    r = render_reference(_small_cornell(24), selector=VariantSelector(), cache=False,
                         noise_target_p95=0.5, spp=512)
    m = np.asarray(r.extras["spp_map"])
    assert m.shape == (24, 24) and m.min() >= 32
    kinds = [p["kind"] for p in r.extras["passes"]]
    assert kinds[0] == "fresh" and "adaptive" in kinds
    assert m.min() < m.max()                    # the map is per pixel, not one count
    assert r.spp == 2 * round(m.mean() / 2)


@pytest.mark.reference
def test_a_small_path_traced_reference_keeps_its_time_budget():
    from compare.reference import VariantSelector, render_reference
    r = render_reference(_small_cornell(24), selector=VariantSelector(), cache=False,
                         noise_target_p95=0.5, max_time_s=4.0)
    assert r.wall_s <= 4.0 * 1.1, (r.wall_s, r.extras["stop_reason"], r.extras["pass_times_s"])


@pytest.mark.reference
def test_a_fixed_spp_render_after_the_headline_compiles_nothing():
    # The report's convergence levels are fixed-spp renders of a scene whose headline has just
    # rendered: on the pixel renderer too, they reuse its kernel (a scene loaded again after the
    # first is freed has the same kernel), where mi.render's kernel for their count would compile
    # for 1.5–3 s each on a cold cache. Kernel compilation under 0.2 s: Dr.Jit's few small
    # kernels of the noise statistic and compositing, not the integrator's.
    from compare.reference import VariantSelector, render_reference
    sc = _small_cornell(24)
    render_reference(sc, selector=VariantSelector(), cache=False, noise_target_p95=0.5, max_time_s=3.0)
    level = render_reference(sc, selector=VariantSelector(), cache=False, spp=32, seed=5)
    assert level.extras["passes"][0]["slots"]
    assert level.extras["compile_s"] < 0.2, level.extras["compile_s"]
