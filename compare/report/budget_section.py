"""The report's effect-ladder section: the steps' images side by side, the error budget's links
with a ΔE00 map each, a table and a chart that do not add what does not add (context for
``scene.html.j2``; fields: docs/report.md).

Built from the summary's ``scenes[].ladder``, ``scenes[].budget`` and each variant's
``heuristic_links`` and ``budget`` (its spectral link), and the EXR files they name, like the rest
of the page. The scene's physical links (between ladder steps) are the same for every variant and
are shown once; each variant shows only its own links (its heuristic shortcuts and its spectral
link) beside its headline ΔE00 and interval. ΔE is a distance: the links bound the headline
(triangle inequality) and partly cancel, which the section says in numbers instead of stacking.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from compare.analysis.heuristic_chain import HEURISTIC_LINKS
from compare.core.textfmt import fmt, fmt_s
from compare.reference.ladder import HEADLINE_STEP
from compare.report import figures
from compare.report.html import image

#: Renderers whose variants have a budget (the heuristic and the OpenGL oracle).
BUDGET_RENDERERS = ("heuristic", "gl")

#: The target of a variant's spectral link (its ``budget``).
SPECTRAL_TARGET = "model"


def _all(st: dict | None) -> dict:
    return ((st or {}).get("stats") or {}).get("all") or {}


def _finite(x) -> bool:
    return x is not None and np.isfinite(x)


def link_cell(term: dict | None) -> str:
    """``"mean / p95"`` of a link over all pixels, with ``≈ noise`` when it is not resolved."""
    if not term:
        return "–"
    a = _all(term)
    text = f"{fmt(a.get('mean'))} / {fmt(a.get('p95'))}"
    return text + (" ≈ noise" if a.get("resolved") is False else "")


def with_interval(term: dict | None, key: str = "mean") -> str | None:
    """``"value [lo, hi]"``: a link's statistic over all pixels and its 95 % interval (the bare
    value when the record has none)."""
    a = _all(term)
    v, ci = a.get(key), (a.get("ci95") or {}).get(key)
    if v is None:
        return None
    if not ci or ci[0] is None or ci[1] is None:
        return fmt(v)
    return f"{fmt(v)} [{fmt(ci[0])}, {fmt(ci[1])}]"


def own_links(variant: dict) -> list[dict]:
    """A variant's own links in chain order: its heuristic links, then its spectral link."""
    spectral = variant.get("budget")
    return list(variant.get("heuristic_links") or []) + ([spectral] if spectral else [])


def scene_links(scene: dict) -> list[dict]:
    """The scene's physical links, between rendered ladder steps (the same for every variant)."""
    return list((scene.get("budget") or {}).get("terms") or [])


def chain_links(scene: dict, variant: dict) -> list[dict]:
    """A variant's whole chain: its own links, then the scene's."""
    return own_links(variant) + scene_links(scene)


def budget_variants(scene: dict) -> list[dict]:
    """The scene's variants that have a budget, lowest headline mean first."""
    vs = [v for v in scene.get("variants", []) if v.get("renderer") in BUDGET_RENDERERS and v.get("budget")]
    return sorted(vs, key=lambda v: (_all(v).get("mean") is None, _all(v).get("mean") or 0.0))


def cancellation(scene: dict, variant: dict) -> dict[str, float] | None:
    """How far the sum of a variant's link means exceeds its headline mean.

    Per pixel the headline ΔE00 is at most the sum of the chain's links (the triangle
    inequality; CIEDE2000 breaks it on a few pixels, counted in ``triangle``), so the sum of the
    means bounds the headline mean; the excess is how much the effects cancel.

    Returns
    -------
    dict or None
        ``{"sum": Σ link means, "headline": headline mean, "excess": sum − headline}`` (ΔE00),
        None without a finite headline or any finite link.
    """
    means = [_all(t).get("mean") for t in chain_links(scene, variant)]
    means = [m for m in means if _finite(m)]
    head = _all(variant).get("mean")
    if not means or not _finite(head):
        return None
    s = float(sum(means))
    return {"sum": s, "headline": float(head), "excess": s - float(head)}


def cancellation_sentence(scene: dict, variant: dict | None) -> str | None:
    """The sentence under the chart: where the links exceed the headline, by how much."""
    c = None if variant is None else cancellation(scene, variant)
    if c is None:
        return None
    n = len(chain_links(scene, variant))
    if c["excess"] <= 0.005 * max(c["headline"], 1.0):
        return (f"{variant['id']}: its {n} links sum to {fmt(c['sum'])} ΔE00 (means), as its headline "
                f"{fmt(c['headline'])}: the effects do not cancel here.")
    return (f"{variant['id']}: its {n} links sum to {fmt(c['sum'])} ΔE00 (means) against a headline "
            f"of {fmt(c['headline'])}; the excess of {fmt(c['excess'])} is how much the effects cancel "
            "(ΔE is a distance: per pixel the headline is at most the sum of the links, the triangle "
            "inequality), so no link is a share of the headline.")


