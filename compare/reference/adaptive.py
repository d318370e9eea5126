"""Samples where the noise is: which pixels the next adaptive pass renders, and how many times.

After the first full-frame passes, the ΔE00 map between the two independent halves
(:func:`.passes.noise_floor`) estimates each pixel's noise at its own sample count. A Monte Carlo
estimate's error falls as n^-1/2, so a tile whose noise is q at n spp per half needs about
n·(q/target)² to reach the target (the same rule as :func:`.passes.next_accumulated_count`, per
tile instead of per image). The image is cut into square tiles; each tile whose 95th percentile
of the ΔE map (over its covered pixels) is above the target gets that many more samples in every
pixel, at most ``growth``-fold its count per pass (one noisy estimate must not set a huge pass).

Why tiles and not pixels: the allocation then depends on a pixel's own samples only through one
of the tile's pixels' share of the tile's percentile, so the count a pixel gets is nearly
independent of its own estimate, and the per-pixel mean stays unbiased within what a test at a
few thousand pixels can resolve (``tests/test_reference_adaptive.py``); per-pixel allocation
from a pixel's own noise would give fireflies more samples and dilute them, a bias (Kirk and
Arvo, "Unbiased sampling techniques for image synthesis", SIGGRAPH 1991).

Both halves get the same pixels and counts, so every pixel's halves stay independent estimates
at equal count and the half-vs-half ΔE of each pixel stays an honest noise floor of that pixel's
own mean (the pooled p95 is the percentile of those per-pixel floors, each at its own count).
"""

from __future__ import annotations

import numpy as np

#: Tile side in pixels (8 px: a 256-px image has 32 x 32 tiles, each p95 taken over up to 64
#: pixels; on cornell_box at 128 px, 20 s, p95 4.86 with 8-px tiles, 5.27 with 16-px, 5.61 plain).
TILE_PX = 8
#: Most a tile's count may grow in one pass.
GROWTH = 4.0
#: Margin on the predicted need (as :func:`.passes.next_accumulated_count`).
MARGIN = 1.2


