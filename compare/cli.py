"""The command line (``compare`` or ``python -m compare``): argparse only. Each subcommand lives in ``compare/commands/<name>.py``.

A command module defines ``add_parser(subparsers)`` (which registers the subcommand and sets
``func``) and a ``run(args) -> int``. Exit codes (the same for every command; docs/report.md
"Exit codes"): 0 success, 1 "something moved / failed a check", 2 bad input (any
:class:`compare.core.errors.CompareError`), 3 an environment or I/O fault (any :class:`OSError`:
permissions, a full disk, ``ulimit -f``, a missing or unwritable folder; and running out of
memory), 130 interrupted
(SIGINT or SIGTERM before the command's outputs were published). Each fault is one line on
stderr.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from compare.core.errors import CompareError, os_error_line

COMMANDS = ("render", "export", "run", "report", "stability", "check", "import", "diff")
#: Commands whose module name differs from the command ("import" is a Python keyword).
MODULES = {"import": "import_scene"}

EXIT_OK = 0
EXIT_MOVED = 1
EXIT_BAD_INPUT = 2
EXIT_ENVIRONMENT = 3
EXIT_INTERRUPTED = 130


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
    from compare.commands.run import sigterm_as_interrupt

    with sigterm_as_interrupt() as stop:
        args.stop = stop
        code = _run_command(args)
    if stop.signum is not None and stop.published and code in (EXIT_OK, EXIT_MOVED):
        print(f"note: signal {stop.signum} arrived while the outputs were being published; they are "
              "complete and the command finished", file=sys.stderr)
    return code


def _run_command(args: argparse.Namespace) -> int:
    """``args.func(args)``'s exit code, or the code of the fault it raised (one line on stderr)."""
    try:
        return int(args.func(args) or 0)
    except CompareError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as exc:
        print(f"error: {os_error_line(exc)}", file=sys.stderr)
        return EXIT_ENVIRONMENT
    except MemoryError:                # the machine, not the input: the budget's estimate was passed
        print("error: out of memory (the run's estimate fitted its budget; the machine has less free "
              "memory than that, or the estimate is low for this input: lower --memory-budget)", file=sys.stderr)
        return EXIT_ENVIRONMENT
    except KeyboardInterrupt:
        print("interrupted: outputs of this run were not written; earlier outputs are intact",
              file=sys.stderr)
        return EXIT_INTERRUPTED


def main_exit() -> None:
    """Entry point of the ``compare`` console script: :func:`main`'s code as the exit status."""
    sys.exit(main())
