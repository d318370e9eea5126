"""The report's effect-ladder section: the steps' images side by side, the error budget as a
table and as a stacked bar chart (context for ``scene.html.j2``; fields: docs/report.md).

Built from the summary's ``scenes[].ladder``, ``scenes[].budget`` and ``variants[].budget`` and
the EXR files they name, like the rest of the page. The headline figures elsewhere on the page
stay against the ``global`` step; this section says how large each effect between the heuristic
and that reference is.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from compare.analysis.budget import EFFECTS
from compare.core.textfmt import fmt, fmt_s
from compare.reference.ladder import HEADLINE_STEP, STEP_NAMES
from compare.report import figures
from compare.report.html import image

#: Renderers whose variants have a budget (the heuristic and the OpenGL oracle).
BUDGET_RENDERERS = ("heuristic", "gl")


def _all(st: dict | None) -> dict:
    return ((st or {}).get("stats") or {}).get("all") or {}


def link_cell(term: dict | None) -> str:
    """``"mean / p95"`` of a link over all pixels, with ``≈ noise`` when it is not resolved."""
    if not term:
        return "–"
    a = _all(term)
    text = f"{fmt(a.get('mean'))} / {fmt(a.get('p95'))}"
    return text + (" ≈ noise" if a.get("resolved") is False else "")


def chain_links(scene: dict, variant: dict) -> list[dict]:
    """A variant's whole chain: its own heuristic → model link, then the scene's links."""
    own = variant.get("budget")
    return ([own] if own else []) + list((scene.get("budget") or {}).get("terms") or [])


def budget_rows(scene: dict) -> tuple[list[str], list[list], list[dict]]:
    """The budget table (header, rows) and the stacked-bar rows of a scene's variants.

    One column per link the scene has (heuristic → model first, with its interior mean beside
    it: the translation check reads the interior, away from silhouettes), in ladder order; then the sum
    of the links' means (the triangle bound of the headline mean), the headline mean and the
    fraction of pixels where the headline exceeds the per-pixel sum (CIEDE2000 is not a metric).
    """
    targets = [t["target"] for t in (scene.get("budget") or {}).get("terms") or []]
    columns = ["model", *targets]
    header = ["variant", EFFECTS["model"], "(interior mean)", *(EFFECTS[c] for c in columns[1:]),
              "Σ link means", "headline mean", "pixels over Σ"]
    rows, bars = [], []
    variants = [v for v in scene.get("variants", []) if v.get("renderer") in BUDGET_RENDERERS
                and v.get("budget")]
    variants.sort(key=lambda v: (_all(v).get("mean") is None, _all(v).get("mean") or 0.0))
    for v in variants:
        links = {t["target"]: t for t in chain_links(scene, v)}
        means = [_all(links.get(c)).get("mean") for c in columns]
        finite = [m for m in means if m is not None and np.isfinite(m)]
        tri = (v["budget"].get("triangle") or {})
        interior = ((v["budget"].get("stats") or {}).get("interior") or {}).get("mean")
        cells = [link_cell(links.get(c)) for c in columns]
        rows.append([v["id"], cells[0], interior, *cells[1:],
                     sum(finite) if finite else None, _all(v).get("mean"), tri.get("frac_over")])
        bars.append({"label": v["id"], "total": _all(v).get("mean"),
                     "terms": {EFFECTS[c]: _all(links.get(c)).get("mean") for c in columns},
                     "resolved": {EFFECTS[c]: _all(links.get(c)).get("resolved") for c in columns}})
    return header, rows, bars


def largest_effect(scene: dict, variant: dict | None) -> str | None:
    """``"<effect> <mean>"``: the link of ``variant``'s chain with the largest mean ΔE00 over all
    pixels (the first answer to "why does this variant differ"), or None without a budget."""
    if not variant or not variant.get("budget"):
        return None
    links = [(_all(t).get("mean"), t["effect"]) for t in chain_links(scene, variant)]
    links = [(m, e) for m, e in links if m is not None and np.isfinite(m)]
    if not links:
        return None
    m, e = max(links)
    return f"{e} {fmt(m)}"


def _headline_names(scene: dict) -> set[str]:
    """Steps whose card is the headline reference: the ladder's last step and, when that one is
    not rendered (a scene without fog), ``global`` that stands for it."""
    ladder = scene.get("ladder") or []
    if not ladder:
        return set()
    last = ladder[-1]
    return {last["name"]} | ({"global"} if last["name"] == HEADLINE_STEP and not last["rendered"] else set())


def step_cards(scene: dict, load) -> list[dict]:
    """One card per ladder step in order: its image, or what it equals and why when not rendered."""
    name = scene["name"]
    w, h = scene["image"]["width"], scene["image"]["height"]
    cards = []
    headlines = _headline_names(scene)
    for st in scene.get("ladder") or []:
        if not st["rendered"]:
            headline = ", the headline reference" if st["name"] in headlines else ""
            cards.append({"title": st["name"], "parts": [],
                          "subtitle": f"not rendered: the same image as {st['same_as']}{headline} "
                                      f"({st['reason']})"})
            continue
        xyz = load.xyz((st.get("files") or {}).get("image"))
        parts = [] if xyz is None else [("image", image(figures.image_png(xyz),
                                                        f"{name}: ladder step {st['name']}", "px", w, h))]
        nf = st.get("noise_floor") or {}
        cards.append({"title": st["name"] + (" (headline reference)" if st["name"] in headlines else ""),
                      "parts": parts,
                      "subtitle": f"{fmt(st.get('spp'))} spp · {fmt_s(st.get('wall_s'))} · noise floor p95 "
                                  f"{fmt(nf.get('p95'))}" + (" · path traced" if st.get("path_traced") else "")})
    return cards


def ladder_context(scene: dict, load) -> dict[str, Any] | None:
    """The ladder section of one scene, or None when the summary has no ladder for it."""
    if not scene.get("ladder"):
        return None
    header, rows, bars = budget_rows(scene)
    links = [[t["effect"], f"{t['source']} → {t['target']}", ", ".join(t["skipped"]) or "–",
              _all(t).get("mean"), _all(t).get("p95"), _all(t).get("noise_floor_mean"), _all(t).get("resolved")]
             for t in (scene.get("budget") or {}).get("terms") or []]
    chart = None
    if bars:
        chart = image(figures.budget_png(bars, [EFFECTS[s] for s in STEP_NAMES]),
                      f"{scene['name']}: the error budget of {len(bars)} variants as stacked bars, one "
                      "segment per effect (mean ΔE00 of each link), with the headline mean ΔE00 against "
                      "the full reference marked", "", None, None)
    return {"cards": step_cards(scene, load), "header": header, "rows": rows, "links": links,
            "chart": chart}
