"""``python -m compare run SCENE... --out DIR``: run scenes' sweeps and write a report directory.

Shared with ``report`` (:func:`add_common`, :func:`execute`).

The directory (``index.html``, ``summary.json``, ``summary.csv``, EXR files) is built in a hidden
sibling and swapped in only when the run succeeds; Ctrl-C or SIGTERM leaves the previous report
untouched (exit code 130).
"""

from __future__ import annotations

import contextlib
import signal

from compare.commands.options import add_scenes, add_shared, apply_cache_dir, progress_enabled, scene_files
from compare.core.errors import InputError

#: ``--help`` text of ``run`` (plain prose; the module docstring is for the code's readers).
DESCRIPTION = ("Run the sweep of each scene file (every heuristic variant, timed, and the reference at "
               "increasing sample counts) and write a report directory: index.html, summary.json, "
               "summary.csv and the EXR images. The directory is built beside --out and swapped in "
               "only when the run succeeds; Ctrl-C or SIGTERM leaves the previous report untouched "
               "(exit code 130).")
SEED_HELP = "added to each scene's reference seed (default 0)"


def add_common(p) -> None:
    """Options shared by ``run`` and ``report``."""
    p.add_argument("--quick", action="store_true",
                   help="small images (at most 64 px wide) and few samples (at most 64): demos and CI")
    add_shared(p, seed_help=SEED_HELP)


def add_parser(sub) -> None:
    p = sub.add_parser("run", help="run scenes' sweeps and write a report directory", description=DESCRIPTION)
    p.add_argument("scene_args", nargs="*", metavar="SCENE",
                   help="scene files (TOML) or folders of them; the same as --scenes")
    add_scenes(p, default=None, help="scene files or folders of them (each folder's *.toml in name order)")
    p.add_argument("--out", required=True, help="report directory (replaced atomically when done)")
    add_common(p)
    p.set_defaults(func=run)


class StopRequest:
    """Set by the signal handler; the runner polls it (``cancel``) between steps."""

    def __init__(self):
        self.signum: int | None = None

    def __call__(self) -> bool:
        return self.signum is not None


@contextlib.contextmanager
def sigterm_as_interrupt():
    """Turn SIGTERM (and SIGINT) into KeyboardInterrupt for the duration, and remember it.

    CLI only: libraries never touch signal handlers. The yielded :class:`StopRequest` stays set
    even if an extension swallows the KeyboardInterrupt, so the runner still stops and publishes
    nothing.
    """
    stop = StopRequest()

    def handler(signum, frame):
        stop.signum = signum
        raise KeyboardInterrupt(f"signal {signum}")
    previous = {}
    try:
        for sig in (signal.SIGTERM, signal.SIGINT):
            previous[sig] = signal.signal(sig, handler)
    except ValueError:             # not the main thread: leave signals alone
        yield stop
        return
    try:
        yield stop
    finally:
        for sig, h in previous.items():
            signal.signal(sig, h)


def interrupted(exc: BaseException) -> bool:
    """True when ``exc`` is, or was caused by, a KeyboardInterrupt.

    A signal that lands while Python code runs inside a C extension's callback (e.g. numpy's
    buffer-format parser called while converting a Dr.Jit array) comes back wrapped in that
    extension's own exception, with the KeyboardInterrupt as its cause or context.
    """
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False


def execute(paths, args, out) -> int:
    """Run ``paths`` into ``out`` with the shared options of ``args``; the summary line on stdout."""
    from compare.experiment.plan import ExperimentSettings
    from compare.experiment.run import run_scenes

    apply_cache_dir(args)
    settings = ExperimentSettings(quick=args.quick, seed=0 if args.seed is None else args.seed)
    with sigterm_as_interrupt() as stop:
        try:
            summary = run_scenes(paths, out_dir=out, cache=args.cache, settings=settings,
                                 scheduler=args.scheduler, progress=progress_enabled(args), cancel=stop)
        except Exception as exc:
            if interrupted(exc) or stop():   # the runner has already removed its staging directory
                raise KeyboardInterrupt(str(exc)) from exc
            raise
    n = sum(len(s["variants"]) for s in summary["scenes"])
    print(f"wrote {out}/index.html: {len(summary['scenes'])} scene(s), {n} variant(s), "
          f"{summary['provenance']['wall_s']:.1f} s")
    return 0


def run(args) -> int:
    named = list(args.scene_args) + list(args.scenes or [])
    if not named:
        raise InputError("run: no scenes given (name scene files or folders, or --scenes PATH...)")
    return execute(scene_files(named), args, args.out)
