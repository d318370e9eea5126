"""``python -m compare check --baseline FILE``: have the pooled ΔE statistics moved? (docs/check.md)

Exit 0 when every statistic of the baseline holds within its tolerance, 1 when something moved
(a table of what moved on stdout, ``moved.txt``/``moved.json`` and ΔE maps in ``--out``), 2 on bad
input. ``--update-baseline`` re-runs and writes a new baseline with provenance instead.
"""

from __future__ import annotations

from pathlib import Path


def add_parser(sub) -> None:
    p = sub.add_parser("check", help="regression check against a baseline of ΔE statistics",
                       description="Re-run the scenes of a baseline at its settings and compare each "
                                   "pooled statistic with the stored one (exit 0 holds, 1 moved, 2 bad input).")
    p.add_argument("--baseline", required=True, metavar="FILE", help="the baseline JSON")
    p.add_argument("--update-baseline", action="store_true",
                   help="re-run and (over)write FILE with the new values and provenance; user tolerances are kept")
    p.add_argument("--scenes", nargs="+", metavar="SCENE",
                   help="with --update-baseline: the scene files of a new baseline (default: the baseline's)")
    p.add_argument("--quick", action="store_true", help="with --scenes: small images and spp (CI settings)")
    p.add_argument("--out", default="reports/check", help="output folder (default: reports/check)")
    p.add_argument("--scheduler", default=None, help="'local' (Dask on loopback) or a Dask scheduler address")
    p.add_argument("--no-cache", action="store_true", help="do not reuse or fill the reference cache")
    p.add_argument("--progress", action="store_true", help="progress bars on stderr")
    p.set_defaults(func=run)


def _update(args) -> int:
    from compare.check import experiment_settings, read_baseline, scene_paths, write_baseline
    from compare.experiment.plan import ExperimentSettings
    from compare.experiment.run import run_scenes

    path = Path(args.baseline)
    previous = read_baseline(path) if path.exists() else None
    if args.scenes:
        paths = [Path(s) for s in args.scenes]
        settings = ExperimentSettings(quick=args.quick)
    elif previous is not None:
        paths = scene_paths(previous, path)
        settings = experiment_settings(previous.get("settings", {}), ExperimentSettings)
    else:
        from compare.errors import InputError
        raise InputError(f"{path}: no baseline yet; name its scenes with --scenes FILE ...")
    from compare.distributed import scheduler_session

    with scheduler_session(args.scheduler) as scheduler:
        summary = run_scenes(paths, out_dir=Path(args.out) / "run", cache=not args.no_cache,
                             scheduler=scheduler, progress=args.progress, settings=settings)
    doc = write_baseline(summary, path, previous=previous)
    n = sum(len(st) for sc in doc["scenes"] for m in sc["variants"].values() for st in m.values())
    print(f"wrote {path}: {len(doc['scenes'])} scenes, {n} statistics")
    return 0


def run(args) -> int:
    from compare.check import check_against_baseline, moved_table

    if args.update_baseline:
        return _update(args)
    if args.scenes or args.quick:
        from compare.errors import InputError
        raise InputError("--scenes/--quick only apply with --update-baseline (a check uses the baseline's)")
    from compare.distributed import scheduler_session

    with scheduler_session(args.scheduler) as scheduler:
        result = check_against_baseline(args.baseline, out_dir=args.out, scheduler=scheduler,
                                        cache=not args.no_cache, progress=args.progress)
    if result.moved:
        print(moved_table(result.moved), end="")
        print(f"{len(result.moved)} of {result.checked} statistics moved; see {Path(args.out) / 'moved.txt'} "
              f"and the ΔE maps in {Path(args.out) / 'moved'}")
    else:
        print(f"all {result.checked} statistics hold ({args.baseline})")
    for note in result.notes:
        print(f"note: {note}")
    return result.exit_code
