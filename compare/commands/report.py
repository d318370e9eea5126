"""``python -m compare report``: the main job, every scene in ``scenes/`` -> ``reports/latest/``.

With ``--rebuild``, only ``index.html`` is rebuilt from the directory's ``summary.json`` and EXR
files (no rendering).
"""

from __future__ import annotations

import sys
from pathlib import Path

from compare.commands.run import add_common, execute


def add_parser(sub) -> None:
    p = sub.add_parser("report", help="run every scene in scenes/ and write reports/latest/",
                       description=__doc__)
    p.add_argument("--scenes", default="scenes", help="directory of scene files (*.toml); default scenes/")
    p.add_argument("--out", default="reports/latest", help="report directory; default reports/latest")
    p.add_argument("--rebuild", action="store_true",
                   help="rebuild index.html of --out from its summary.json and EXR files only")
    add_common(p)
    p.set_defaults(func=run)


def run(args) -> int:
    from compare.errors import InputError
    out = Path(args.out)
    if args.rebuild:
        from compare.experiment.record import read_summary
        from compare.report import write_report
        path = write_report(read_summary(out), out)
        print(f"rebuilt {path}", file=sys.stderr)
        return 0
    sdir = Path(args.scenes)
    if not sdir.is_dir():
        raise InputError(f"{sdir}: scenes directory not found (use --scenes DIR)")
    paths = sorted(sdir.glob("*.toml"))
    if not paths:
        raise InputError(f"{sdir}: no scene files (*.toml)")
    return execute(paths, args, out)
