"""The report page: context builders for the ``report.html.j2`` and ``scene.html.j2`` templates.

:func:`build_page` reads nothing but the summary (a dict, as loaded from ``summary.json``) and
the EXR files it names (paths relative to ``out_dir``), draws the figures
(:mod:`compare.report.figures`) and renders the templates (:mod:`compare.report.html`); the
templates lay the page out, the functions here decide what is on it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from compare.core.colour import xyz_to_linear_srgb
from compare.core.errors import CacheError
from compare.core.imageio import atomic_write_bytes, atomic_write_text, image_xyz, read_exr
from compare.core.textfmt import fmt, fmt_s
from compare.report import figures
from compare.report.budget_section import ladder_context
from compare.report.html import Markup, anchor, image, render
from compare.report.summary_section import (
    best_resolved_variant,
    default_variant,
    resolved_mark,
    summary_context,
    worst_variant,
)
from compare.report.viewer import ViewerImage, payload_script, viewer_context, viewer_script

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
    """Reads EXRs relative to the report directory, once each, and collects the files the page
    references beside itself (``assets``: relative path -> bytes, written by :func:`write_report`)."""

    def __init__(self, root: Path):
        self.root = root
        self.cache: dict[str, dict[str, np.ndarray]] = {}
        self.assets: dict[str, bytes] = {}

    def file_image(self, rel: str, png: bytes, alt: str, cls: str = "", width: int | None = None,
                   height: int | None = None) -> dict[str, Any]:
        """An image stored as the file ``rel`` beside the page and loaded lazily (the same
        path twice is one file: a de-duplicated image)."""
        self.assets[rel] = png
        return {"src": rel, "alt": alt, "cls": cls, "width": width, "height": height, "lazy": True}

    def as_file(self, img: dict[str, Any], rel: str) -> dict[str, Any]:
        """An inline image (:func:`compare.report.html.image`) moved to the file ``rel``."""
        import base64
        prefix = "data:image/png;base64,"
        if not str(img.get("src", "")).startswith(prefix):
            return img
        return self.file_image(rel, base64.b64decode(img["src"][len(prefix):]), img["alt"], img.get("cls", ""),
                               img.get("width"), img.get("height"))

    def channels(self, rel: str | None) -> dict[str, np.ndarray] | None:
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
        if ch is None:
            return None
        try:
            return image_xyz(ch)            # R, G, B (linear sRGB) or an older report's X, Y, Z
        except CacheError:
            return None


def _nonfinite_note(a: np.ndarray) -> str:
    n = int(np.count_nonzero(~np.isfinite(a)))
    return f"; {n} non-finite pixels shown in cyan" if n else ""


def _with_interval(st: dict, key: str):
    """``value [lo, hi]``: the statistic and its 95 % interval against the truth (accounting for
    the reference's noise), or the bare value when no interval was computed."""
    v = st.get(key)
    ci = (st.get("ci95") or {}).get(key)
    if v is None or not ci or ci[0] is None or ci[1] is None:
        return v
    return Markup('{} <span class="ci">[{}, {}]</span>').format(fmt(v), fmt(ci[0]), fmt(ci[1]))


def _stats_cells(st: dict | None) -> list:
    st = st or {}
    return [_with_interval(st, "mean"), _with_interval(st, "median"), _with_interval(st, "p95"),
            _with_interval(st, "p99"), _with_interval(st, "max"),
            st.get("frac_above_1"), st.get("frac_above_2")]


#: ">1 JND", ">2 JND": fractions of pixels above ΔE00 = 1 and 2, one and two JNDs of ΔE00.
STAT_HEAD = ["mean", "median", "p95", "p99", "max", ">1 JND", ">2 JND"]


def _banding_text(b: dict | None) -> str:
    """The banding figures that answer "is it visible": the score (JNDs) and its flag, the share
    of the gradient in visible plateaus, the largest step, and how much of the image is a smooth
    gradient at all; or why it could not be measured."""
    if not b:
        return "–"
    frac = b.get("smooth_fraction")
    sf = f"smooth gradient {100 * frac:.0f} % of the image" if frac is not None else "smooth gradient –"
    if b.get("measurable") is False:
        return f"{b.get('not_measurable') or 'not measurable'} ({sf})"
    if b.get("banding_score") is None:          # a record from before the banding score
        return "–"
    verdict = "banded" if b.get("banded") else "not banded"
    parts = [f"score {fmt(b.get('banding_score'))} JND ({verdict})",
             f"visible area {fmt(b.get('visible_area'))}"]
    if b.get("n_edges"):
        parts.append(f"step max {fmt(b.get('step_max'))} ΔE00 / {fmt(b.get('step_itp_max'))} ΔE_ITP")
    else:
        parts.append("no band edges")
    if (b.get("cambi") or {}).get("score") is not None:
        parts.append(f"CAMBI {fmt(b['cambi']['score'])}")
    return ", ".join([*parts, sf])


def _cambi_text(c: dict | None) -> str:
    if not c:
        return "–"
    return fmt(c.get("score")) if c.get("score") is not None else "n/a"


def _cambi_missing(enc: dict) -> str | None:
    """Why CAMBI has no score (the first reason recorded), or None."""
    return next((e["cambi"]["unavailable"] for e in enc.values()
                 if (e.get("cambi") or {}).get("unavailable")), None)


#: CAMBI's "banding starts to become slightly annoying" level (libvmaf resource/doc/cambi.md).
CAMBI_ANNOYING = 5.0


def encoding_answer(enc: dict) -> str | None:
    """The encoding study's answer to "more bits or another gamma?", with both measures.

    Compares what two more bits (``srgb10``) and a curve uniform in lightness (``lstar8``) do to
    the 8-bit sRGB encoding's banding score (ΔE_ITP, JNDs) and CAMBI. None when the study lacks
    those encodings or the banding was not measurable."""
    need = ("srgb8", "srgb10", "lstar8")
    if any(k not in enc for k in need):
        return None
    band = {k: (enc[k].get("banding") or {}) for k in need}
    if any(b.get("measurable") is False for b in band.values()):
        return ("More bits or another gamma? Not measurable on this image: "
                + str(band["srgb8"].get("not_measurable") or "the smooth-gradient mask is too small"))
    score = {k: band[k].get("banding_score") for k in need}
    if any(v is None for v in score.values()):
        return None
    cam = {k: (enc[k].get("cambi") or {}).get("score") for k in need}
    have_cambi = all(v is not None for v in cam.values())

    def both(k: str) -> str:
        return f"{fmt(score[k])} JND" + (f", CAMBI {fmt(cam[k])}" if have_cambi else "")

    text = (f"More bits or another gamma? 8-bit sRGB: banding score {both('srgb8')}; two more bits "
            f"(10-bit sRGB): {both('srgb10')}; another curve (8-bit, uniform in L*): {both('lstar8')}. ")
    banded8 = bool(band["srgb8"].get("banded")) or (have_cambi and cam["srgb8"] >= CAMBI_ANNOYING)
    if not banded8:
        return text + ("8-bit sRGB does not band visibly here (score below 1 JND"
                       + (f", CAMBI below {CAMBI_ANNOYING:g}" if have_cambi else "") + "): neither is needed.")
    bits_ours = score["srgb10"] < score["lstar8"]
    bits_cambi = cam["srgb10"] < cam["lstar8"] if have_cambi else bits_ours

    def cut(k: str) -> str:
        return f"{100 * (1 - score[k] / score['srgb8']):.0f} %" if score["srgb8"] else "–"

    if bits_ours and bits_cambi:
        verdict = ("more bits: " + ("both measures agree" if have_cambi else "the ΔE measure says so")
                   + f" (two more bits lower the score by {cut('srgb10')}, another 8-bit curve by "
                   + f"{cut('lstar8')}).")
    elif not bits_ours and not bits_cambi:
        verdict = "another curve: " + ("both measures agree." if have_cambi else "the ΔE measure says so.")
    else:
        verdict = ("the measures disagree (the ΔE measure prefers "
                   + ("more bits" if bits_ours else "the curve") + ", CAMBI "
                   + ("more bits" if bits_cambi else "the curve") + ").")
    return text + "Answer: " + verdict


def _quartiles(v: dict) -> dict:
    """``{"q25", "q75"}`` of a variant's timed calls (numpy's linear interpolation), if recorded."""
    samples = v.get("samples_s")
    if not samples:
        return {}
    q25, q75 = np.percentile(np.asarray(samples, dtype=np.float64), [25.0, 75.0])
    return {"q25": float(q25), "q75": float(q75)}


def _bar_de() -> bytes:
    return figures.delta_e_colorbar_png()


def _bar_banding() -> bytes:
    return figures.colorbar_png("banding step ΔE00 (fixed scale)", figures.BANDING_MAX)


def colour_bars() -> list[dict[str, Any]]:
    """The two fixed-scale colour bars (ΔE00 0-10 with the JND, banding 0-2), drawn once a page."""
    return [image(_bar_de(), "colour bar of every ΔE00 map: fixed scale 0 to 10, the just-noticeable "
                  "difference ΔE00 = 1 marked in green", "bar", 640, 90),
            image(_bar_banding(), "colour bar of every banding map: step ΔE00 on a fixed scale 0 to 2",
                  "bar", 640, 90)]


def _png_path(rel: str, suffix: str = "") -> str:
    """The PNG beside an EXR: ``a/image.exr`` -> ``a/image.png`` (``a/maps-<suffix>.png`` for a map)."""
    stem = rel.removesuffix(".exr")
    return f"{stem}{'-' + suffix if suffix else ''}.png"


def _file_links(files: dict, rels: list[str]) -> list[tuple[str, str]]:
    """(label, relative path) of a card's files: each EXR it names and the PNGs beside them."""
    links = []
    for key in ("image", "delta_e", "noise_floor"):
        if files.get(key):
            links.append((f"{key} EXR", files[key]))
    return links + [(r.rsplit("/", 1)[-1], r) for r in rels]


def variant_roles(variants: list[dict]) -> dict[str, list[str]]:
    """Variant id -> its roles on the page: ``default``, ``best`` (lowest resolved mean),
    ``worst``, ``Pareto`` (front of time vs mean ΔE00), ``GL`` (the OpenGL oracle)."""
    scene = {"variants": variants}
    roles: dict[str, list[str]] = {}
    for role, v in (("default", default_variant(scene)), ("best", best_resolved_variant(scene)),
                    ("worst", worst_variant(scene))):
        if v:
            roles.setdefault(v["id"], []).append(role)
    hv = [v for v in variants if v["renderer"] != "reference" and _finite(_mean(v)) and v.get("wall_s")]
    for i in figures.pareto_front([v["wall_s"] for v in hv], [_mean(v) for v in hv]):
        roles.setdefault(hv[i]["id"], []).append("Pareto")
    for v in variants:
        if v["renderer"] == "gl":
            roles.setdefault(v["id"], []).append("GL")
    return roles


def _reference_card(s: dict, load: _Loader) -> dict | None:
    name, ref = s["name"], s["reference"]
    w, h = s["image"]["width"], s["image"]["height"]
    rel = ref["files"].get("image")
    ref_xyz = load.xyz(rel)
    if ref_xyz is None:
        return None
    pngs = [_png_path(rel)]
    rp = [("image", load.file_image(pngs[0], figures.image_png(ref_xyz), f"{name}: converged reference render",
                                    "px", w, h))]
    nf_rel = ref["files"].get("noise_floor")
    nf = load.channels(nf_rel)
    if nf is not None and "noise_floor" in nf:
        pngs.append(_png_path(nf_rel))
        rp.append(("noise floor ΔE00 (half vs half)",
                   load.file_image(pngs[-1], figures.map_png(nf["noise_floor"]),
                                   f"{name}: reference noise floor map, ΔE00 on a fixed 0-10 scale"
                                   f"{_nonfinite_note(nf['noise_floor'])}", "px", w, h)))
    if nf is not None and "spp" in nf and np.ptp(nf["spp"]) > 0:     # adaptive passes ran
        top = float(np.max(nf["spp"]))
        pngs.append(_png_path(nf_rel, "spp"))
        rp.append(("samples per pixel",
                   load.file_image(pngs[-1], figures.map_png(nf["spp"], vmax=top),
                                   f"{name}: reference samples per pixel (both halves), 0 to {top:.0f} on "
                                   "this map's own scale", "px", w, h)))
    cached = " · cached" if ref.get("cached") else ""
    return {"title": "reference", "badges": ["reference"], "parts": rp,
            "subtitle": f"{fmt(ref.get('spp'))} spp · {fmt_s(ref.get('wall_s'))}{cached}",
            "links": _file_links(ref["files"], pngs)}


def _variant_card(s: dict, v: dict, load: _Loader, roles: list[str]) -> tuple[dict, np.ndarray | None]:
    name = s["name"]
    w, h = s["image"]["width"], s["image"]["height"]
    files = v.get("files") or {}
    xyz = load.xyz(files.get("image"))
    maps = load.channels(files.get("delta_e")) or {}
    vp, pngs = [], []
    if xyz is not None:
        pngs.append(_png_path(files["image"]))
        vp.append(("image", load.file_image(pngs[-1], figures.image_png(xyz), f"{name}: {v['id']} render",
                                            "px", w, h)))
    de = maps.get("delta_e")
    if de is not None:
        pngs.append(_png_path(files["delta_e"], "delta_e"))
        vp.append(("ΔE00 (0–10)", load.file_image(pngs[-1], figures.map_png(de), f"{name}: {v['id']} ΔE00 map "
                                                   f"against the reference, fixed 0-10 scale, mean {fmt(_mean(v))}"
                                                   f"{_nonfinite_note(de)}", "px", w, h)))
    if "banding" in maps:
        pngs.append(_png_path(files["delta_e"], "banding"))
        vp.append(("banding step ΔE00 (0–2)",
                   load.file_image(pngs[-1], figures.map_png(maps["banding"], figures.BANDING_MAX),
                                   f"{name}: {v['id']} banding map, step ΔE00 on a fixed 0-2 scale", "px", w, h)))
    st = (v.get("stats") or {}).get("all") or {}
    stat = Markup("{} {}").format(_with_interval(st, "mean") if st.get("mean") is not None else "–",
                                  resolved_mark(st))
    cached = " · cached" if v.get("cached") else ""
    return ({"title": v["id"], "badges": roles, "parts": vp, "stat": stat, "links": _file_links(files, pngs),
             "subtitle": f"{v['renderer']} · {fmt_s(v.get('wall_s'))}{cached}"}, de)


def _cards(s: dict, load: _Loader, feats: list[dict]) -> tuple[list[dict], dict[str, np.ndarray]]:
    """Image cards (reference, then each featured variant) and the featured ΔE00 maps by id."""
    roles = variant_roles(s["variants"])
    cards = [c for c in [_reference_card(s, load)] if c]
    hist_maps: dict[str, np.ndarray] = {}
    for v in feats:
        card, de = _variant_card(s, v, load, roles.get(v["id"], []))
        cards.append(card)
        if de is not None:
            hist_maps[v["id"]] = de
    return cards, hist_maps


def _ladder_files(s: dict, lad: dict[str, Any] | None, load: _Loader) -> dict[str, Any] | None:
    """The ladder section with its images as files beside the page: each step's PNG beside its
    EXR, the budget chart as ``<scene>/budget.png`` (the section itself is built elsewhere)."""
    if not lad:
        return lad
    steps = [st for st in s.get("ladder") or []]
    for card, st in zip(lad["cards"], steps):
        rel = (st.get("files") or {}).get("image")
        if rel:
            card["parts"] = [(label, load.as_file(i, _png_path(rel))) for label, i in card["parts"]]
            card["links"] = _file_links(st.get("files") or {}, [_png_path(rel)] if card["parts"] else [])
    if lad.get("chart"):
        lad["chart"] = load.as_file(lad["chart"], f"{s['name']}/budget.png")
    return lad


def scene_viewer(s: dict, load: _Loader, feats: list[dict]) -> dict[str, Any] | None:
    """The scene's image viewer: the reference, the featured variants and the rendered ladder
    steps; its data is a script file beside the page (``<scene>/viewer-data.js``), loaded when
    the scene is opened."""
    ref = s["reference"]
    images: list[ViewerImage] = []

    def add(label: str, rel: str | None, role: str) -> None:
        xyz = load.xyz(rel)
        if xyz is not None and label not in {im.name for im in images}:
            images.append(ViewerImage(label, xyz_to_linear_srgb(xyz.astype(np.float64)), role))
    add("reference", ref["files"].get("image"), "reference")
    for v in feats:
        add(v["id"], (v.get("files") or {}).get("image"), "test")
    for st in s.get("ladder") or []:
        if st.get("rendered") and st["name"] != "global":
            add(f"ladder: {st['name']}", (st.get("files") or {}).get("image"), "ladder")
    if not images or len({im.rgb.shape for im in images}) != 1:
        return None
    nf = (load.channels(ref["files"].get("noise_floor")) or {}).get("noise_floor")
    if nf is not None and nf.shape != images[0].rgb.shape[:2]:
        nf = None
    rel = f"{s['name']}/viewer-data.js"
    ctx = viewer_context(anchor(s["name"]) + "-viewer", images, nf, src=rel,
                         noise_label="reference noise floor ΔE00 (half vs half)", title=s["name"])
    load.assets[rel] = payload_script(ctx["id"], ctx.pop("payload")).encode("utf-8")
    return ctx


def _plots(s: dict, hist_maps: dict[str, np.ndarray]) -> list[dict[str, Any]]:
    """The histogram of the featured ΔE00 maps and the error-against-time plot."""
    name, ref, variants = s["name"], s["reference"], s["variants"]
    plots = []
    if hist_maps:
        plots.append(image(figures.histogram_png(hist_maps), f"{name}: histograms of ΔE00 per pixel for "
                           "the variants shown above, fixed 0-10 axis, log frequency", "", 640, 400))
    pts = [{"label": v["id"], "wall_s": v["wall_s"], "error": _mean(v), **_quartiles(v),
            "group": f"{v['renderer']} {v['settings'].get('effective_shading', v['settings'].get('shading', ''))}"}
           for v in variants if v["renderer"] != "reference" and _finite(_mean(v)) and v.get("wall_s")]
    conv = [{"spp": c["spp"], "wall_s": c["wall_s"], "error": _mean(c)} for c in ref.get("convergence", [])
            if _finite(_mean(c)) and c.get("wall_s")]
    floor = next((f for v in variants
                  if (f := ((v.get("stats") or {}).get("all") or {}).get("noise_floor_mean")) is not None), None)
    if pts or conv:
        plots.append(image(figures.error_time_png(pts, conv, noise_floor=floor),
                           f"{name}: mean ΔE00 against median wall time (log axis) for {len(pts)} heuristic "
                           f"variants with their Pareto front, and the reference at {len(conv)} spp levels",
                           "", 640, 400))
    return plots


def scene_context(s: dict, load: _Loader) -> dict[str, Any]:
    """Everything ``scene.html.j2`` shows for one scene record of the summary."""
    ref, variants = s["reference"], s["variants"]
    feats = featured_variants(variants)
    cards, hist_maps = _cards(s, load, feats)
    fl = s.get("features") or {}
    hv = [v for v in variants if v["renderer"] != "reference" and _finite(_mean(v))]
    front_ids = {hv[i]["id"] for i in figures.pareto_front([v["wall_s"] for v in hv], [_mean(v) for v in hv])}
    rows = []
    for v in sorted(variants, key=lambda v: (v["renderer"] == "reference", _mean(v) if _finite(_mean(v)) else 1e9)):
        sp = v.get("split") or {}
        rows.append([v["id"] + (" ★" if v["id"] in front_ids else ""), v["renderer"],
                     fmt_s(v.get("wall_s")) + (" †" if v.get("cached") else ""), fmt_s(v.get("wall_s_iqr")),
                     fmt_s(v.get("compile_s")), *_stats_cells((v.get("stats") or {}).get("all")),
                     sp.get("dL"), sp.get("dC"), sp.get("dH"), v.get("flip_mean"), _banding_text(v.get("banding"))])
    objs = s.get("objects") or []

    def mask_label(m: str) -> str:
        if m.startswith("object_") and m[7:].isdigit() and int(m[7:]) < len(objs):
            return f"{m} ({objs[int(m[7:])]})"
        return m
    per_mask = []
    for v in feats:
        st = v.get("stats") or {}
        masks = [m for m in MASK_ORDER if m in st] + sorted(m for m in st if m not in MASK_ORDER)
        per_mask.append({"id": v["id"], "open": v is feats[0], "rows": [
            [mask_label(m), (st[m] or {}).get("n"), *_stats_cells(st[m]),
             ((st[m] or {}).get("corrected") or {}).get("mean"), (st[m] or {}).get("noise_floor_mean"),
             (st[m] or {}).get("noise_floor_p95"), (st[m] or {}).get("resolved")] for m in masks]})
    convergence = [[f"{c['spp']} spp", fmt_s(c.get("wall_s")), *_stats_cells((c.get("stats") or {}).get("all"))]
                   for c in ref.get("convergence") or []]
    study = s.get("encoding_study") or {}
    enc = study.get("encodings") or {}
    encodings = [[k, e.get("bits"), e.get("curve"), e.get("dither"),
                  *_stats_cells((e.get("stats") or {}).get("all"))[:5], _banding_text(e.get("banding")),
                  _cambi_text(e.get("cambi"))]
                 for k, e in enc.items()]
    n_all = sum(1 for v in variants if v["renderer"] != "reference")
    return {"s": s, "ref": ref, "noise_floor": ref.get("noise_floor") or {},
            "features_on": [k.replace("has_", "").replace("_", " ") for k, v in fl.items() if v],
            "features_off": [k.replace("has_", "").replace("_", " ") for k, v in fl.items() if not v],
            "left_out": group_left_out(s.get("left_out") or {}), "n_left_out": len(s.get("left_out") or {}),
            "viewer": scene_viewer(s, load, feats), "cards": cards, "n_shown": len(feats), "n_all": n_all,
            "plots": [load.as_file(p, f"{s['name']}/{stem}.png")
                      for p, stem in zip(_plots(s, hist_maps), ("histogram", "error_time"))],
            "ladder": _ladder_files(s, ladder_context(s, load, DEFAULT_VARIANT_PREFIX), load),
            "variant_rows": rows, "per_mask": per_mask,
            "convergence": convergence, "encodings": encodings, "stat_head": STAT_HEAD,
            "encoding_source": study.get("source") or "converged image",
            "encoding_answer": encoding_answer(enc), "cambi_missing": _cambi_missing(enc)}


def _generic_key(key: str) -> str:
    """``objects[3].material.x`` -> ``objects[i].material.x``: one line for every index."""
    import re
    return re.sub(r"\[\d+\]", "[i]", key)


def group_left_out(left_out: dict[str, str]) -> list[dict[str, Any]]:
    """The left-out list de-duplicated: one entry per reason, its keys with indices folded
    (``objects[i].x ×7``), in the order the reasons first appear.

    Returns a list of ``{"reason", "keys": [(key, count)], "n"}``."""
    groups: dict[str, dict[str, int]] = {}
    for key, reason in left_out.items():
        keys = groups.setdefault(" ".join(str(reason).split()), {})
        g = _generic_key(key)
        keys[g] = keys.get(g, 0) + 1
    return [{"reason": r, "keys": list(k.items()), "n": sum(k.values())} for r, k in groups.items()]


def _stop(reason: str | None) -> str:
    r = (reason or "").lower()
    return ("noise target" if r.startswith("noise") else "time budget" if r.startswith("time")
            else "spp budget" if r.startswith("spp") else "fixed spp" if r.startswith("fixed") else "–")


def _meta_line(summary: dict[str, Any]) -> str:
    """The header line: when, which commit, where, which mode, the total time and how much of
    the work came from the caches (so a short total is not read as the cost of a cold run)."""
    prov = summary.get("provenance") or {}
    git = prov.get("git") or {}
    mach = prov.get("machine") or {}
    settings = summary.get("settings") or {}

    def text(x: Any) -> str:                  # a missing provenance field reads as nothing
        return "" if x is None else str(x)
    scenes = summary.get("scenes", [])
    n_ref = sum(1 for s in scenes if (s.get("reference") or {}).get("cached"))
    vs = [v for s in scenes for v in s.get("variants", []) if v.get("renderer") != "reference"]
    n_var = sum(1 for v in vs if v.get("cached"))
    cached = (f" (cached: {n_ref} of {len(scenes)} references, {n_var} of {len(vs)} variants; their times "
              "are those of the run that measured them)") if n_ref or n_var else ""
    return (f"run {text(prov.get('started_utc'))} · commit {(git.get('commit') or '?')[:10]}"
            f"{' (dirty)' if git.get('dirty') else ''} · {text(mach.get('cpu'))}, {text(mach.get('cpus'))} CPUs · "
            f"{'quick' if settings.get('quick') else 'full'} mode · total {fmt_s(prov.get('wall_s'))}{cached}")


def _value_text(v: Any) -> str:
    """A provenance value as text: lists joined, dicts as ``k: v`` pairs, JSON-like otherwise."""
    if isinstance(v, dict):
        return "; ".join(f"{k}: {_value_text(x)}" for k, x in v.items())
    if isinstance(v, (list, tuple)):
        return ", ".join(_value_text(x) for x in v)
    return "–" if v is None else str(v)


def provenance_rows(summary: dict[str, Any]) -> dict[str, list[list[str]]]:
    """The provenance as tables: ``machine``, ``settings``, ``seeds`` (one row per scene), ``packages``."""
    prov = summary.get("provenance") or {}
    git = prov.get("git") or {}
    rows = {"machine": [[k, _value_text(v)] for k, v in (prov.get("machine") or {}).items()]
            + [[f"git {k}", _value_text(v)] for k, v in git.items()],
            "settings": [[k, _value_text(v)] for k, v in (summary.get("settings") or {}).items()],
            "seeds": [[k, _value_text(v)] for k, v in (prov.get("seeds") or {}).items()],
            "packages": [[k, _value_text(v)] for k, v in (prov.get("packages") or {}).items()]}
    return rows


def _build(summary: dict[str, Any], out_dir: Path) -> tuple[str, dict[str, bytes]]:
    """The page's HTML and the files it references beside itself (relative path -> bytes)."""
    load = _Loader(Path(out_dir))
    scenes = summary.get("scenes", [])
    toc = [("summary", "Summary"), *((anchor(s["name"]), s["name"]) for s in scenes), ("provenance", "Provenance")]
    scene_ctx = [scene_context(s, load) for s in scenes]
    html = render("report.html.j2", title="Heuristic shading vs spectral reference", meta=_meta_line(summary),
                  toc=toc, summary=summary_context(scenes), scenes=scene_ctx,
                  bars=[load.as_file(b, rel) for b, rel in zip(colour_bars(), ("colour-bar-delta-e.png",
                                                                                 "colour-bar-banding.png"))],
                  provenance=provenance_rows(summary),
                  viewer_js=Markup(viewer_script()) if any(c["viewer"] for c in scene_ctx) else "")
    return html, load.assets


def build_page(summary: dict[str, Any], out_dir: Path) -> str:
    """The HTML text of ``index.html`` for ``summary`` (EXRs read relative to ``out_dir``); the
    images it references are written beside it by :func:`write_report`."""
    return _build(summary, out_dir)[0]


def write_report(summary: dict[str, Any], out_dir: str | Path) -> Path:
    """(Re)build ``out_dir/index.html`` from ``summary`` and the EXR files under ``out_dir``.

    Beside it: a PNG for every image EXR and map the page shows (``<exr stem>.png``,
    ``maps-delta_e.png``, ...) and each scene's viewer data (``<scene>/viewer-data.js``); the
    page references them, lazily. Returns the path of the page. Every file is written atomically
    (a reader never sees half a page).
    """
    out_dir = Path(out_dir)
    path = out_dir / "index.html"
    html, assets = _build(summary, out_dir)
    for rel, data in sorted(assets.items()):    # the images first: the page never names a missing one
        target = out_dir / rel
        if not (target.is_file() and target.read_bytes() == data):
            atomic_write_bytes(target, data)
    atomic_write_text(path, html)
    return path
