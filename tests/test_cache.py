"""The shared cache: one key builder, atomic entries, schema-checked records, stale temporaries."""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import numpy as np
import pytest

from compare.core import diskcache as cache
from compare.core.errors import CacheError

SCHEMA = {"type": "object", "required": ["n"], "properties": {"n": {"type": "integer", "minimum": 0}}}


def test_entry_round_trip(tmp_path: Path):
    assert cache.write_entry(tmp_path, "ab" * 16, {"a.bin": b"\x00\x01", "b.bin": lambda p: p.write_bytes(b"x")},
                             {"n": 3})
    e = cache.read_entry(tmp_path, "ab" * 16, SCHEMA, required_files=("a.bin",))
    assert e.record == {"n": 3} and e.files["a.bin"].read_bytes() == b"\x00\x01"
    assert cache.read_entry(tmp_path, "cd" * 16, SCHEMA) is None          # absent: no entry, no error
    assert [p.name for p in tmp_path.iterdir()] == ["ab" * 16]             # no temporary left


@pytest.mark.parametrize("damage, fragment", [
    (lambda d: (d / "entry.json").write_text("{}"), "'format' is a required property"),
    (lambda d: (d / "entry.json").write_text("{not json"), "unreadable cache entry"),
    (lambda d: (d / "entry.json").unlink(), "entry.json: cache file unreadable (No such file"),
    (lambda d: _edit(d, lambda doc: doc.update(record={})), "$.record: 'n' is a required property"),
    (lambda d: _edit(d, lambda doc: doc.update(record={"n": -1})), "$.record.n"),
    (lambda d: _edit(d, lambda doc: doc.update(key="00" * 16)), "is not the entry's key"),
    (lambda d: (d / "a.bin").write_bytes(b"\x00"), "does not match its recorded SHA-256"),
    (lambda d: (d / "a.bin").unlink(), "No such file"),
    # a record that still fits its schema but says something else: caught by its hash
    (lambda d: _edit(d, lambda doc: doc["record"].update(n=4)), "$.record: does not match its recorded SHA-256"),
    (lambda d: _edit(d, lambda doc: doc.pop("record_sha256")), "'record_sha256' is a required property"),
    # files that would hang a read (a FIFO without a writer) or feed it without end (/dev/zero)
    (lambda d: _replace(d / "a.bin", lambda p: os.mkfifo(p)), "not a regular file (a FIFO)"),
    (lambda d: _replace(d / "a.bin", lambda p: os.symlink("/dev/zero", p)), "a symbolic link, not followed"),
    (lambda d: _replace(d / "entry.json", lambda p: os.mkfifo(p)), "not a regular file (a FIFO)"),
    (lambda d: _replace(d / "a.bin", lambda p: os.mkdir(p)), "not a regular file (a directory)"),
])
def test_an_entry_that_cannot_be_trusted_is_refused(tmp_path: Path, damage, fragment):
    key = "ab" * 16
    cache.write_entry(tmp_path, key, {"a.bin": b"\x00\x01"}, {"n": 3})
    damage(tmp_path / key)
    with pytest.raises(CacheError) as info:
        cache.read_entry(tmp_path, key, SCHEMA)
    assert fragment in str(info.value)
    # the next write replaces it and the entry is trusted again
    assert cache.write_entry(tmp_path, key, {"a.bin": b"\x00\x01"}, {"n": 3})
    assert cache.read_entry(tmp_path, key, SCHEMA).record == {"n": 3}


def test_an_entry_that_is_a_link_is_refused(tmp_path: Path):
    key, elsewhere = "ab" * 16, tmp_path / "elsewhere"
    cache.write_entry(elsewhere, key, {"a.bin": b"\x00"}, {"n": 3})
    (tmp_path / "root").mkdir()
    os.symlink(elsewhere / key, tmp_path / "root" / key)
    with pytest.raises(CacheError, match="must be a directory, not a link"):
        cache.read_entry(tmp_path / "root", key, SCHEMA)


def test_a_record_with_tuples_and_numpy_values_is_trusted_on_reading(tmp_path: Path):
    # the record is hashed as it reads back (JSON lists, plain numbers), not as it was passed
    key = "ab" * 16
    record = {"n": np.int64(3), "t": (1, 2), "x": np.float32(0.5), "nan": float("nan")}
    assert cache.write_entry(tmp_path, key, {"a.bin": b"\x00"}, record)
    e = cache.read_entry(tmp_path, key, SCHEMA)
    assert e.record["t"] == [1, 2] and e.record["x"] == 0.5 and np.isnan(e.record["nan"])


def _replace(path: Path, make) -> None:
    path.unlink()
    make(path)


def _edit(d: Path, change) -> None:
    doc = json.loads((d / "entry.json").read_text())
    change(doc)
    (d / "entry.json").write_text(json.dumps(doc))


