"""Figures of the report, as PNG bytes (matplotlib's Agg back end; no window, no global state).

Every ΔE00 map uses the same fixed scale (0-10, the ΔE00 JND of 1 marked on the colour bar) so
that maps can be compared by eye across variants, scenes and runs; banding maps use their own
fixed 0-2 ΔE00 scale (banding steps are small: one 8-bit sRGB grey step is at most 0.40 ΔE00).
Plots share one size (:data:`FIGSIZE`) so the page lays out evenly.
"""

from __future__ import annotations

import io
from collections.abc import Sequence

import numpy as np

from compare.core.colour import NONFINITE_RGB, display_rgb8
from compare.core.imageio import png_bytes

#: Fixed ΔE00 scale of every error map and histogram.
DELTA_E_MAX = 10.0
#: Just-noticeable difference of ΔE00 marked on the scale: about 1 for hairline-separated
#: patches (Sharma, Wu & Dalal 2005; CIE 142-2001). 2.3 is ΔE*ab's (CIE 1976) JND (Sharma &
#: Trussell 1997), not ΔE00's.
JND = 1.0
#: Colour of the JND mark on bars and histograms: a green that neither the magma map nor the
#: non-finite colour (cyan, :data:`compare.core.colour.NONFINITE_RGB`) uses.
JND_COLOUR = "#22b33a"
#: Fixed scale of banding-step maps, ΔE00.
BANDING_MAX = 2.0
#: Colour map of error maps: perceptually uniform, readable in grey scale.
CMAP = "magma"
#: Colour of non-finite map pixels (they are counted in the alt text, never painted as 0).
FIGSIZE = (6.4, 4.0)
DPI = 100


#: Fixed plot margins (fractions of the figure): every plot's axes sit in the same place, and
#: no per-figure layout solve is needed (tight_layout cost ~0.2 s a figure).
MARGINS = {"left": 0.11, "right": 0.97, "bottom": 0.13, "top": 0.96}


def _figure(figsize=FIGSIZE):
    # A Figure with its own Agg canvas: no pyplot state machine, safe in any thread/process.
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    fig = Figure(figsize=figsize, dpi=DPI)
    FigureCanvasAgg(fig)
    return fig


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI)
    return buf.getvalue()


def image_png(xyz: np.ndarray) -> bytes:
    """PNG bytes of :func:`display_rgb8`."""
    return png_bytes(display_rgb8(xyz))


def map_rgb8(values: np.ndarray, vmax: float = DELTA_E_MAX, cmap: str = CMAP) -> np.ndarray:
    """(H, W) error map -> (H, W, 3) uint8 false colour on the fixed scale [0, vmax].

    Values above ``vmax`` saturate; non-finite values get :data:`NONFINITE_RGB`.
    """
    from matplotlib import colormaps
    v = np.asarray(values, dtype=np.float64)
    finite = np.isfinite(v)
    t = np.clip(np.where(finite, v, 0.0) / vmax, 0.0, 1.0)
    rgba = colormaps[cmap](t, bytes=True)
    out = np.ascontiguousarray(rgba[..., :3])
    out[~finite] = NONFINITE_RGB
    return out


def map_png(values: np.ndarray, vmax: float = DELTA_E_MAX) -> bytes:
    """PNG bytes of :func:`map_rgb8`."""
    return png_bytes(map_rgb8(values, vmax))


def colorbar_png(label: str, vmax: float, marks: Sequence[tuple[float, str]] = ()) -> bytes:
    """A horizontal colour bar of the fixed scale [0, vmax] with labelled marks (e.g. the JND)."""
    from matplotlib import colormaps
    from matplotlib.colorbar import ColorbarBase
    from matplotlib.colors import Normalize
    fig = _figure((6.4, 0.9))
    ax = fig.add_axes([0.04, 0.5, 0.92, 0.3])
    cb = ColorbarBase(ax, cmap=colormaps[CMAP], norm=Normalize(0.0, vmax), orientation="horizontal",
                      extend="max")
    cb.set_label(label, fontsize=9)
    for x, text in marks:
        ax.axvline(x, color=JND_COLOUR, lw=2)
        ax.text(x, 1.15, text, transform=ax.get_xaxis_transform(), ha="center", va="bottom",
                fontsize=8)
    return _png(fig)


