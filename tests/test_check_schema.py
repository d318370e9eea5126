"""Baselines of the wrong shape: the JSON Schema's first violation, with its JSON path, and exit 2."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from compare.cli import main
from compare.core.errors import InputError
from compare.experiment.regression import read_baseline

ENTRY = {"value": 1.0, "tolerance": {"abs": 0.1, "rel": 0.0, "source": "noise_floor"}}


def _doc(**scene) -> dict:
    sc = {"name": "s", "file": "s.toml", "variants": {"v": {"all": {"mean": ENTRY}}}, **scene}
    return {"schema_version": 1, "kind": "compare-baseline", "settings": {"quick": True}, "scenes": [sc]}


def _text(doc: dict) -> str:
    return json.dumps(doc)


CASES = [
    ("scene is a number", _text({**_doc(), "scenes": [1]}), "$.scenes[0]", "not of type 'object'"),
    ("variants is a list", _text(_doc(variants=[])), "$.scenes[0].variants", "not of type 'object'"),
    ("a statistic is a number", _text(_doc(variants={"v": {"all": {"mean": 5}}})),
     "$.scenes[0].variants.v.all.mean", "not of type 'object'"),
    ("file is a number", _text(_doc(file=5)), "$.scenes[0].file", "not of type 'string'"),
    ("settings is a number", _text({**_doc(), "settings": 5}), "$.settings", "not of type 'object'"),
    ("a 401-digit value", _text(_doc()).replace('"value": 1.0', '"value": 1' + "0" * 400),
     "$.scenes[0].variants.v.all.mean.value", "greater than the maximum"),
    ("a negative tolerance", _text(_doc(variants={"v": {"all": {"mean": {**ENTRY, "tolerance": {"abs": -1}}}}})),
     "$.scenes[0].variants.v.all.mean.tolerance.abs", "less than the minimum"),
    ("missing file", _text({**_doc(), "scenes": [{"name": "s", "variants": {}}]}), "$.scenes[0]",
     "'file' is a required property"),
    ("100,000 nested [", '{"kind": "compare-baseline", "scenes": ' + "[" * 100_000 + "]" * 100_000 + "}", None,
     "nested too deeply"),
    ("a 5,001-digit integer", _text(_doc()).replace('"value": 1.0', '"value": 1' + "0" * 5000), None,
     "not a JSON baseline"),
    ("NaN", _text(_doc()).replace('"value": 1.0', '"value": NaN'), None, "NaN is not a number"),
]


@pytest.mark.parametrize("case,text,json_path,fragment", CASES, ids=[c[0] for c in CASES])
def test_first_violation_with_its_json_path(tmp_path: Path, case, text, json_path, fragment):
    p = tmp_path / "b.json"
    p.write_text(text)
    with pytest.raises(InputError) as info:
        read_baseline(p)
    msg = str(info.value)
    assert msg.startswith(f"{p}: ")
    if json_path is not None:
        assert msg.startswith(f"{p}: {json_path}: ")
    assert fragment in msg
    assert len(msg) < 800 and "\n" not in msg


def test_the_committed_baseline_is_valid():
    """The control: the suite's baseline passes the schema (so the schema is not simply too strict)."""
    path = Path(__file__).resolve().parents[1] / "baselines" / "quick.json"
    doc = read_baseline(path)
    assert doc["scenes"]


@pytest.mark.parametrize("case", ["scene is a number", "100,000 nested [", "a 5,001-digit integer"])
def test_cli_exits_2_with_one_line(tmp_path: Path, capsys, case):
    text = next(c[1] for c in CASES if c[0] == case)
    p = tmp_path / "b.json"
    p.write_text(text)
    rc = main(["check", "--baseline", str(p), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1 and err.startswith("error: ")
    assert not (tmp_path / "out").exists()


def test_a_directory_as_baseline(tmp_path: Path):
    with pytest.raises(InputError, match="is a directory"):
        read_baseline(tmp_path)


def test_a_scene_file_that_is_a_directory(tmp_path: Path):
    from compare.experiment.regression import scene_paths
    (tmp_path / "s.toml").mkdir()
    with pytest.raises(InputError, match=r"\$\.scenes\[0\]\.file: .*is a directory"):
        scene_paths(_doc(), tmp_path / "b.json")


@pytest.mark.parametrize("text", [b"[1]", b"[" * 100_000, b'{"a": 1' + b"0" * 5000 + b"}", b"\xff"],
                         ids=["a list", "100,000 nested [", "a 5,001-digit integer", "not UTF-8"])
def test_a_bad_summary_json_is_an_input_error(tmp_path: Path, text: bytes):
    """report --rebuild reads summary.json back: the same shapes give InputError, not a traceback."""
    from compare.experiment.summary_file import read_summary
    (tmp_path / "summary.json").write_bytes(text)
    with pytest.raises(InputError) as info:
        read_summary(tmp_path)
    assert str(info.value).startswith(str(tmp_path / "summary.json")) and len(str(info.value)) < 400
