"""``python -m compare check --baseline FILE``: have the pooled ΔE statistics moved? (docs/check.md)

Exit 0 when every statistic of the baseline holds within its tolerance, 1 when something moved
(a table of what moved on stdout, ``moved.txt``/``moved.json`` and ΔE maps in ``--out``), 2 on bad
input (a baseline with nothing to compare included), 3 on an environment fault (an unwritable
``--out``, a full disk). ``--update-baseline`` re-runs and writes a new baseline with provenance instead.
"""

from __future__ import annotations

from pathlib import Path

from compare.commands.options import (
    add_memory_budget,
    add_scenes,
    add_shared,
    apply_cache_dir,
    progress_enabled,
    scene_files,
)

DESCRIPTION = ("Re-run the scenes of a baseline at its settings and compare each pooled statistic with "
               "the stored one: exit 0 when every statistic holds, 1 when something moved (a table of what "
               "moved on stdout; moved.txt, index.html and ΔE maps in --out), 2 on bad input (a baseline with "
               "no statistics included), 3 on an environment fault (an unwritable --out, a full disk). "
               "With --update-baseline, re-run and write a new baseline instead.")


def add_parser(sub) -> None:
    p = sub.add_parser("check", help="regression check against a baseline of ΔE statistics",
                       description=DESCRIPTION)
    p.add_argument("--baseline", required=True, metavar="FILE", help="the baseline JSON")
    p.add_argument("--update-baseline", action="store_true",
                   help="re-run and (over)write FILE with the new values and provenance; user tolerances are kept")
    add_scenes(p, default=None,
               help="scene files or folders of them (*.toml): the scenes to check (default: all of the "
                    "baseline's); with --update-baseline, the scenes of the new baseline")
    p.add_argument("--quick", action="store_true",
                   help="with --update-baseline and --scenes: small images and few samples (CI settings)")
    p.add_argument("--out", default="reports/check", help="output folder (default: reports/check)")
    add_shared(p, seed_help="added to each scene's reference seed (default: the baseline's; a new baseline: 0)")
    add_memory_budget(p)
    p.set_defaults(func=run)


def _update(args) -> int:
    from compare.experiment.plan import ExperimentSettings
    from compare.experiment.regression import experiment_settings, read_baseline, scene_paths, write_baseline
    from compare.experiment.run import run_scenes

    path = Path(args.baseline)
    previous = read_baseline(path) if path.exists() else None
    seed = {} if args.seed is None else {"seed": args.seed}
    if args.scenes:
        paths = scene_files(args.scenes)
        settings = ExperimentSettings(quick=args.quick, **seed)
    elif previous is not None:
        paths = scene_paths(previous, path)
        settings = experiment_settings(previous.get("settings", {}), ExperimentSettings, seed=args.seed)
    else:
        from compare.core.errors import InputError
        raise InputError(f"{path}: no baseline yet; name its scenes with --scenes FILE ...")
    from compare.core.distributed import scheduler_session

    with scheduler_session(args.scheduler) as scheduler:
        summary = run_scenes(paths, out_dir=Path(args.out) / "run", cache=args.cache,
                             scheduler=scheduler, progress=progress_enabled(args), settings=settings,
                             memory_budget=args.memory_budget)
    doc = write_baseline(summary, path, previous=previous)
    n = sum(len(st) for sc in doc["scenes"] for m in sc["variants"].values() for st in m.values())
    print(f"wrote {path}: {len(doc['scenes'])} scenes, {n} statistics")
    return 0


def _scene_names(args) -> list[str] | None:
    """The baseline's scene names whose files ``--scenes`` names (None: all of them)."""
    if not args.scenes:
        return None
    from compare.core.errors import InputError
    from compare.experiment.regression import read_baseline, scene_paths

    baseline = read_baseline(args.baseline)
    by_file = {p.resolve(): sc["name"] for p, sc in zip(scene_paths(baseline, Path(args.baseline)),
                                                         baseline["scenes"])}
    names = []
    for f in scene_files(args.scenes):
        if f.resolve() not in by_file:
            raise InputError(f"{f}: not a scene of the baseline {args.baseline}")
        names.append(by_file[f.resolve()])
    return names


def run(args) -> int:
    from compare.experiment.publish import check_out_dir
    from compare.experiment.regression import check_against_baseline, moved_table

    check_out_dir(Path(args.out))
    apply_cache_dir(args)
    if args.update_baseline:
        return _update(args)
    if args.quick:
        from compare.core.errors import InputError
        raise InputError("--quick only applies with --update-baseline (a check uses the baseline's settings)")
    from compare.core.distributed import scheduler_session

    with scheduler_session(args.scheduler) as scheduler:
        result = check_against_baseline(args.baseline, out_dir=args.out, scheduler=scheduler,
                                        cache=args.cache, progress=progress_enabled(args),
                                        scenes=_scene_names(args), seed=args.seed,
                                        memory_budget=args.memory_budget)
    if result.moved:
        print(moved_table(result.moved), end="")
        print(f"{len(result.moved)} of {result.checked} statistics moved; see {Path(args.out) / 'moved.txt'} "
              f"and the ΔE maps in {Path(args.out) / 'moved'}")
    else:
        print(f"all {result.checked} statistics hold ({args.baseline})")
    for note in result.notes:
        print(f"note: {note}")
    return result.exit_code
