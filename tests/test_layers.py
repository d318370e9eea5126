"""No module imports from a layer above it (docs/design.md §2).

The layers, lowest first. A module may import its own layer and the ones below, at module level
or inside a function (a lazy import is still a dependency). A new top-level module has to be
placed here, which is the point: it makes its place in the design explicit.
"""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "compare"

LAYERS: list[set[str]] = [
    # plain helpers, no rendering: records, numbers as text, ranges, provenance, files
    {"errors", "jsonutil", "provenance", "records", "textfmt", "bounds", "llvm", "fingerprint", "timing",
     "imageio", "result", "colour"},
    # the scene and what is derived from it without rendering; caches and task distribution
    {"scene", "meshfile", "geometry_cache", "geometry", "spectra", "features", "cache", "distributed"},
    # the renderers and the metrics
    {"heuristic", "gl", "reference", "metrics"},
    # the error budget is computed along the reference's effect ladder
    {"metrics.budget"},
    # pages drawn from records
    {"report"},
    # runs: the experiment runner, the stability study, the regression check
    {"experiment", "stability", "check", "check_page", "testing"},
    # the command line
    {"commands", "cli", "__main__", ""},
]


def _name(path: Path) -> str:
    rel = path.relative_to(PACKAGE).with_suffix("")
    parts = [p for p in rel.parts if p != "__init__"]
    return ".".join(parts)


def _layer(module: str) -> int:
    """The layer of ``module`` (a name relative to the package): its most specific entry."""
    parts = module.split(".")
    for n in range(len(parts), -1, -1):
        key = ".".join(parts[:n])
        for i, layer in enumerate(LAYERS):
            if key in layer:
                return i
    raise AssertionError(f"compare.{module} is in no layer of tests/test_layers.py: place it")


def _imports(path: Path) -> set[str]:
    """Modules of the package that ``path`` imports (relative to the package)."""
    me = _name(path).split(".") if _name(path) else []
    pkg = me if path.name == "__init__.py" else me[:-1]
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg[: len(pkg) - (node.level - 1)]
                out.add(".".join(base + ([node.module] if node.module else [])))
            elif node.module and (node.module == "compare" or node.module.startswith("compare.")):
                out.add(node.module.removeprefix("compare").lstrip("."))
        elif isinstance(node, ast.Import):
            out.update(a.name.removeprefix("compare").lstrip(".") for a in node.names
                       if a.name == "compare" or a.name.startswith("compare."))
    return out


def test_no_module_imports_from_a_layer_above_it():
    wrong = []
    for path in sorted(PACKAGE.rglob("*.py")):
        me = _name(path)
        for dep in sorted(_imports(path)):
            if dep and _layer(dep) > _layer(me):
                wrong.append(f"compare.{me} (layer {_layer(me)}) imports compare.{dep} (layer {_layer(dep)})")
    assert not wrong, "\n".join(wrong)
