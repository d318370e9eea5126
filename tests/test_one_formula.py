"""Each OpenGL term is written once: the heuristic's kernels (on the array-ops layer) are what the
reference's plugins and the translation call, so a second copy of a formula is a place where the
two renderers could silently part. This test looks for the formulas' other copies in the code."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "compare"

#: (what, regular expression of the formula in code, the one module allowed to hold it, or a
#: tuple: the implementation first, then the places that may hold another copy and why)
FORMULAS = (
    ("x^y with 0^0 = 1 and no -inf (Dr.Jit's pow)", r"\bdr\.(power|exp2)\(", "heuristic/arrays.py"),
    ("attenuation 1/(k0 + k1 d + k2 d²)", r"k\w*(\[2\])?\s*\*\s*d\w*\s*\*\s*d\w*", "heuristic/lighting.py"),
    ("linear fog (end − c)/(end − start)", r"end\)?\s*-\s*c\b", "heuristic/fog.py"),
    ("exp2 fog e^(−(density·c)²)", r"square\(\s*self\.fog_density|\(dc \* dc\)", "heuristic/fog.py"),
    ("the spot cone test s > cos cutoff", r"(cos_theta|\bs)\s*>=?\s*(self\.)?cos_cutoff", "heuristic/lighting.py"),
    ("the Blinn half vector normalize(l + v)", r"normalize\(hv\)", "heuristic/lighting.py"),
    # gl/render.py holds the GLSL program Mesa runs for Phong (OpenGL has none): code for the GPU
    # driver, which cannot call a Python kernel; tests/test_gl_oracle*.py hold it to the heuristic's
    ("the Phong reflection 2(n·l)n − l", r"2\.0 \* nl\b", ("heuristic/lighting.py", "gl/render.py")),
    ("the top-left rule of the triangle setup", r"\(-a\w* < 0\)", "heuristic/raster.py"),
    ("snapped pixel weights E / A2", r"use_snapped", "heuristic/raster.py"),
    ("the PLY header grammar", r"end_header", "scene/meshfile.py"),
    ("has_specular: Ks > 0 and a specular light", r"(any_ks|ks)\s+and\s+\w*spec\w*lights?\b",
     "scene/features.py"),
)


def _code_lines(path: Path):
    """(number, line) of code, docstrings and comments left out (a formula may be cited there)."""
    in_doc = False
    for i, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        stripped = line.strip()
        quotes = stripped.count('"""')
        if in_doc:
            in_doc = quotes % 2 == 0
            continue
        if stripped.startswith(('"""', 'r"""')):
            in_doc = quotes == 1
            continue
        yield i, line.split("#", 1)[0]


@pytest.mark.parametrize("what, pattern, home", FORMULAS, ids=[f[0] for f in FORMULAS])
def test_formula_has_one_implementation(what, pattern, home):
    rx = re.compile(pattern)
    found = {str(p.relative_to(PACKAGE)) for p in PACKAGE.rglob("*.py")
             for _, line in _code_lines(p) if rx.search(line)}
    homes = (home,) if isinstance(home, str) else home
    home = homes[0]
    assert home in found, f"{what}: the pattern no longer finds the implementation in {home}"
    others = found - set(homes)
    assert not others, f"{what}: other copies in {sorted(others)} (use the one in {home})"
