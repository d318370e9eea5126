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
    # plain helpers, no rendering: errors, records, numbers as text, files, caches, the colour seam
    {"core"},
    # the scene and what is derived from it without rendering (geometry, features, spectra)
    {"scene"},
    # the heuristic renderer and the metrics
    {"heuristic", "metrics"},
    # Mesa's OpenGL (on the heuristic's transforms) and the reference (its stop rule uses ΔE00)
    {"gl", "reference"},
    # analyses that combine renderers and metrics: the error budget along the effect ladder
    {"analysis"},
    # pages drawn from records
    {"report"},
    # runs: the experiment runner (with the regression check), the stability study
    {"experiment", "stability"},
    # the entry points: command line, pytest plugin, the package's public names
    {"commands", "cli", "testing", "__main__", ""},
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


def _module_graph() -> dict[str, set[str]]:
    """Module -> the package's modules it imports (a ``from pkg import mod`` counts as ``pkg.mod``).

    Importing ``a.b`` runs ``a/__init__.py`` first, but that implicit step is not an edge: only
    the imports a file writes are.
    """
    modules = {_name(p) for p in PACKAGE.rglob("*.py")}
    graph: dict[str, set[str]] = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        me = _name(path)
        deps = set()
        for node in ast.walk(ast.parse(path.read_text())):
            targets: list[str] = []
            if isinstance(node, ast.ImportFrom):
                me_parts = me.split(".") if me else []
                pkg = me_parts if path.name == "__init__.py" else me_parts[:-1]
                if node.level:
                    base = ".".join(pkg[: len(pkg) - (node.level - 1)] + ([node.module] if node.module else []))
                elif node.module and (node.module == "compare" or node.module.startswith("compare.")):
                    base = node.module.removeprefix("compare").lstrip(".")
                else:
                    continue
                # "from pkg import mod" imports the module; "from pkg import name" the package
                subs = [f"{base}.{a.name}".lstrip(".") for a in node.names]
                targets = [t for t in subs if t in modules]
                if len(targets) < len(subs):
                    targets.append(base)
            elif isinstance(node, ast.Import):
                targets = [a.name.removeprefix("compare").lstrip(".") for a in node.names
                           if a.name == "compare" or a.name.startswith("compare.")]
            deps.update(t for t in targets if t in modules and t != me)
        graph[me] = deps
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one node (Tarjan's algorithm)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_no_import_circle_between_modules():
    circles = _cycles(_module_graph())
    assert not circles, "import circles: " + "; ".join(" <-> ".join(f"compare.{m}" for m in c) for c in circles)


def test_no_import_circle_between_packages():
    """The stages (``core``, ``scene``, ``heuristic``, ...) form a directed acyclic graph."""
    packages: dict[str, set[str]] = {}
    for me, deps in _module_graph().items():
        top = me.split(".")[0]
        packages.setdefault(top, set()).update(d.split(".")[0] for d in deps if d.split(".")[0] != top)
    circles = _cycles(packages)
    assert not circles, "package circles: " + "; ".join(" <-> ".join(c) for c in circles)