def delta_e_colorbar_png() -> bytes:
    """The ΔE00 maps' colour bar (0-10) with the ΔE00 JND of 1 marked in :data:`JND_COLOUR`."""
    return colorbar_png("ΔE00 (fixed scale; green line: JND, ΔE00 = 1)", DELTA_E_MAX,
                        [(JND, "JND ΔE00 = 1")])


def histogram_png(maps: dict[str, np.ndarray], *, vmax: float = DELTA_E_MAX, bins: int = 50) -> bytes:
    """ΔE00 histograms of several maps on one fixed axis [0, vmax] (overflow in the last bin).

    The y axis is the fraction of finite pixels per bin, log scale (errors are long-tailed).
    """
    fig = _figure()
    fig.subplots_adjust(**MARGINS)
    ax = fig.add_subplot(1, 1, 1)
    edges = np.linspace(0.0, vmax, bins + 1)
    for label, m in maps.items():
        v = np.asarray(m, dtype=np.float64)
        v = v[np.isfinite(v)]
        if v.size == 0:
            continue
        h, _ = np.histogram(np.minimum(v, vmax), bins=edges)
        ax.stairs(h / v.size, edges, label=label, lw=1.4)
    ax.axvline(JND, color=JND_COLOUR, ls="--", lw=1.2)
    ax.text(JND, 0.98, " JND (ΔE00 = 1)", transform=ax.get_xaxis_transform(), va="top", fontsize=8,
            color=JND_COLOUR)
    ax.set_yscale("log")
    ax.set_xlim(0.0, vmax)
    ax.set_xlabel("ΔE00 (values ≥ 10 in the last bin)")
    ax.set_ylabel("fraction of pixels")
    # outside the axes: a legend over the bars would hide the tail it is meant to explain
    ax.legend(fontsize=6, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    fig.subplots_adjust(right=0.68)
    return _png(fig)


def pareto_front(times: Sequence[float], errors: Sequence[float]) -> list[int]:
    """Indices of the points no other point beats in both time and error, fastest first.

    A point is on the front when every faster point has a strictly larger error (ties in time
    keep the lower error). Non-finite points are ignored.
    """
    idx = [i for i in range(len(times)) if np.isfinite(times[i]) and np.isfinite(errors[i])]
    idx.sort(key=lambda i: (times[i], errors[i]))
    front, best = [], np.inf
    for i in idx:
        if errors[i] < best:
            front.append(i)
            best = errors[i]
    return front


def error_time_png(points: Sequence[dict], convergence: Sequence[dict], *, noise_floor: float | None,
                   statistic: str = "mean") -> bytes:
    """Error against median wall time (log axis) with the Pareto front and the reference curve.

    Parameters
    ----------
    points
        ``{"label", "wall_s", "error", "group", "q25", "q75"}`` per heuristic/GL variant: median
        time, its quartiles (the horizontal bar spans q25..q75; omitted when absent) and the
        error; ``group`` picks the marker colour (e.g. the shading mode).
    convergence
        ``{"spp", "wall_s", "error"}`` of the reference at increasing spp.
    noise_floor
        The converged reference's ΔE00 noise floor of this statistic (a horizontal line) or None.
    """
    fig = _figure()
    fig.subplots_adjust(**MARGINS)
    ax = fig.add_subplot(1, 1, 1)
    groups = sorted({p["group"] for p in points})
    colours = {g: f"C{i}" for i, g in enumerate(groups)}
    for g in groups:
        ps = [p for p in points if p["group"] == g]
        lo = [max(0.0, p["wall_s"] - p["q25"]) if p.get("q25") is not None else 0.0 for p in ps]
        hi = [max(0.0, p["q75"] - p["wall_s"]) if p.get("q75") is not None else 0.0 for p in ps]
        ax.errorbar([p["wall_s"] for p in ps], [p["error"] for p in ps], xerr=[lo, hi],
                    fmt="o", ms=5, color=colours[g], label=g, alpha=0.85, elinewidth=0.8)
    t = [p["wall_s"] for p in points]
    e = [p["error"] for p in points]
    front = pareto_front(t, e)
    if front:
        ax.step([t[i] for i in front], [e[i] for i in front], where="post", color="black", lw=1.2,
                label="Pareto front")
        if not (convergence and max(c["wall_s"] for c in convergence) > 5 * max(t)):
            _label_front(ax, points, front)
    if convergence:
        cs = sorted(convergence, key=lambda c: c["spp"])
        ax.plot([c["wall_s"] for c in cs], [c["error"] for c in cs], "s-", color="grey", ms=4,
                label="reference vs spp")
        for c in cs:
            ax.annotate(f"{c['spp']}", (c["wall_s"], c["error"]), fontsize=7, xytext=(3, 3),
                        textcoords="offset points", color="grey")
    if noise_floor is not None and np.isfinite(noise_floor):
        ax.axhline(noise_floor, color="grey", ls=":", lw=1, label="noise floor")
    ax.set_xscale("log")
    ax.set_xlabel("median wall time per render (s, log scale)")
    ax.set_ylabel(f"ΔE00 {statistic} (all pixels)")
    ax.set_ylim(bottom=0.0)
    ax.grid(True, which="both", alpha=0.25)
    # the reference's levels cost many times the heuristics: a panel of the heuristics alone
    # spreads them out (5x: beyond it they share under a fifth of the log axis)
    if points and convergence and max(c["wall_s"] for c in convergence) > 5 * max(t):
        fig.subplots_adjust(right=0.60)
        _heuristic_panel(fig, points, front, colours)
    ax.legend(fontsize=6, loc="best")
    return _png(fig)


def _label_front(ax, points: Sequence[dict], front: Sequence[int]) -> None:
    """Name each Pareto-front point (its variant id, small, offset so it does not hide the point)."""
    for k, i in enumerate(front):
        p = points[i]
        right = k >= len(front) / 2        # the slower half labelled leftwards, inside the axes
        # stacked upwards along the front (which falls to the right), a thin leader to each point
        ax.annotate(p.get("label", ""), (p["wall_s"], p["error"]), fontsize=6,
                    xytext=(-6 if right else 6, 10 + 9 * k), ha="right" if right else "left",
                    textcoords="offset points", color="black",
                    arrowprops={"arrowstyle": "-", "lw": 0.4, "color": "grey"})


def _heuristic_panel(fig, points: Sequence[dict], front: Sequence[int], colours: dict[str, str]) -> None:
    """The heuristic variants alone, in a panel beside the main axes, the Pareto front named:
    the reference's levels take far longer, which squashes the heuristics into one corner."""
    from matplotlib.ticker import NullFormatter
    ins = fig.add_axes([0.69, 0.14, 0.29, 0.74])
    for p in points:
        ins.plot(p["wall_s"], p["error"], "o", ms=3.5, color=colours[p["group"]], alpha=0.85)
    if front:
        ins.step([points[i]["wall_s"] for i in front], [points[i]["error"] for i in front], where="post",
                 color="black", lw=1.0)
        _label_front(ins, points, front)
    ins.set_xscale("log")
    ins.xaxis.set_minor_formatter(NullFormatter())
    ins.set_title("heuristic variants (zoom)", fontsize=8)
    ins.set_xlabel("median time (s, log)", fontsize=7)
    ins.set_ylim(bottom=0.0)
    ins.tick_params(labelsize=6)
    ins.grid(True, which="both", alpha=0.25)


#: Fixed colour of each error-budget effect (in ladder order), the same on every page: tab10's
#: ten, distinct in hue and lightness. Keys are :data:`compare.analysis.budget.EFFECTS`.
BUDGET_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
                  "#bcbd22", "#17becf")


