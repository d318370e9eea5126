"""The check's HTML page (``check/index.html``): what moved beyond the baseline, with its ΔE00 maps.

Built from the check's record (``check.json``) and the moved variants' map PNGs alone, in the
report's page shell (:mod:`compare.report.html`), so it reads like the report it points to.
"""

from __future__ import annotations

from pathlib import Path

from compare.core.records import CheckRecord
from compare.core.textfmt import fmt
from compare.report.html import image, render


def check_html(report: CheckRecord, out_dir: Path) -> str:
    """The page for the check record ``report`` (maps read from ``out_dir/moved/``)."""

    moved = report.moved
    rows = [[m.scene, m.variant, m.mask, m.statistic, fmt(m.baseline, 4), fmt(m.new, 4),
             "missing" if m.difference is None else f"{m.difference:+.4g}", fmt(m.allowed, 3)]
            for m in moved]
    maps = []
    for scene, variant in dict.fromkeys((m.scene, m.variant) for m in moved):
        png = Path(out_dir) / "moved" / f"{scene}__{variant}__delta_e.png"
        if png.is_file():
            maps.append((f"{scene} / {variant}",
                         image(png.read_bytes(), f"{scene}: {variant} ΔE00 map of the new run, fixed 0-10 scale",
                               "px")))
    verdict = (f"{len(moved)} of {report.checked} statistics moved beyond their tolerance" if moved
               else f"all {report.checked} statistics hold")
    return render("check.html.j2", title="Check against the baseline", meta=f"baseline {report.baseline}",
                  toc=[("result", "Result")], verdict=verdict, rows=rows, maps=maps, notes=report.notes,
                  run=report.run)
