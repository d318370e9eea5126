"""``python -m compare stability``: the stiff and extreme cases, a verdict per case (docs/stability.md).

Writes ``stability.json`` (the record), ``stability.md`` (the report section) and ``index.html``
into ``--out`` (default ``reports/stability/``), each atomically. Exit 0 when the study ran
(unstable cases are findings, listed in the outputs), 1 with ``--fail-on-unstable`` when a case
is unstable or a case's loader outcome was not the expected one, 2 on bad arguments.
"""

from __future__ import annotations

import json
from pathlib import Path

from compare.commands.options import SPP, add_shared, apply_cache_dir, progress_enabled
from compare.core.bounds import STABILITY_SHADINGS, STABILITY_SPP


def add_parser(sub) -> None:
    p = sub.add_parser("stability", help="numerical stability on stiff and extreme cases",
                       description="Render each stiff case with both renderers and report non-finite "
                                   "pixels, float32 vs float64 ΔE00, the response to a 1e-6 input "
                                   "perturbation and the reference's convergence slope. Writes "
                                   "stability.json, stability.md and index.html into --out.")
    p.add_argument("--case", action="append", dest="cases", metavar="NAME",
                   help="run only this case (repeatable; an unknown name lists the valid ones)")
    p.add_argument("--out", default="reports/stability", help="output folder (default: reports/stability)")
    p.add_argument("--spp", type=SPP, nargs="+", default=list(STABILITY_SPP),
                   help=f"reference spp levels for the convergence slope (default: {' '.join(map(str, STABILITY_SPP))})")
    p.add_argument("--no-reference", action="store_true", help="no reference renders")
    p.add_argument("--no-gl", action="store_true", help="do not draw the cases through Mesa (OSMesa)")
    p.add_argument("--shading", action="append", dest="shadings", choices=("flat", "gouraud", "phong"),
                   help=f"heuristic shading modes (repeatable; default: {', '.join(STABILITY_SHADINGS)})")
    add_shared(p, seed_help="base seed of the reference levels and the perturbation signs (default 0)")
    p.add_argument("--fail-on-unstable", action="store_true",
                   help="exit 1 when a case is unstable or its load outcome is unexpected")
    p.set_defaults(func=run)


def run(args) -> int:
    from compare.core.imageio import atomic_write_text
    from compare.core.jsonutil import jsonable
    from compare.report.stability_page import stability_html, stability_markdown
    from compare.stability.cases import get_case
    from compare.stability.study import run_stability

    apply_cache_dir(args)
    study = run_stability(args.cases, spp=() if args.no_reference else tuple(args.spp),
                          seed=0 if args.seed is None else args.seed,
                          shadings=tuple(args.shadings or STABILITY_SHADINGS), cache=args.cache,
                          cache_dir=args.cache_dir, scheduler=args.scheduler, gl=not args.no_gl,
                          progress=progress_enabled(args))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    # jsonable: a non-finite statistic becomes null (JSON has no NaN); counts say where they were
    atomic_write_text(out / "stability.json", json.dumps(jsonable(study), indent=1, allow_nan=False) + "\n")
    atomic_write_text(out / "stability.md", stability_markdown(study))
    atomic_write_text(out / "index.html", stability_html(study))
    bad = 0
    for c in study["cases"]:
        expected = get_case(c["name"]).expect_valid
        unexpected = (expected is True and not c["loaded"]) or (expected is False and c["loaded"])
        flag = " (UNEXPECTED)" if unexpected else ""
        print(f"{c['name']:28s} {c['verdict']}{flag}: {c['reason']}")
        bad += int(c["verdict"] == "unstable" or unexpected)
    print(f"wrote {out / 'stability.json'}, {out / 'stability.md'}, {out / 'index.html'}")
    return 1 if (args.fail_on_unstable and bad) else 0