def test_stale_temporaries_are_removed_young_ones_kept(tmp_path: Path):
    """Only temporaries older than STALE_TMP_S: a younger one may be another process writing."""
    old_dir, old_file, young = tmp_path / ".tmp-aa-1-x", tmp_path / ".tmp-bb.json-x", tmp_path / ".tmp-cc-2-y"
    old_dir.mkdir()
    (old_dir / "image.exr").write_bytes(b"half")
    old_file.write_text("{")
    young.mkdir()
    past = time.time() - cache.STALE_TMP_S - 60
    for p in (old_dir / "image.exr", old_dir, old_file):
        os.utime(p, (past, past))
    removed = cache.remove_stale_tmp(tmp_path)
    assert sorted(p.name for p in removed) == [old_dir.name, old_file.name]
    assert not old_dir.exists() and not old_file.exists() and young.exists()
    # a write clears stale temporaries by itself
    os.utime(young, (past, past))
    cache.write_entry(tmp_path, "ab" * 16, {"a.bin": b"1"}, {"n": 1})
    assert not young.exists()


def test_a_writer_still_filling_its_directory_is_not_stale(tmp_path: Path):
    d = tmp_path / ".tmp-aa-1-x"
    d.mkdir()
    past = time.time() - cache.STALE_TMP_S - 60
    os.utime(d, (past, past))                   # the directory is old, the file being copied is not
    (d / "image.exr").write_bytes(b"growing")
    assert cache.remove_stale_tmp(tmp_path) == [] and d.exists()


def test_the_key_covers_parts_and_array_bytes_dtype_and_shape():
    a = np.arange(6, dtype=np.float32)
    k = cache.cache_key({"x": 1}, a)
    assert k == cache.cache_key({"x": 1}, a.copy()) and len(k) == 64
    assert k != cache.cache_key({"x": 2}, a)
    assert k != cache.cache_key({"x": 1}, a.reshape(2, 3))                  # same bytes, other shape
    assert k != cache.cache_key({"x": 1}, a.view(np.int32))                 # same bytes, other dtype
    b = a.copy()
    b[5] = np.nextafter(b[5], np.float32(10))
    assert k != cache.cache_key({"x": 1}, b)                                 # one ulp of one pixel


# ------------------------------------------------------------------------ the variant cache in a task

def _item(tmp_path: Path) -> dict:
    from compare.experiment.plan import Variant
    from compare.experiment.variant_cache import code_fingerprint
    from compare.heuristic import render_heuristic
    from compare.scene.load import loads_scene

    scene = loads_scene('name = "t"\n[image]\nwidth = 8\nheight = 6\n[[lights]]\n[[objects]]\nshape = "sphere"\n')
    reference = render_heuristic(scene, shading="phong", workflow="linear")
    v = Variant(id="gouraud-linear-blinn-t32", renderer="heuristic",
                settings={"shading": "gouraud", "workflow": "linear", "specular": None, "tessellation": None})
    return {"scene": scene, "variant": v, "reference": reference, "warmup": 0, "repeats": 1,
            "dir": str(tmp_path / "out"), "rel": "t", "cache_dir": str(tmp_path / "variants"),
            "code": code_fingerprint()}


def test_an_invalid_variant_record_is_re_measured_and_replaced_with_a_note(tmp_path: Path):
    from compare.experiment.tasks import variant_task
    from compare.experiment.variant_cache import variant_cache_key

    item = _item(tmp_path)
    first = variant_task(item).record
    assert first.cached is False and not any("cache" in n for n in first.notes or [])
    assert variant_task(item).record.cached is True                   # the control: a valid entry is reused
    entry = Path(item["cache_dir"]) / variant_cache_key(item) / "entry.json"
    doc = json.loads(entry.read_text())
    doc["record"] = {}                                                # parses, but is not a variant record
    entry.write_text(json.dumps(doc))
    again = variant_task(item).record
    assert again.cached is False
    note = next(n for n in again.notes if "cache" in n)
    assert "invalid cache entry re-measured; the entry replaced" in note and "'id' is a required property" in note
    assert again.stats["all"]["mean"] == pytest.approx(first.stats["all"]["mean"])
    fixed = variant_task(item).record                                 # the replaced entry is trusted
    assert fixed.cached is True and not any("cache" in n for n in fixed.notes or [])


def test_an_invalid_entry_that_cannot_be_replaced_is_said(tmp_path: Path, monkeypatch):
    from compare.experiment import variant_cache
    from compare.experiment.tasks import variant_task
    from compare.experiment.variant_cache import variant_cache_key

    item = _item(tmp_path)
    variant_task(item)
    entry = Path(item["cache_dir"]) / variant_cache_key(item) / "entry.json"
    entry.write_text("{}")
    monkeypatch.setattr(variant_cache, "store", lambda *a, **k: False)      # a read-only entry
    note = next(n for n in variant_task(item).record.notes if "cache" in n)
    assert "could not be replaced (it stays invalid)" in note


def test_the_scene_notes_say_each_invalid_entry_once():
    from types import SimpleNamespace

    from compare.experiment.run import cache_notes
    bad = {"cache": {"corrupt": "k/entry.json: damaged", "not_replaced": True}, "ladder_step": "brdf"}
    results = [SimpleNamespace(extras=bad, spp=32), SimpleNamespace(extras=bad, spp=32),      # met twice
               SimpleNamespace(extras={"cache": {"hit": True}}, spp=32)]
    variant = SimpleNamespace(id="v", notes=["invalid cache entry re-measured; the entry replaced: x", "other"])
    notes = cache_notes(results, [variant])
    said = ("reference (brdf, 32 spp): invalid cache entry re-rendered; the entry could not be "
            "replaced (it stays invalid): k/entry.json: damaged")
    assert notes == [said, "variant v: invalid cache entry re-measured; the entry replaced: x"]
