"""Content hashes of the package's own source, for cache keys.

A cached result is only valid for the code that made it: a change to a renderer that keeps its
version constants (``TRANSLATION_VERSION``) must still invalidate its cached images. The code
that makes a result is found, not listed: :func:`import_closure` follows the ``import`` statements
(module level and inside functions) of the modules that compute it through the package, so a
module that a renderer starts to import joins its key without anyone updating a list.

Limits: a module imported by a computed name (``importlib.import_module(f"...{x}")``) is not
followed; data files count when they lie beside a module of the closure (its folder and that
folder's sub-folders that are not packages: schemas, templates, tables).
"""

from __future__ import annotations

import ast
import functools
import hashlib
from collections.abc import Iterable
from pathlib import Path

#: The folder of the ``compare`` package.
PACKAGE_ROOT = Path(__file__).resolve().parent.parent
PACKAGE = "compare"


def source_fingerprint(parts: Iterable[str] = ("",), root: Path | None = None) -> str:
    """sha256 over the relative path and bytes of every ``*.py`` file under ``compare/<part>``.

    Parameters
    ----------
    parts
        Files or folders relative to the package root (``""`` is the whole package), e.g.
        ``("reference", "scene/spectra.py")``. Files are hashed in sorted order, so the digest
        does not depend on the file system's listing order.
    root
        The package folder (default :data:`PACKAGE_ROOT`).

    Returns
    -------
    str
        64 hexadecimal digits.
    """
    root = PACKAGE_ROOT if root is None else Path(root)
    files: set[Path] = set()
    for part in parts:
        p = root / part
        files.update(p.rglob("*.py") if p.is_dir() else [p])
    return _digest(sorted(files), root)


def _digest(files: list[Path], root: Path) -> str:
    h = hashlib.sha256()
    for f in files:
        rel = f.relative_to(root).as_posix().encode()
        h.update(len(rel).to_bytes(4, "little") + rel)       # length-prefixed: no two lists collide
        data = f.read_bytes()
        h.update(len(data).to_bytes(8, "little") + data)
    return h.hexdigest()


def module_file(name: str, root: Path) -> Path | None:
    """The source file of module ``name`` (``compare.x.y``) under ``root``, None if it is not one
    (a function or class imported with ``from compare.x import y``)."""
    parts = name.split(".")
    if parts[0] != PACKAGE:
        return None
    p = root.joinpath(*parts[1:])
    if (p / "__init__.py").is_file():
        return p / "__init__.py"
    f = p.with_suffix(".py") if len(parts) > 1 else None
    return f if f is not None and f.is_file() else None


def _absolute(node: ast.ImportFrom, module: str, is_package: bool) -> str | None:
    """The absolute module a ``from ... import`` names (relative imports resolved)."""
    if not node.level:
        return node.module
    base = module.split(".") if is_package else module.split(".")[:-1]
    base = base[: len(base) - (node.level - 1)] if node.level > 1 else base
    return ".".join([*base, *([node.module] if node.module else [])]) or None


@functools.lru_cache(maxsize=1024)
def imported_names(source: bytes, module: str, is_package: bool = False) -> frozenset[str]:
    """Every ``compare.*`` module name ``source`` may import (``from m import n`` gives ``m`` and
    ``m.n``: ``n`` may be a submodule), at any depth of the syntax tree.

    Memoised on the source bytes themselves (a pure function of its arguments): a cache key is
    computed per ladder step, and parsing the closure each time would cost a fifth of a second.
    """
    names: set[str] = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = _absolute(node, module, is_package)
            if base:
                names.add(base)
                names.update(f"{base}.{a.name}" for a in node.names if a.name != "*")
    found = set()
    for n in names:
        parts = n.split(".")
        if parts[0] == PACKAGE:         # importing a.b.c runs a/__init__ and a/b/__init__ too
            found.update(".".join(parts[:i]) for i in range(1, len(parts) + 1))
    return frozenset(found)


def import_closure(roots: Iterable[str], root: Path | None = None) -> list[Path]:
    """The source files of the modules ``roots`` and of every package module they import,
    transitively, sorted.

    Parameters
    ----------
    roots
        Module names, e.g. ``("compare.reference.render",)``.
    root
        The package folder (default :data:`PACKAGE_ROOT`; a test passes an edited copy).
    """
    root = PACKAGE_ROOT if root is None else Path(root)
    seen: dict[str, Path] = {}
    todo = list(roots)
    for r in roots:
        parts = r.split(".")
        todo.extend(".".join(parts[:i]) for i in range(1, len(parts)))
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        f = module_file(name, root)
        if f is None:
            continue
        seen[name] = f
        todo.extend(imported_names(f.read_bytes(), name, f.name == "__init__.py") - seen.keys())
    return sorted(set(seen.values()))


def _data_files(modules: list[Path]) -> set[Path]:
    """Non-Python files beside ``modules``: in their folders, and in sub-folders that are not packages."""
    out: set[Path] = set()
    for folder in {m.parent for m in modules}:
        stack = [folder]
        while stack:
            d = stack.pop()
            for p in d.iterdir():
                if p.is_dir() and p.name != "__pycache__" and not (p / "__init__.py").exists():
                    stack.append(p)
                elif p.is_file() and p.suffix not in (".py", ".pyc"):
                    out.add(p)
    return out


def closure_fingerprint(roots: Iterable[str], root: Path | None = None) -> str:
    """sha256 of the files of :func:`import_closure` (and their data files): the key of the code
    that computes what ``roots`` compute. 64 hexadecimal digits."""
    root = PACKAGE_ROOT if root is None else Path(root)
    modules = import_closure(roots, root)
    return _digest(sorted(set(modules) | _data_files(modules)), root)
