"""compare.core.fingerprint: the source hash that keys the caches changes with the code."""

from __future__ import annotations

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
    for part in REFERENCE_SOURCES:
        assert (fp.PACKAGE_ROOT / part).exists(), part
