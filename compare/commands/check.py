"""`python -m compare check`: not implemented yet."""

from __future__ import annotations


def add_parser(sub) -> None:
    p = sub.add_parser("check", help="(not implemented yet)")
    p.set_defaults(func=run)


def run(args) -> int:
    from compare.errors import CompareError
    raise CompareError("'check' is not implemented yet")
