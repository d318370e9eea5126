"""`python -m compare render`: not implemented yet."""

from __future__ import annotations


def add_parser(sub) -> None:
    p = sub.add_parser("render", help="(not implemented yet)")
    p.set_defaults(func=run)


def run(args) -> int:
    from compare.errors import CompareError
    raise CompareError("'render' is not implemented yet")
