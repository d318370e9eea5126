"""The options every rendering command shares, and argparse types that check the library's ranges.

Every command that renders takes the same ``--cache-dir``/``--no-cache``, ``--seed``,
``--scheduler`` and ``--progress``/``--no-progress``, spelled and meant the same way; a number
the library would refuse is refused by argparse already, with the library's range (exit 2,
before anything is loaded or written). Light on purpose: ``python -m compare --help`` imports
this module and nothing that computes.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from compare.core.bounds import MIN_REFERENCE_SPP
from compare.scene.schema import MAX_TESSELLATION, TESSELLATION_RANGE


def int_at_least(lo: int, hi: int | None = None, *, why: str = ""):
    """An argparse ``type``: an integer in ``[lo, hi]`` (``hi`` None: no upper bound)."""
    rng = f"an integer >= {lo}" if hi is None else f"an integer in [{lo}, {hi}]"

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer (allowed: {rng})") from None
        if v < lo or (hi is not None and v > hi):
            raise argparse.ArgumentTypeError(f"{v}: allowed {rng}{f' ({why})' if why else ''}")
        return v
    parse.__name__ = "integer"           # argparse names the type in its messages
    return parse


#: ``--spp`` of the reference: two independent halves of at least one sample each.
SPP = int_at_least(MIN_REFERENCE_SPP, why="the reference renders two independent halves")
#: ``--tessellation``: the loosest shape bound (planes, boxes); curved shapes need more, checked
#: by the renderer against the scene's shapes before anything is written.
TESSELLATION = int_at_least(min(lo for lo, _ in TESSELLATION_RANGE.values()), MAX_TESSELLATION,
                            why="the bound of a plane or box; curved shapes need at least 3")


def positive_gib(text: str) -> int:
    """An argparse ``type``: a positive number of GiB, as bytes."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of GiB (allowed: > 0)") from None
    if not (v > 0 and v < 1 << 20):
        raise argparse.ArgumentTypeError(f"{text}: allowed a number of GiB in (0, 1048576)")
    return int(v * (1 << 30))


positive_gib.__name__ = "GiB"


def add_memory_budget(p: argparse.ArgumentParser) -> None:
    p.add_argument("--memory-budget", type=positive_gib, default=None, metavar="GIB",
                   help="refuse (exit 2) a run whose estimated peak memory exceeds this many GiB "
                        "(default: three quarters of this machine's memory)")


def add_cache(p: argparse.ArgumentParser) -> None:
    p.add_argument("--no-cache", dest="cache", action="store_false",
                   help="render again instead of reusing (and filling) the on-disk cache")
    p.add_argument("--cache-dir", metavar="DIR", default=None,
                   help="the on-disk cache folder (default: $COMPARE_CACHE_DIR, else ~/.cache/compare-shading)")


def add_seed(p: argparse.ArgumentParser, help: str) -> None:
    p.add_argument("--seed", type=int, default=None, help=help)


def add_scheduler(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scheduler", default=None, metavar="WHERE",
                   help="where the parallel work runs: omit for serial, 'local' for a Dask cluster on "
                        "this machine, or a Dask scheduler address tcp://host:port (timings then include "
                        "contention between workers)")


def add_progress(p: argparse.ArgumentParser) -> None:
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="progress bars on stderr (default: on when stderr is a terminal)")


def add_shared(p: argparse.ArgumentParser, *, seed_help: str) -> None:
    """The four shared options of a rendering command."""
    add_cache(p)
    add_seed(p, seed_help)
    add_scheduler(p)
    add_progress(p)


def progress_enabled(args: argparse.Namespace) -> bool:
    """``--progress``/``--no-progress`` if given, else whether stderr is a terminal."""
    return bool(args.progress) if args.progress is not None else sys.stderr.isatty()


def apply_cache_dir(args: argparse.Namespace) -> None:
    """Make ``--cache-dir`` the cache of this command (and of the Dask workers it starts), and
    turn the cache off, saying so once on stderr, when it cannot be written.

    The library finds its cache through ``$COMPARE_CACHE_DIR`` (:func:`compare.core.diskcache.default_cache_dir`);
    the CLI sets it for its own process, as it sets the signal handlers: library functions never
    touch the environment.
    """
    if args.cache_dir is not None:
        os.environ["COMPARE_CACHE_DIR"] = str(Path(args.cache_dir).resolve())
    if getattr(args, "cache", False):
        from compare.core.diskcache import default_cache_dir, unwritable_reason
        root = default_cache_dir()
        why = unwritable_reason(root)
        if why is not None:          # said once, here: the run then neither reads nor fills it
            print(f"note: the cache {root} is not writable ({why}); this run is uncached",
                  file=sys.stderr)
            args.cache = False


def add_scenes(p: argparse.ArgumentParser, *, default: list[str] | None, help: str) -> None:
    """``--scenes PATH...``: scene files or folders of them, the same in ``report`` and ``check``."""
    p.add_argument("--scenes", nargs="+", metavar="PATH", default=default, help=help)


def scene_files(paths: list[str]) -> list[Path]:
    """The scene files named by ``--scenes``: each file itself, each folder's ``*.toml`` in name order."""
    from compare.core.errors import InputError

    out: list[Path] = []
    for item in paths:
        p = Path(item)
        if p.is_dir():
            found = sorted(p.glob("*.toml"))
            if not found:
                raise InputError(f"{p}: no scene files (*.toml) in this folder")
            out.extend(found)
        elif p.is_file():
            out.append(p)
        else:
            raise InputError(f"{p}: no such scene file or folder (--scenes takes files and folders)")
    return out
