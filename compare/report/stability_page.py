"""The stability study as a report section: Markdown, and an HTML page in the report's page shell.

Both are built from the study's JSON record (:func:`compare.stability.study.run_stability`) alone,
so a section can be rebuilt without rendering again.
"""

from __future__ import annotations

from typing import Any

from compare.core.textfmt import fmt
from compare.report.html import render


def _rows(study: dict[str, Any]) -> list[list[str]]:
    rows = []
    for c in study["cases"]:
        ref = c["reference"]
        slope = ref["slope"] if ref["outcome"] == "ok" else None
        f32 = pert = None
        nonfinite = 0
        for h in c["heuristic"].values():
            if h["outcome"] != "ok":
                continue
            nonfinite += h["nonfinite_f32"] + h["nonfinite_f64"]
            m = h["f32_vs_f64"]["max"]
            f32 = m if f32 is None or (m is not None and m > f32) else f32
            p = (h["perturbation"] or {}).get("max")
            pert = p if pert is None or (p is not None and p > pert) else pert
        nonfinite += ref["nonfinite"]
        mesa = (c["gl"]["vs_heuristic"] or {}).get("max")
        rows.append([c["name"], c["verdict"], fmt(nonfinite if c.get("loaded") else None), fmt(f32),
                     fmt(pert), fmt(slope), fmt(mesa), c["reason"]])
    return rows


HEADER = ["case", "verdict", "non-finite px", "f32 vs f64 ΔE00 max", "1e-6 perturbation ΔE00 max",
          "reference slope", "Mesa vs heuristic ΔE00 max", "reason"]


def _intro(study: dict[str, Any]) -> str:
    t = study["thresholds"]
    s = study["settings"]
    counts = ", ".join(f"{n} {k}" for k, n in sorted(study["counts"].items()))
    return (f"{len(study['cases'])} cases ({counts}); heuristic shadings {', '.join(s['shadings'])}; "
            f"reference spp {s['spp'] or 'not run'}. A case is *unstable* when it has non-finite pixels, "
            f"float32 and float64 differ by more than ΔE00 {t['f32_de']}, a {s['perturbation_rel']:g} relative "
            f"perturbation of the inputs moves the image by more than ΔE00 {t['jump_de']} (a jump), or the "
            f"reference's noise falls slower than spp^{t['min_slope']}. Pixels whose coverage changes are "
            "counted apart (rasterisation, not shading). See docs/stability.md.")


def stability_markdown(study: dict[str, Any]) -> str:
    """The section as Markdown (a heading, one paragraph, one table)."""
    lines = ["## Numerical stability", "", _intro(study), "", "| " + " | ".join(HEADER) + " |",
             "|" + "---|" * len(HEADER)]
    for r in _rows(study):
        lines.append("| " + " | ".join(x.replace("|", "\\|") for x in r) + " |")
    return "\n".join(lines) + "\n"


def stability_html(study: dict[str, Any]) -> str:
    """The section as a self-contained HTML page (the package's page shell, no external resources;
    the intro's Markdown emphasis is dropped)."""
    prov = study.get("provenance", {})
    return render("stability.html.j2", title="Numerical stability",
                  meta=f"commit {(prov.get('git') or {}).get('commit')}, {prov.get('started_utc')}",
                  toc=[("cases", "Cases")], intro=_intro(study).replace("*", ""), header=HEADER, rows=_rows(study))