def _tiles(a: np.ndarray, tile: int, fill) -> np.ndarray:
    """(H, W) -> (TY, TX, tile·tile), padded with ``fill`` to whole tiles."""
    h, w = a.shape
    ty, tx = -(-h // tile), -(-w // tile)
    pad = np.full((ty * tile, tx * tile), fill, dtype=a.dtype)
    pad[:h, :w] = a
    return pad.reshape(ty, tile, tx, tile).transpose(0, 2, 1, 3).reshape(ty, tx, tile * tile)


def _untile(t: np.ndarray, shape: tuple[int, int], tile: int) -> np.ndarray:
    """(TY, TX) per-tile values -> (H, W) per-pixel values."""
    return np.repeat(np.repeat(t, tile, axis=0), tile, axis=1)[: shape[0], : shape[1]]


def tile_p95(de: np.ndarray, mask: np.ndarray | None, tile: int = TILE_PX) -> np.ndarray:
    """95th percentile of the ΔE00 map over each tile's covered, finite pixels.

    Parameters
    ----------
    de
        (H, W) ΔE00 between the halves (CIE 2000, display-referred, ≥ 0).
    mask
        (H, W) bool covered pixels (None or none covered: all pixels count).

    Returns
    -------
    (TY, TX) float64, NaN where a tile has no covered finite pixel.
    """
    m = np.ones(de.shape, bool) if mask is None or not mask.any() else mask.astype(bool)
    vals = np.where(m & np.isfinite(de), de.astype(np.float64), np.nan)
    t = _tiles(vals, tile, np.nan)
    out = np.full(t.shape[:2], np.nan)
    has = np.isfinite(t).any(axis=-1)
    out[has] = np.nanpercentile(t[has], 95, axis=-1)
    return out


def _tile_extra(n: np.ndarray, q: np.ndarray, level: float, step: int, growth: float,
                margin: float) -> np.ndarray:
    """(TY, TX) extra spp per half that brings tiles at count ``n`` and p95 ``q`` to ``level``."""
    noisy = np.isfinite(q) & np.isfinite(n) & (q > level)
    with np.errstate(invalid="ignore", over="ignore"):
        need = n * ((q / level) ** 2 * margin - 1.0)
        need = np.clip(need, step, np.maximum((growth - 1.0) * n, step))
    return np.where(noisy, np.ceil(need / step) * step, 0.0)


def allocate_extra(counts: np.ndarray, de: np.ndarray, mask: np.ndarray | None, target: float, *,
                   budget: float | None = None, tile: int = TILE_PX, step: int = 16,
                   cap: int | None = None, growth: float = GROWTH,
                   margin: float = MARGIN) -> np.ndarray:
    """Samples per pixel (per half) the next adaptive pass adds, constant over each tile.

    A tile at n spp per half with p95 q needs n·((q/L)²·margin − 1) more to reach the noise
    level L (Monte Carlo error ∝ n^-1/2). L is the target when the pass's ``budget`` allows
    that; otherwise the lowest level whose need fits the budget ("water filling": the
    noisiest tiles are brought down first, to a common level, which is what lowers the
    image's p95 the most for the samples spent).

    Parameters
    ----------
    counts
        (H, W) samples per pixel in each half so far.
    de, mask
        As :func:`tile_p95`.
    target
        The p95 ΔE00 to reach (> 0).
    budget
        Most pixel-samples (per half) the pass may add (None: no limit).
    step
        The extra is a multiple of this (one render slot of ``step`` spp).
    cap
        Most samples per pixel per half (None: no cap).

    Returns
    -------
    (H, W) int64 ≥ 0, between one ``step`` and (growth − 1)·n where a tile is above the level,
    rounded up to whole steps; 0 where q ≤ level, where no pixel is covered, or where the cap
    leaves no room.
    """
    q = tile_p95(de, mask, tile)
    n = _tiles(counts.astype(np.float64), tile, np.nan)
    n = np.nanmin(np.where(np.isfinite(n), n, np.inf), axis=-1)       # (TY, TX) tile's count
    n = np.where(np.isfinite(n), n, np.nan)
    size = _tiles(np.ones(counts.shape), tile, 0.0).sum(axis=-1)      # pixels per tile
    room = np.inf if cap is None else np.floor(np.maximum(cap - n, 0) / step) * step

    def extra_at(level: float) -> np.ndarray:
        return np.minimum(_tile_extra(n, q, level, step, growth, margin), room)

    extra = extra_at(target)
    if budget is not None and float((extra * size).sum()) > budget:
        lo, hi = np.log(target), np.log(max(float(np.nanmax(q)), target))
        for _ in range(40):                          # bisection on log(level): ~1e-12 relative
            mid = 0.5 * (lo + hi)
            if float((extra_at(float(np.exp(mid))) * size).sum()) > budget:
                lo = mid
            else:
                hi = mid
        extra = extra_at(float(np.exp(hi)))
    return _untile(np.nan_to_num(extra), counts.shape, tile).astype(np.int64)


def slot_order(extra: np.ndarray, step: int) -> np.ndarray:
    """The flat pixel indices of the pass's render slots (``step`` spp each), round by round.

    Round r holds every pixel whose extra is more than r steps, in raster order, so a pass cut
    short by the time budget has given each noisy tile its rounds in turn (the neediest the
    most), not all of its samples to the first tiles.

    Returns
    -------
    (extra.sum() / step,) int64 flat indices into the (H, W) image.
    """
    slots = (extra.ravel() // step).astype(np.int64)
    rounds = [np.flatnonzero(slots > r) for r in range(int(slots.max(initial=0)))]
    return np.concatenate(rounds) if rounds else np.zeros(0, np.int64)


#: Least predicted gain (:func:`expected_gain`) for a pass to go adaptive where the plain passes
#: are ``mi.render`` calls (``multijitter``): the pixel renderer's 16-spp slots are stratified
#: sets of 16 where a plain pass's calls are sets of hundreds, so on a smooth integrand the same
#: samples have more variance there (ambient_occlusion, 64x48, 256 spp per pixel: 8.2e-6 against
#: 5.1e-6), and where the noise is spread evenly adaptive passes lose. 1.1 keeps such passes plain
#: (ambient_occlusion and emissive_neighbours: predicted 1.01-1.03 at the pilot).
MIN_GAIN = 1.1
#: The same where the plain passes are slots of the same kernel (``run_passes(...,
#: slots_only=True)``, ``ldsampler``): the two allocations then render the same samples, so a
#: pass goes adaptive wherever the tiles are predicted to need no more than a plain pass. At
#: the main job's 256 px and budgets, cold: fog_exp / fog_exp2 / fog_linear p95 0.75 / 0.75 /
#: 0.79 in 15 s against 0.95 / 0.91 / 0.96 with the gate at 1.1 (which kept their second and
#: third passes plain: the 16- and 32-spp maps' predicted gain was below it), spot_light and
#: colour_material at their target in 11.9 / 12.2 s against 14.0 / 16.0 s, and the other
#: path-traced headlines unchanged.
MIN_GAIN_SLOTS = 1.0


def expected_gain(counts: np.ndarray, de: np.ndarray, mask: np.ndarray | None, target: float,
                  tile: int = TILE_PX) -> float:
    """Samples a plain pass would need to bring the image's p95 to ``target``, over what the
    tiles need, both over the covered tiles only (Monte Carlo rate n^-1/2).

    Plain: every covered tile to n̄·(p95/target)² (the image's p95 sets the count); adaptive:
    each tile to max(n_t, n_t·(q_t/target)²). Uncovered tiles are left out of both (their
    samples are cheap in a plain pass, so skipping them is no gain worth counting).

    Returns
    -------
    float ≥ 0 (NaN-free; 1.0 where nothing is covered).
    """
    q = tile_p95(de, mask, tile)
    m = np.ones(de.shape, bool) if mask is None or not mask.any() else mask.astype(bool)
    vals = de[m & np.isfinite(de)]
    n = _tiles(counts.astype(np.float64), tile, np.nan)
    n = np.nanmin(np.where(np.isfinite(n), n, np.inf), axis=-1)
    cov = np.isfinite(q) & np.isfinite(n)
    if not cov.any() or vals.size == 0:
        return 1.0
    p95 = float(np.percentile(vals, 95))
    plain = float(n[cov].mean()) * max(p95 / target, 1.0) ** 2
    tiles = float(np.maximum(n[cov], n[cov] * (q[cov] / target) ** 2).mean())
    return plain / tiles if tiles > 0 else 1.0
