"""The HTML report, rebuilt from ``summary.json`` and the EXR files alone.

:func:`write_report` reads nothing but the summary (a dict, as loaded from ``summary.json``) and
the EXR files it names (paths relative to ``out_dir``), draws the figures
(:mod:`compare.report.figures`) and writes ``index.html`` atomically
(:mod:`compare.report.html`). ``python -m compare report --rebuild DIR`` calls it on an
existing report directory.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from compare.report import figures
from compare.report.html import Raw, anchor, esc, fmt, fmt_s, img, page, table

__all__ = ["build_page", "featured_variants", "write_report"]

#: At most this many heuristic variants get image cards (the table lists all of them).
MAX_FEATURED = 8
DEFAULT_VARIANT_PREFIX = "gouraud-linear-"
MASK_ORDER = ("all", "interior", "silhouette", "background")


def _mean(v: dict, mask: str = "all") -> float | None:
    return ((v.get("stats") or {}).get(mask) or {}).get("mean")


def _finite(x) -> bool:
    return x is not None and np.isfinite(x)


def featured_variants(variants: list[dict]) -> list[dict]:
    """The variants shown as images: Pareto front (time vs mean ΔE00), the default
    (Gouraud, linear), the best and the worst, and the GL one; at most :data:`MAX_FEATURED`."""
    hv = [v for v in variants if v["renderer"] in ("heuristic", "gl") and _finite(_mean(v))]
    if not hv:
        return []
    front = figures.pareto_front([v["wall_s"] for v in hv], [_mean(v) for v in hv])
    chosen: list[dict] = []

    def add(v):
        if v not in chosen:
            chosen.append(v)
    for v in hv:
        if v["id"].startswith(DEFAULT_VARIANT_PREFIX) and v["renderer"] == "heuristic":
            add(v)
            break
    add(min(hv, key=_mean))
    for v in hv:
        if v["renderer"] == "gl":
            add(v)
    for i in front:
        add(hv[i])
    add(max(hv, key=_mean))
    return chosen[:MAX_FEATURED]


class _Loader:
    """Reads EXRs relative to the report directory, once each."""

    def __init__(self, root: Path):
        self.root = root
        self.cache: dict[str, dict[str, np.ndarray]] = {}

    def channels(self, rel: str | None) -> dict[str, np.ndarray] | None:
        from compare.errors import CacheError
        from compare.imageio import read_exr
        if not rel:
            return None
        if rel not in self.cache:
            try:
                self.cache[rel] = read_exr(self.root / rel)[0]
            except CacheError:
                self.cache[rel] = None        # a missing image becomes a note, not a crash
        return self.cache[rel]

    def xyz(self, rel: str | None) -> np.ndarray | None:
        ch = self.channels(rel)
        if ch is None or not all(c in ch for c in "XYZ"):
            return None
        return np.stack([ch["X"], ch["Y"], ch["Z"]], axis=-1)


def _nonfinite_note(a: np.ndarray) -> str:
    n = int(np.count_nonzero(~np.isfinite(a)))
    return f"; {n} non-finite pixels shown in cyan" if n else ""


def _card(title: str, subtitle: str, parts: list[tuple[str, str]]) -> str:
    inner = "".join(f'<div class="rowlabel">{esc(lbl)}</div>{tag}' for lbl, tag in parts)
    return (f'<figure class="card">{inner}<figcaption><b>{esc(title)}</b><br>{esc(subtitle)}'
            "</figcaption></figure>")


def _stats_cells(st: dict | None) -> list:
    st = st or {}
    return [st.get("mean"), st.get("median"), st.get("p95"), st.get("p99"), st.get("max"),
            st.get("frac_above_1"), st.get("frac_above_2_3")]


STAT_HEAD = ["mean", "median", "p95", "p99", "max", ">1", ">2.3"]


def _banding_text(b: dict | None) -> str:
    """The banding figures that answer "is it visible": step p95/max, banded area > 0.5, width."""
    if not b:
        return "–"
    if b.get("n_edges") == 0:
        return "no band edges"
    area = (b.get("banded_area") or {}).get("0.5")
    parts = [f"step p95 {fmt(b.get('step_p95'))}", f"max {fmt(b.get('step_max'))}",
             f"area>0.5 {fmt(area)}", f"width {fmt(b.get('band_width_px'))} px"]
    if all(b.get(k) is None for k in ("step_p95", "step_max")) and area is None:
        return "–"
    return ", ".join(parts)


def _quartiles(v: dict) -> dict:
    """``{"q25", "q75"}`` of a variant's timed calls (numpy's linear interpolation), if recorded."""
    samples = v.get("samples_s")
    if not samples:
        return {}
    q25, q75 = np.percentile(np.asarray(samples, dtype=np.float64), [25.0, 75.0])
    return {"q25": float(q25), "q75": float(q75)}


def _bar_de() -> bytes:
    return figures.colorbar_png("ΔE00 (fixed scale; cyan line: JND 2.3)", figures.DELTA_E_MAX,
                                [(figures.JND, "JND 2.3")])


def _bar_banding() -> bytes:
    return figures.colorbar_png("banding step ΔE00 (fixed scale)", figures.BANDING_MAX)


def _short(text: str, n: int = 60) -> str:
    text = " ".join(str(text).split())
    return text if len(text) <= n else text[: n - 1].rsplit(" ", 1)[0] + " …"


def colour_bars_html() -> str:
    """The two fixed-scale colour bars (ΔE00 0-10 with the JND, banding 0-2), as HTML."""
    bar_de = img(_bar_de(), "colour bar of every ΔE00 map: fixed scale 0 to 10, the just-noticeable "
                 "difference 2.3 marked", "bar", 640, 90)
    bar_band = img(_bar_banding(), "colour bar of every banding map: step ΔE00 on a fixed scale 0 to 2",
                   "bar", 640, 90)
    return f'<div class="bars">{bar_de}{bar_band}</div>'


def _scene_section(s: dict, load: _Loader, bars: str) -> tuple[str, dict]:
    name = s["name"]
    ref = s["reference"]
    variants = s["variants"]
    w, h = s["image"]["width"], s["image"]["height"]
    feats = featured_variants(variants)
    parts = [f'<h2 id="{esc(anchor(name))}">{esc(name)}</h2>',
             f'<p class="desc">{esc(s.get("description", ""))}</p>',
             f'<p class="meta">file {esc(s.get("file"))} · {w}×{h} px · reference '
             f'{esc(ref.get("variant"))}, {esc(ref.get("integrator"))}, {fmt(ref.get("spp"))} spp, '
             f'{esc(fmt_s(ref.get("wall_s")))} · noise floor ΔE00 (half vs half) mean '
             f'{esc(fmt((ref.get("noise_floor") or {}).get("mean")))}, p95 '
             f'{esc(fmt((ref.get("noise_floor") or {}).get("p95")))}</p>']
    fl = s.get("features") or {}
    def _badges(on: bool) -> str:
        return "".join(f'<span class="badge{" on" if on else ""}">{esc(k.replace("has_", "").replace("_", " "))}</span>'
                       for k, v in fl.items() if bool(v) == on) or "–"
    badges = f"uses: {_badges(True)} &nbsp; not used: {_badges(False)}"
    parts.append(f"<div>{badges}</div>")
    left = s.get("left_out") or {}
    if left:
        parts.append("<h3>Left out for this scene</h3><ul class=\"left\">" + "".join(
            f"<li><b>{esc(k)}</b>: {esc(v)}</li>" for k, v in left.items()) + "</ul>")

    # --- images: reference and featured variants ---
    parts.append("<h3>Images, ΔE00 maps and banding maps</h3>")
    cards = []
    ref_xyz = load.xyz(ref["files"].get("image"))
    if ref_xyz is not None:
        nf = load.channels(ref["files"].get("noise_floor"))
        rp = [("image", img(figures.image_png(ref_xyz), f"{name}: converged reference render",
                            "px", w, h))]
        if nf is not None and "noise_floor" in nf:
            rp.append(("noise floor ΔE00 (half vs half)",
                       img(figures.map_png(nf["noise_floor"]), f"{name}: reference noise floor map, "
                           f"ΔE00 on a fixed 0-10 scale{_nonfinite_note(nf['noise_floor'])}", "px", w, h)))
        cards.append(_card("reference", f"{fmt(ref.get('spp'))} spp · {fmt_s(ref.get('wall_s'))}", rp))
    hist_maps: dict[str, np.ndarray] = {}
    for v in feats:
        xyz = load.xyz(v["files"].get("image"))
        maps = load.channels(v["files"].get("delta_e")) or {}
        vp = []
        if xyz is not None:
            vp.append(("image", img(figures.image_png(xyz), f"{name}: {v['id']} render", "px", w, h)))
        if "delta_e" in maps:
            de = maps["delta_e"]
            hist_maps[v["id"]] = de
            vp.append(("ΔE00 (0–10)", img(figures.map_png(de), f"{name}: {v['id']} ΔE00 map against the "
                                          f"reference, fixed 0-10 scale, mean {fmt(_mean(v))}"
                                          f"{_nonfinite_note(de)}", "px", w, h)))
        if "banding" in maps:
            vp.append(("banding step ΔE00 (0–2)",
                       img(figures.map_png(maps["banding"], figures.BANDING_MAX),
                           f"{name}: {v['id']} banding map, step ΔE00 on a fixed 0-2 scale", "px", w, h)))
        cards.append(_card(v["id"], f"{v['renderer']} · {fmt_s(v.get('wall_s'))} · mean ΔE00 {fmt(_mean(v))}",
                           vp))
    parts.append(bars)
    parts.append(f'<div class="grid">{"".join(cards)}</div>')
    n_shown = len(feats)
    n_all = sum(1 for v in variants if v["renderer"] != "reference")
    if n_all > n_shown:
        parts.append(f'<p class="meta">{n_shown} of {n_all} variants shown (Pareto front, default, best, '
                     "worst); every variant's EXR files are in the report directory and in the table below.</p>")

    # --- plots ---
    plots = []
    if hist_maps:
        plots.append(img(figures.histogram_png(hist_maps), f"{name}: histograms of ΔE00 per pixel for "
                         "the variants shown above, fixed 0-10 axis, log frequency", "", 640, 400))
    pts = [{"label": v["id"], "wall_s": v["wall_s"], "error": _mean(v), **_quartiles(v),
            "group": f"{v['renderer']} {v['settings'].get('effective_shading', v['settings'].get('shading', ''))}"}
           for v in variants if v["renderer"] != "reference" and _finite(_mean(v)) and v.get("wall_s")]
    conv = [{"spp": c["spp"], "wall_s": c["wall_s"], "error": _mean(c)} for c in ref.get("convergence", [])
            if _finite(_mean(c)) and c.get("wall_s")]
    floor = None
    for v in variants:
        f = ((v.get("stats") or {}).get("all") or {}).get("noise_floor_mean")
        if f is not None:
            floor = f
            break
    if pts or conv:
        plots.append(img(figures.error_time_png(pts, conv, noise_floor=floor),
                         f"{name}: mean ΔE00 against median wall time (log axis) for {len(pts)} heuristic "
                         f"variants with their Pareto front, and the reference at {len(conv)} spp levels",
                         "", 640, 400))
    if plots:
        parts.append("<h3>Error distribution and error against run time</h3>"
                     f'<div class="plots">{"".join(plots)}</div>')

    # --- tables ---
    rows = []
    front_ids = set()
    hv = [v for v in variants if v["renderer"] != "reference" and _finite(_mean(v))]
    for i in figures.pareto_front([v["wall_s"] for v in hv], [_mean(v) for v in hv]):
        front_ids.add(hv[i]["id"])
    for v in sorted(variants, key=lambda v: (v["renderer"] == "reference", _mean(v) if _finite(_mean(v)) else 1e9)):
        sp = v.get("split") or {}
        rows.append([Raw(esc(v["id"]) + (" ★" if v["id"] in front_ids else "")), v["renderer"],
                     fmt_s(v.get("wall_s")) + (" †" if v.get("cached") else ""), fmt_s(v.get("wall_s_iqr")), fmt_s(v.get("compile_s")),
                     *_stats_cells((v.get("stats") or {}).get("all")),
                     sp.get("dL"), sp.get("dC"), sp.get("dH"), v.get("flip_mean"), _banding_text(v.get("banding"))])
    parts.append("<h3>All variants (mask: all pixels)</h3>" + table(
        ["variant", "renderer", "median time", "IQR", "compile", *STAT_HEAD, "|ΔL'|", "|ΔC'|", "|ΔH'|",
         "FLIP", "banding"], rows, left=2,
        caption="ΔE00 pooled over all pixels; ★ = on the Pareto front of time vs mean ΔE00; "
                "the split columns are the mean absolute lightness, chroma and hue terms of CIEDE2000; "
                "compile = the first call's extra time (or the renderer's own compile time); "
                "† = measured by an earlier run with identical inputs, code and machine (variant cache)."))

    for v in feats:
        st = v.get("stats") or {}
        masks = [m for m in MASK_ORDER if m in st] + sorted(m for m in st if m not in MASK_ORDER)
        objs = s.get("objects") or []

        def mask_label(m: str) -> str:
            if m.startswith("object_") and m[7:].isdigit() and int(m[7:]) < len(objs):
                return f"{m} ({objs[int(m[7:])]})"
            return m
        mrows = [[mask_label(m), (st[m] or {}).get("n"), *_stats_cells(st[m]), (st[m] or {}).get("noise_floor_mean"),
                  (st[m] or {}).get("noise_floor_p95"), (st[m] or {}).get("resolved")] for m in masks]
        parts.append(f"<details{' open' if v is feats[0] else ''}><summary>Per-mask statistics: "
                     f"{esc(v['id'])}</summary>" + table(
                         ["mask", "pixels", *STAT_HEAD, "floor mean", "floor p95", "above floor"], mrows,
                         caption="floor = ΔE00 of the reference's own noise (half of half-vs-half); "
                                 "'above floor' says whether the mean error is resolved by the reference.")
                     + "</details>")

    if ref.get("convergence"):
        crow = [[f"{c['spp']} spp", fmt_s(c.get("wall_s")), *_stats_cells((c.get("stats") or {}).get("all"))]
                for c in ref["convergence"]]
        parts.append("<h3>Reference convergence</h3>" + table(
            ["level", "wall time", *STAT_HEAD], crow,
            caption=f"ΔE00 of independent lower-spp references against the converged one "
                    f"({fmt(ref.get('spp'))} spp)."))

    enc = (s.get("encoding_study") or {}).get("encodings") or {}
    if enc:
        erow = [[k, e.get("bits"), e.get("curve"), e.get("dither"),
                 *_stats_cells((e.get("stats") or {}).get("all"))[:5], _banding_text(e.get("banding"))]
                for k, e in enc.items()]
        parts.append("<h3>Encoding study</h3>" + table(
            ["encoding", "bits", "curve", "dither", *STAT_HEAD[:5], "banding"], erow, left=4,
            caption="The converged reference stored in each framebuffer encoding and decoded again, "
                    "against itself: the error and banding that the encoding alone causes."))

    best = min(hv, key=_mean) if hv else None
    dflt = next((v for v in hv if v["id"].startswith(DEFAULT_VARIANT_PREFIX)), None)
    fastest = min(hv, key=lambda v: v["wall_s"]) if hv else None
    summary_row = {"best": best, "default": dflt, "fastest": fastest}
    return "".join(parts), summary_row


HOW_TO_READ = (
    '<p class="desc">Each scene is drawn by the heuristic OpenGL 2.1 fixed-function model (several '
    "shading, tessellation, specular and workflow variants, each timed: median of 5 runs after a "
    "warm-up) and by Mitsuba 3 in a spectral variant (the reference). Errors are CIEDE2000 colour "
    "differences per pixel (ΔE00; about 2.3 is a just-noticeable difference) of the displayed images "
    "against the converged reference. The reference's own noise (its <em>noise floor</em>) is given "
    "beside every statistic: an error below it is not resolved. The Pareto front marks the variants "
    "that no other variant beats in both time and error.</p>")


def _stop(reason: str | None) -> str:
    r = (reason or "").lower()
    return ("noise target" if r.startswith("noise") else "time budget" if r.startswith("time")
            else "spp budget" if r.startswith("spp") else "fixed spp" if r.startswith("fixed") else "–")


def build_page(summary: dict[str, Any], out_dir: Path) -> str:
    """The HTML text of ``index.html`` for ``summary`` (EXRs read relative to ``out_dir``)."""
    load = _Loader(Path(out_dir))
    prov = summary.get("provenance") or {}
    git = prov.get("git") or {}
    mach = prov.get("machine") or {}
    settings = summary.get("settings") or {}
    meta = (f"run {esc(prov.get('started_utc'))} · commit {esc((git.get('commit') or '?')[:10])}"
            f"{' (dirty)' if git.get('dirty') else ''} · {esc(mach.get('cpu'))}, {esc(mach.get('cpus'))} CPUs · "
            f"{'quick' if settings.get('quick') else 'full'} mode · total {esc(fmt_s(prov.get('wall_s')))}")
    sections, summary_rows, toc = [], [], [("summary", "Summary")]
    bars = colour_bars_html()           # the same two scales for every scene: drawn once
    for s in summary.get("scenes", []):
        body, row = _scene_section(s, load, bars)
        sections.append(body)
        toc.append((anchor(s["name"]), s["name"]))
        ref = s["reference"]
        b, d, f = row["best"], row["default"], row["fastest"]
        summary_rows.append([Raw(f'<a href="#{esc(anchor(s["name"]))}">{esc(s["name"])}</a>'),
                             Raw(f'<span class="wrap">{esc(_short(s.get("description", "")))}</span>'),
                             f"{s['image']['width']}×{s['image']['height']}", ref.get("spp"),
                             _stop(ref.get("stop_reason")),
                             (ref.get("noise_floor") or {}).get("p95"), fmt_s(ref.get("wall_s")),
                             sum(1 for v in s["variants"] if v["renderer"] != "reference"),
                             _mean(d) if d else None, Raw(f'<span class="l">{esc(b["id"])}</span>') if b else None, _mean(b) if b else None,
                             fmt_s(f["wall_s"]) if f else None])
    head = ('<h2 id="summary">Summary</h2>' + HOW_TO_READ + table(
        ["scene", "description", "size", "ref spp", "stopped by", "noise p95", "ref time", "n",
         "default", "best variant", "best", "fastest"], summary_rows, left=2, cls="summary",
        caption="Mean ΔE00 over all pixels against the converged spectral reference (default = "
                "Gouraud shading, linear workflow; best = lowest mean); n = heuristic/GL variants; "
                "noise p95 = p95 ΔE00 between two halves of the reference's samples; fastest = the "
                "fastest variant's median time."))
    pk = prov.get("packages") or {}
    foot = ("<h2 id=\"provenance\">Provenance</h2>" + table(
        ["package", "version"], [[k, v] for k, v in pk.items()], caption="installed versions")
            + f'<p class="meta">machine: {esc(mach)}; seeds: {esc(prov.get("seeds"))}; '
              f"settings: {esc(settings)}</p>")
    toc.append(("provenance", "Provenance"))
    return page("Heuristic shading vs spectral reference", meta, toc, head + "".join(sections) + foot)


def write_report(summary: dict[str, Any], out_dir: str | Path) -> Path:
    """(Re)build ``out_dir/index.html`` from ``summary`` and the EXR files under ``out_dir``.

    Returns the path of the page. The file is written atomically (a reader never sees half a page).
    """
    from compare.imageio import atomic_write_text
    out_dir = Path(out_dir)
    path = out_dir / "index.html"
    atomic_write_text(path, build_page(summary, out_dir))
    return path