def link_bars(rows: Sequence[dict], links: Sequence[str]) -> list[tuple[list[float], list[float], list[str]]]:
    """Where :func:`budget_links_png` draws each link's bars: side by side within each row.

    Returns
    -------
    list (one per link, in ``links`` order) of ``(y, width, hatch)`` lists: row ``i``'s bar of
    link ``j`` (of ``k``) is centred at ``i − 0.4 + (j + ½)·0.8/k``, its width the link's mean
    ΔE00, hatched ``"//"`` when not resolved. A row whose ``links`` lacks the link (not taken) or
    holds a non-finite value has no bar for it.
    """
    width = 0.8 / max(1, len(links))
    out = []
    for j, name in enumerate(links):
        ys, ws, hatches = [], [], []
        for i, r in enumerate(rows):
            v = (r.get("links") or {}).get(name)
            if v is None or not np.isfinite(v):
                continue
            ys.append(i - 0.4 + (j + 0.5) * width)
            ws.append(float(v))
            hatches.append("//" if (r.get("resolved") or {}).get(name) is False else "")
        out.append((ys, ws, hatches))
    return out


def budget_links_png(physical: Sequence[tuple[str, float | None, bool | None]], rows: Sequence[dict],
                     links: Sequence[str], labels: Sequence[str]) -> bytes:
    """The error budget of a scene as separate bars that do not add: the scene's physical links
    once, then each variant's own links side by side beside its headline with interval.

    ΔE is a distance, so the links of a chain bound the headline (triangle inequality) and partly
    cancel; drawing them side by side, each from zero, shows each effect's size without reading
    as shares of a total.

    Parameters
    ----------
    physical
        ``(effect, mean ΔE00 or None, resolved)`` of each link between ladder steps, the same for
        every variant: drawn once, in grey, in the top panel (hatched: not resolved).
    rows
        Per variant, top to bottom: ``{"label", "links": {link name: mean ΔE00}, "resolved":
        {link name: bool or None}, "total": headline mean ΔE00, "total_ci": [lo, hi] or None}``;
        a link a variant does not take is missing from its ``links`` (no bar, not a zero).
    links
        The link names in chain order (at most ``len(BUDGET_COLOURS)``: one fixed colour each).
    labels
        Their legend labels.
    """
    if len(links) > len(BUDGET_COLOURS):
        raise ValueError(f"at most {len(BUDGET_COLOURS)} links per variant, got {len(links)}")
    n, n_phys = max(1, len(rows)), len(physical)
    # 0.35 in per variant row and 0.25 in per physical link keep labels legible; a fixed band of
    # 1.3 in below holds the x label and the legend
    top_h, low_h = 0.35 + 0.25 * n_phys if n_phys else 0.0, 0.35 * n
    height = max(FIGSIZE[1], 1.6 + top_h + low_h)
    fig = _figure((FIGSIZE[0], height))
    grid = {"height_ratios": [top_h, low_h]} if n_phys else {}
    axes = fig.subplots(2 if n_phys else 1, 1, sharex=True, gridspec_kw=grid)
    fig.subplots_adjust(left=0.3, right=0.97, bottom=1.3 / height, top=1.0 - 0.3 / height, hspace=0.25)
    axes = list(np.atleast_1d(axes))
    if n_phys:
        ax = axes.pop(0)
        vals = [m if m is not None and np.isfinite(m) else 0.0 for _, m, _ in physical]
        bars = ax.barh(np.arange(n_phys), vals, height=0.6, color="#888888")
        for b, (_, _, res) in zip(bars, physical):
            b.set_hatch("//" if res is False else "")
        ax.set_yticks(np.arange(n_phys), [e for e, _, _ in physical], fontsize=7)
        ax.invert_yaxis()
        ax.set_title("the scene's physical links (every variant)", fontsize=8, loc="left")
        ax.grid(True, axis="x", alpha=0.25)
    ax = axes[0]
    width = 0.8 / max(1, len(links))
    for j, (label, (ys, ws, hatches)) in enumerate(zip(labels, link_bars(rows, links))):
        if ys:
            bars = ax.barh(ys, ws, height=width, color=BUDGET_COLOURS[j], label=label)
            for b, h in zip(bars, hatches):
                b.set_hatch(h)
    for i, r in enumerate(rows):
        t, ci = r.get("total"), r.get("total_ci")
        if t is None or not np.isfinite(t):
            continue
        err = None
        if ci and ci[0] is not None and ci[1] is not None:
            err = [[max(t - ci[0], 0.0)], [max(ci[1] - t, 0.0)]]
        ax.errorbar([t], [i], xerr=err, fmt="D", color="black", ms=4, capsize=2, lw=1,
                    label="headline (vs full reference), 95 %" if i == 0 else None)
    ax.set_yticks(np.arange(len(rows)), [str(r.get("label", "")) for r in rows], fontsize=7)
    ax.set_ylim(len(rows) - 0.5, -0.5)
    ax.set_xlim(left=0.0)
    ax.set_xlabel("ΔE00 mean per link, all pixels (links bound the headline, partly cancel;\n"
                  "hatched: within the noise floor)", fontsize=7)
    ax.grid(True, axis="x", alpha=0.25)
    fig.legend(fontsize=7, loc="lower center", ncol=2, frameon=False, bbox_to_anchor=(0.5, 0.02))
    return _png(fig)
