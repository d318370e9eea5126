"""compare.core.records against the JSON Schema of summary.json, and ExperimentSettings round trips.

The schema is written by hand (it carries ranges and patterns a dataclass does not), so these
tests tie the two: a field added to a record and not to the schema, or the other way round,
fails here rather than in a baseline.
"""

from __future__ import annotations

import math
from dataclasses import fields

import jsonschema
import pytest

from compare.core.records import (
    SCHEMA_DEFS,
    ConvergenceLevel,
    EncodingStudyRecord,
    ImageSize,
    NoiseFloorRecord,
    ReferenceRecord,
    SceneRecord,
    Summary,
    VariantRecord,
    field_names,
    to_json,
)
from compare.experiment.plan import ExperimentSettings
from compare.experiment.summary_file import SCHEMA_VERSION, load_schema


def _resolve(schema: dict, pointer: str) -> dict:
    node = schema
    for part in [p for p in pointer.split("/") if p]:
        node = node[part]
    return node


@pytest.mark.parametrize("cls", list(SCHEMA_DEFS), ids=lambda c: c.__name__)
def test_record_fields_are_the_schema_properties(cls):
    node = _resolve(load_schema(), SCHEMA_DEFS[cls])
    assert set(node["properties"]) == set(field_names(cls)), cls.__name__
    # every field is always written (null when it does not apply), so all are required
    assert set(node["required"]) == set(field_names(cls)), cls.__name__


def test_settings_schema_lists_every_experiment_setting():
    props = load_schema()["properties"]["settings"]["properties"]
    assert set(props) == {f.name for f in fields(ExperimentSettings)} | {"cache", "scheduler"}


def test_experiment_settings_round_trip_every_field():
    # non-default values in every field: a field as_dict forgot would come back as its default
    s = ExperimentSettings(quick=True, quick_width=17, quick_spp=9, warmup=3, repeats=7, seed=11,
                           include_gl=False, reference_max_time_s=1.5, quick_reference_max_time_s=0.5)
    d = s.as_dict()
    assert {f.name for f in fields(ExperimentSettings)} == set(d)
    assert ExperimentSettings.from_dict({**d, "cache": True, "scheduler": None}) == s
    assert ExperimentSettings.from_dict(d, repeats=1).repeats == 1


def _level(spp: int) -> ConvergenceLevel:
    return ConvergenceLevel(spp=spp, seed=1, wall_s=0.1, wall_s_total=0.2,
                            stats={"all": {"mean": 1.0, "median": 1.0, "p95": 2.0, "p99": 2.0, "max": 3.0}},
                            split={"dL": 0.1, "dC": float("nan"), "dH": 0.0},
                            files={"image": "s/reference/spp4/image.exr"})


def test_a_minimal_summary_validates_and_nan_becomes_null():
    c = _level(4)
    ref = ReferenceRecord(spp=16, seed=0, max_time_s=None, stop_reason="spp budget", variant="v",
                          integrator="direct", wall_s=0.5, wall_s_total=0.6,
                          noise_floor=NoiseFloorRecord(mean=0.1, p95=0.2), settings={}, cached=False,
                          pass_times_s=[0.25, 0.25], convergence=[c], files={"image": "s/reference/image.exr"})
    level_variant = VariantRecord(id="reference-spp4", renderer="reference", settings={"spp": 4, "seed": 1},
                                  wall_s=c.wall_s, stats=c.stats, split=c.split, files=c.files)
    scene = SceneRecord(name="s", file="s.toml", description="", image=ImageSize(width=4, height=2),
                        objects=[], features={}, sweep_axes={}, left_out={}, reference=ref,
                        variants=[level_variant], encoding_study=EncodingStudyRecord(encodings={}, seed=0),
                        stage_s={})
    settings = {**ExperimentSettings().as_dict(), "cache": False, "scheduler": None}
    prov = {"packages": {}, "git": {"commit": None, "dirty": None}, "machine": {"cpu": "", "cpus": 1, "python": ""},
            "started_utc": "2026-01-01T00:00:00Z", "wall_s": 1.0, "seeds": {}}
    doc = to_json(Summary(schema_version=SCHEMA_VERSION, provenance=prov, settings=settings, scenes=[scene]))
    jsonschema.Draft202012Validator(load_schema()).validate(doc)
    v = doc["scenes"][0]["variants"][0]
    assert v["split"]["dC"] is None and not math.isnan(v["split"]["dL"])
    assert v["wall_s_iqr"] is None and v["banding"] is None       # written, as null, not absent
