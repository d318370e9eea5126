"""``python -m compare report``: the main job, every scene in ``scenes/`` -> ``reports/latest/``.

With ``--rebuild``, only ``index.html`` is rebuilt from the directory's ``summary.json`` and EXR
files (no rendering).
"""

from __future__ import annotations

from pathlib import Path

from compare.commands.options import add_scenes, scene_files
from compare.commands.run import add_common, execute

DESCRIPTION = ("The main job: run every scene of --scenes (default: the folder scenes/) and write the "
               "report directory --out (default reports/latest). With --rebuild, only index.html is "
               "rebuilt from the directory's summary.json and EXR files, without rendering.")


def add_parser(sub) -> None:
    p = sub.add_parser("report", help="run every scene in scenes/ and write reports/latest/",
                       description=DESCRIPTION)
    add_scenes(p, default=["scenes"], help="scene files or folders of them (*.toml); default: scenes/")
    p.add_argument("--out", default="reports/latest", help="report directory; default reports/latest")
    p.add_argument("--rebuild", action="store_true",
                   help="rebuild index.html of --out from its summary.json and EXR files only")
    add_common(p)
    p.set_defaults(func=run)


def run(args) -> int:
    out = Path(args.out)
    if args.rebuild:
        from compare.core.records import to_json
        from compare.experiment.summary_file import read_summary
        from compare.report import write_report
        path = write_report(to_json(read_summary(out)), out)
        print(f"rebuilt {path}")
        return 0
    return execute(scene_files(args.scenes), args, out)
