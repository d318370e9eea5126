"""The command line (``compare`` or ``python -m compare``): argparse only. Each subcommand lives in ``compare/commands/<name>.py``.

A command module defines ``add_parser(subparsers)`` (which registers the subcommand and sets
``func``) and a ``run(args) -> int``. Exit codes: 0 success, 1 "something moved / failed a
check", 2 bad input (any :class:`compare.core.errors.CompareError`), 130 interrupted.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from compare.core.errors import CompareError

COMMANDS = ("render", "export", "run", "report", "stability", "check", "import", "diff")
#: Commands whose module name differs from the command ("import" is a Python keyword).
MODULES = {"import": "import_scene"}


def build_parser() -> argparse.ArgumentParser:
    from compare import __version__
    parser = argparse.ArgumentParser(
        prog="compare",
        description="Heuristic (OpenGL fixed-function) vs physically based (Mitsuba 3 spectral) comparator.")
    parser.add_argument("--version", action="version", version=f"compare {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        module = importlib.import_module(f"compare.commands.{MODULES.get(name, name)}")
        module.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:          # argparse's own usage errors exit 2 already
        return int(exc.code or 0)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except CompareError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted: outputs of this run were not written; earlier outputs are intact",
              file=sys.stderr)
        return 130


def main_exit() -> None:
    """Entry point of the ``compare`` console script: :func:`main`'s code as the exit status."""
    sys.exit(main())