def budget_rows(scene: dict) -> tuple[list[str], list[list], list[dict]]:
    """The per-variant budget table (header, rows) and the chart's rows.

    Columns: the variant, its headline mean with interval, one column per heuristic link in the
    chain's order (``not taken`` where the variant does not take it), its spectral link (with
    the interior mean beside it: the translation check reads the interior, away from
    silhouettes), the sum of all link means (own and the scene's), the cancellation (sum −
    headline) and the fraction of pixels where the headline exceeds the per-pixel sum.
    """
    variants = budget_variants(scene)
    spectral_effect = next((v["budget"]["effect"] for v in variants), "spectral link")
    header = ["variant", "headline mean [95 %]", *(lk.effect for lk in HEURISTIC_LINKS), spectral_effect,
              "(interior mean)", "Σ all link means", "cancellation (Σ − headline)", "pixels over Σ"]
    rows, bars = [], []
    for v in variants:
        by_target = {t["target"]: t for t in own_links(v)}
        c = cancellation(scene, v) or {}
        interior = ((v["budget"].get("stats") or {}).get("interior") or {}).get("mean")
        head = with_interval(v)
        rows.append([v["id"], head, *(link_cell(by_target[lk.name]) if lk.name in by_target else "not taken"
                                      for lk in HEURISTIC_LINKS),
                     link_cell(v["budget"]), interior, c.get("sum"), c.get("excess"),
                     (v["budget"].get("triangle") or {}).get("frac_over")])
        ci = (_all(v).get("ci95") or {}).get("mean")
        bars.append({"label": v["id"], "total": _all(v).get("mean"), "total_ci": ci,
                     "links": {t["target"]: _all(t).get("mean") for t in own_links(v)},
                     "resolved": {t["target"]: _all(t).get("resolved") for t in own_links(v)}})
    return header, rows, bars


def _resolved(term: dict) -> bool:
    """A link stands out of its images' noise: resolved, or between two noiseless heuristic
    images (no floor: the link is exact)."""
    a = _all(term)
    if a.get("resolved") is not None:
        return bool(a["resolved"])
    return a.get("noise_floor_mean") is None


def largest_resolved_link(scene: dict, variant: dict | None) -> dict | None:
    """The *resolved* link of ``variant``'s chain with the largest mean ΔE00 over all pixels (the
    first answer to "why does this variant differ"), or None without a budget or a resolved link."""
    if not variant or not variant.get("budget"):
        return None
    links = [t for t in chain_links(scene, variant) if _finite(_all(t).get("mean")) and _resolved(t)]
    return max(links, key=lambda t: _all(t)["mean"]) if links else None


def largest_effect(scene: dict, variant: dict | None) -> str | None:
    """``"<effect> <mean> [lo, hi]"`` of :func:`largest_resolved_link`, with its interval."""
    t = largest_resolved_link(scene, variant)
    return None if t is None else f"{t['effect']} {with_interval(t)}"


def _map(load, files: dict | None) -> np.ndarray | None:
    if not files or load is None or not hasattr(load, "channels"):
        return None
    ch = load.channels(files.get("delta_e")) or {}
    return ch.get(files.get("channel", "delta_e"))


def link_cards(terms: list[dict], load, name: str, what: str, w: int | None, h: int | None) -> list[dict]:
    """One card per link with its ΔE00 map on the headline maps' fixed scale."""
    cards = []
    for t in terms:
        m = _map(load, t.get("files"))
        parts = [] if m is None else [("ΔE00", image(figures.map_png(m), f"{name}: ΔE00 map of the link "
                                                      f"{t['source']} → {t['target']} ({what})", "px", w, h))]
        a = _all(t)
        cards.append({"title": t["effect"], "parts": parts,
                      "subtitle": f"{t['source']} → {t['target']} · mean {with_interval(t)} · p95 "
                                  f"{fmt(a.get('p95'))}" + (" · ≈ noise" if a.get("resolved") is False else "")})
    return cards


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


def _chart(scene: dict, bars: list[dict]) -> dict | None:
    if not bars:
        return None
    names = [lk.name for lk in HEURISTIC_LINKS] + [SPECTRAL_TARGET]
    effects = {lk.name: lk.effect for lk in HEURISTIC_LINKS}
    effects[SPECTRAL_TARGET] = "spectral link"
    physical = [(t["effect"], _all(t).get("mean"), _all(t).get("resolved")) for t in scene_links(scene)]
    png = figures.budget_links_png(physical, bars, names, [effects[n] for n in names])
    return image(png, f"{scene['name']}: the scene's physical links once (top), then each of "
                      f"{len(bars)} variants' own links side by side, each a separate bar (mean ΔE00), "
                      "beside the variant's headline mean ΔE00 and its 95 % interval", "", None, None)


def ladder_context(scene: dict, load, default_prefix: str | None = None) -> dict[str, Any] | None:
    """The ladder section of one scene, or None when the summary has no ladder for it.

    ``default_prefix``: the id prefix of the page's default variant, whose own links get a
    ΔE00 map each and the cancellation sentence (None: the lowest-headline variant).
    """
    if not scene.get("ladder"):
        return None
    header, rows, bars = budget_rows(scene)
    links = [[t["effect"], f"{t['source']} → {t['target']}", ", ".join(t["skipped"]) or "–",
              _all(t).get("mean"), _all(t).get("p95"), _all(t).get("noise_floor_mean"), _all(t).get("resolved")]
             for t in scene_links(scene)]
    variants = budget_variants(scene)
    dflt = next((v for v in variants if default_prefix and v["id"].startswith(default_prefix)),
                variants[0] if variants else None)
    w, h = scene["image"]["width"], scene["image"]["height"]
    return {"cards": step_cards(scene, load), "header": header, "rows": rows, "links": links,
            "scene_link_cards": link_cards(scene_links(scene), load, scene["name"], "the same for every variant", w, h),
            "default": dflt["id"] if dflt else None,
            "variant_link_cards": link_cards(own_links(dflt), load, scene["name"], dflt["id"], w, h) if dflt else [],
            "sentence": cancellation_sentence(scene, dflt),
            "chart": _chart(scene, bars)}
