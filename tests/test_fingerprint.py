"""compare.core.fingerprint: the source hash that keys the caches changes with the code."""

from __future__ import annotations

import shutil

import pytest

import compare.core.fingerprint as fp


def test_fingerprint_changes_with_any_source_byte(tmp_path, monkeypatch):
    pkg = tmp_path / "pkg"
    (pkg / "reference").mkdir(parents=True)
    (pkg / "reference" / "a.py").write_text("x = 1\n")
    (pkg / "other.py").write_text("y = 1\n")
    monkeypatch.setattr(fp, "PACKAGE_ROOT", pkg)
    before = fp.source_fingerprint(("reference",))
    whole = fp.source_fingerprint()
    (pkg / "other.py").write_text("y = 2\n")          # outside the part: the part's hash holds
    assert fp.source_fingerprint(("reference",)) == before
    assert fp.source_fingerprint() != whole
    (pkg / "reference" / "a.py").write_text("x = 2\n")   # inside: it moves
    assert fp.source_fingerprint(("reference",)) != before


def test_reference_cache_key_covers_its_sources():
    from compare.reference import REFERENCE_SOURCES
    for name in REFERENCE_SOURCES:
        assert fp.module_file(name, fp.PACKAGE_ROOT) is not None, name


@pytest.fixture(scope="module")
def package_copy(tmp_path_factory):
    """A copy of the package's source (no byte-code), to edit without touching the real one."""
    dst = tmp_path_factory.mktemp("pkg") / "compare"
    shutil.copytree(fp.PACKAGE_ROOT, dst, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    return dst


def _edit(path, package_copy, key):
    """``key(package_copy)`` before and after appending a comment to ``path`` (restored after)."""
    f = package_copy / path
    text = f.read_text()
    before = key(package_copy)
    f.write_text(text + "\n# an edit\n")
    try:
        return before, key(package_copy)
    finally:
        f.write_text(text)


def _reference_key(root):
    from compare.reference.render import reference_code_fingerprint
    return reference_code_fingerprint(root)


def _variant_key(root):
    from compare.experiment.variant_cache import code_fingerprint
    return code_fingerprint(root)


# metrics/delta_e.py drives the reference's noise stop rule (the halves' p95 ΔE00) and
# scene/features.py its left-out features: neither was in the old hand-kept list of sources
@pytest.mark.parametrize("path", ["metrics/delta_e.py", "scene/features.py", "reference/passes.py",
                                  "core/colour.py", "reference/__init__.py", "reference/fog_path.py"])
def test_editing_a_module_the_reference_imports_changes_its_key(path, package_copy):
    before, after = _edit(path, package_copy, _reference_key)
    assert before != after


# (the heuristic is in the reference's closure: the model step's plugins call its OpenGL kernels)
@pytest.mark.parametrize("path", ["experiment/tasks.py", "report/page.py", "gl/render.py"])
def test_a_module_the_reference_never_imports_keeps_its_key(path, package_copy):
    # the closure is computed, not the whole package: editing the heuristic or the page
    # must not throw away every converged reference
    before, after = _edit(path, package_copy, _reference_key)
    assert before == after


@pytest.mark.parametrize("path", ["heuristic/lighting.py", "metrics/pooling.py", "gl/render.py",
                                  "experiment/tasks.py", "report/schema/summary.schema.json"])
def test_editing_what_a_variant_runs_changes_its_key(path, package_copy):
    before, after = _edit(path, package_copy, _variant_key)
    assert before != after


def test_closure_follows_imports_inside_functions(tmp_path):
    pkg = tmp_path / "compare"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "sub" / "a.py").write_text("def f():\n    from . import b\n    from compare.c import g\n")
    (pkg / "sub" / "b.py").write_text("")
    (pkg / "c.py").write_text("def g(): pass\n")
    (pkg / "d.py").write_text("")                       # imported by nobody
    files = [p.relative_to(pkg).as_posix() for p in fp.import_closure(["compare.sub.a"], pkg)]
    assert files == ["__init__.py", "c.py", "sub/__init__.py", "sub/a.py", "sub/b.py"]
