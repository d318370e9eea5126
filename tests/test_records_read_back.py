"""Records read back typed: every file the package writes returns as the record that wrote it.

``from_json(cls, to_json(record)) == record`` for summary.json (read from a real run), check.json
and the stability study; a key the class does not have is refused with its path; the check
record's classes and its JSON Schema have the same fields.
"""

from __future__ import annotations

import json
from pathlib import Path

import jsonschema
import pytest
from test_records import _resolve

from compare.core.errors import InputError
from compare.core.records import (
    CHECK_SCHEMA_DEFS,
    CheckRecord,
    MovedRow,
    Summary,
    field_names,
    from_json,
    to_json,
)
from compare.experiment.regression import CHECK_SCHEMA, CHECK_SCHEMA_VERSION, read_check, write_check

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("cls", list(CHECK_SCHEMA_DEFS), ids=lambda c: c.__name__)
def test_check_record_fields_are_the_schema_properties(cls):
    node = _resolve(json.loads(CHECK_SCHEMA.read_text()), CHECK_SCHEMA_DEFS[cls])
    assert set(node["properties"]) == set(field_names(cls)) == set(node["required"])


def _check_record(**kw) -> CheckRecord:
    moved = [MovedRow(scene="s", variant="phong-linear-t8", mask="all", statistic="mean", baseline=1.5,
                      new=None, difference=None, allowed=0.04, maps="s/variants/x/maps.exr")]
    return CheckRecord(**{"schema_version": CHECK_SCHEMA_VERSION, "baseline": "b.json", "checked": 12,
                          "moved": moved, "notes": ["s/new: new variant"], "run": "out/run", **kw})


def test_check_json_round_trips_typed(tmp_path):
    record = _check_record()
    write_check(record, tmp_path / "check.json")
    back = read_check(tmp_path / "check.json")
    assert back == record and isinstance(back.moved[0], MovedRow)
    jsonschema.validate(json.loads((tmp_path / "check.json").read_text()), json.loads(CHECK_SCHEMA.read_text()))


@pytest.mark.parametrize("edit, words", [
    (lambda d: d.update(schema_version=99), "schema_version 99"),
    (lambda d: d["moved"][0].update(extra=1), "moved/0"),
    (lambda d: d.pop("checked"), "checked"),
])
def test_a_bad_check_json_is_an_input_error_naming_where(tmp_path, edit, words):
    doc = to_json(_check_record())
    edit(doc)
    (tmp_path / "check.json").write_text(json.dumps(doc))
    with pytest.raises(InputError, match=words):
        read_check(tmp_path / "check.json")


def test_an_unknown_key_is_refused_with_its_path():
    doc = to_json(_check_record())
    doc["moved"][0]["colour"] = "red"
    with pytest.raises(ValueError, match=r"colour.*\$\.moved\[0\]"):
        from_json(CheckRecord, doc)


@pytest.mark.reference
def test_a_run_summary_reads_back_as_the_records_it_was_written_from(tmp_path):
    from compare.experiment.plan import ExperimentSettings
    from compare.experiment.run import run_scenes
    from compare.experiment.summary_file import read_summary
    settings = ExperimentSettings(quick=True, quick_width=24, quick_spp=16, warmup=0, repeats=1, include_gl=False)
    written = run_scenes([ROOT / "scenes" / "diffuse_sphere.toml"], out_dir=tmp_path / "run", settings=settings,
                         progress=False)
    summary = read_summary(tmp_path / "run")
    assert isinstance(summary, Summary)
    assert type(summary.scenes[0].variants[0]).__name__ == "VariantRecord"
    assert to_json(summary) == json.loads((tmp_path / "run" / "summary.json").read_text()) == written


def test_a_stability_case_with_an_unknown_key_is_refused():
    # the study's own file is read back in tests/test_stability_study.py
    from compare.core.records import StabilityStudyRecord
    doc = {"schema_version": 1, "provenance": {"commit": "x"}, "settings": {"cases": ["a"]},
           "thresholds": {"f32_vs_f64": 1.0}, "cases": [{"name": "a", "colour": 1}], "counts": {"stable": 1},
           "wall_s": 0.5}
    with pytest.raises(ValueError, match=r"\$\.cases\[0\]"):
        from_json(StabilityStudyRecord, doc)
