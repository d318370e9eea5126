"""The shape of the code: few giant functions, few tangled ones (docs/design.md §2).

A function whose code (docstring excluded) is over 100 lines, or whose McCabe complexity is over
15, is a sign that named steps are hiding inside it. The package keeps at most :data:`MAX_LONG` of the first and :data:`MAX_COMPLEX` of the
second; a new one has to displace an old one (split it) rather than join them.
"""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "compare"
MAX_LONG = 3
MAX_COMPLEX = 4
LONG_LINES = 100
COMPLEXITY = 15


def _body_lines(node: ast.FunctionDef | ast.AsyncFunctionDef) -> int:
    """Lines of a function's code: its body without the docstring (a long docstring is welcome)."""
    body = node.body
    if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant) \
            and isinstance(body[0].value.value, str):
        body = body[1:]
    return body[-1].end_lineno - body[0].lineno + 1 if body else 0


def _long_functions() -> list[str]:
    out = []
    for path in sorted(PACKAGE.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = _body_lines(node)
                if n > LONG_LINES:
                    out.append(f"{path.relative_to(PACKAGE.parent)}:{node.name} ({n} lines)")
    return out


def test_at_most_a_few_functions_over_100_lines():
    long = _long_functions()
    assert len(long) <= MAX_LONG, "\n".join(long)


def test_at_most_a_few_functions_over_complexity_15():
    # ruff's C901 is the McCabe count (one per decision point); ruff is pinned in the test extra
    ruff = Path(sys.executable).with_name("ruff")
    r = subprocess.run([str(ruff), "check", "--select", "C901", "--config",
                        f"lint.mccabe.max-complexity={COMPLEXITY}", "--output-format", "json", "--exit-zero",
                        str(PACKAGE)], capture_output=True, text=True, check=True)
    found = [f"{Path(d['filename']).relative_to(PACKAGE.parent)}: {d['message']}" for d in json.loads(r.stdout)]
    assert len(found) <= MAX_COMPLEX, "\n".join(found)


def test_the_counts_see_a_long_function_and_skip_its_docstring():
    src = "def f():\n    '''doc\n\n\n'''\n" + "    x = 1\n" * 120
    node = ast.parse(src).body[0]
    assert _body_lines(node) == 120
