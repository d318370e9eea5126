"""The records the package writes, each defined once: run summary, scene, reference, variant, stability.

Every record is a keyword-only dataclass; :func:`to_json` is the one serialiser (it is
:func:`compare.core.jsonutil.jsonable`: non-finite floats become ``null``, numpy scalars plain
numbers). The JSON Schema of ``summary.json`` (``compare/report/schema/summary.schema.json``)
is checked against these classes by ``tests/test_records.py``: each class's fields are exactly
the properties of its schema definition (:data:`SCHEMA_DEFS`), all of them required, so a field
added here and not there (or the other way round) fails a test instead of a baseline.

Adding a field: add it to the class (with a default if older writers do not know it), to the
schema definition named in :data:`SCHEMA_DEFS`, and to docs/report.md; the field's value is
made where the quantity is computed, and named only there.

Outcomes are explicit: a step that could not run says so in an ``outcome`` field
(:data:`Outcome`) with a ``reason``, never by the presence of a marker key.

Pooled statistics (``stats[mask]``) stay plain dicts: their keys are made by
:mod:`compare.metrics.pooling` (the source of the statistics), and the schema's ``poolstats``
describes them.

Reading back: :func:`from_json` turns a record's JSON form into the record again, typed all the
way down (:class:`Summary` holds :class:`SceneRecord` objects, not dicts), with cattrs
structuring the dataclasses from their annotations and refusing keys a class does not have.
cattrs was chosen over pydantic and msgspec because the records are plain frozen dataclasses
that the writers build and :func:`to_json` serialises: cattrs reads those classes as they are,
where the others want their own model classes. Validation of a file's contents against its JSON
Schema stays with the file's reader (jsonschema), before structuring.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field, fields
from typing import Any, Literal, TypeVar

from compare.core.jsonutil import jsonable

#: What happened to a step that may not run. ``ok``: it ran and its figures are in the record;
#: ``unavailable``: a component is missing on this machine (e.g. no OSMesa); ``refused``: the
#: renderer rejected the settings (an input error, reported with its message); ``error``: it
#: raised while running; ``not_run``: not asked for.
Outcome = Literal["ok", "unavailable", "refused", "error", "not_run"]

#: Mask -> pooled statistics (keys from :mod:`compare.metrics.pooling`, flattened by
#: :func:`compare.experiment.stats_records.normalise_stats`).
Stats = dict[str, dict[str, Any]]


def to_json(record: Any) -> Any:
    """The plain-JSON form of a record (or any nesting of records, dicts and lists)."""
    return jsonable(record)


R = TypeVar("R")


@functools.cache
def _converter():
    import cattrs  # imported on first read: writing records does not need it
    return cattrs.Converter(forbid_extra_keys=True)


def from_json(cls: type[R], data: Any) -> R:
    """The record of class ``cls`` whose JSON form is ``data`` (the inverse of :func:`to_json`).

    Raises
    ------
    ValueError
        ``data`` does not have the shape of ``cls``: a missing or unknown key, a wrong type; the
        message names the path inside ``data`` (from cattrs' error tree).
    """
    import cattrs
    try:
        return _converter().structure(data, cls)
    except cattrs.BaseValidationError as exc:
        where = "; ".join(cattrs.transform_error(exc)[:3])
        raise ValueError(f"not a {cls.__name__}: {where}") from None


def field_names(cls: type) -> tuple[str, ...]:
    """Field names of a record class, in declaration order."""
    return tuple(f.name for f in fields(cls))


# ------------------------------------------------------------------ summary.json


@dataclass(frozen=True, kw_only=True)
class ComparisonFields:
    """The JSON part of a :class:`compare.metrics.Comparison`, shared by every variant record.

    Attributes
    ----------
    stats
        Mask -> pooled ΔE00 statistics.
    split
        ``{"dL", "dC", "dH"}``: mean absolute CIEDE2000 lightness, chroma and hue terms over mask
        ``all`` (None where not computable).
    flip_mean
        Mean LDR-FLIP over the image, or None when not computed.
    banding
        :meth:`compare.metrics.BandingResult.as_dict`, or None when not computed.
    gamut, non_finite, notes, method, referred
        As in :meth:`compare.metrics.Comparison.as_dict` (None for reference levels).
    """

    stats: Stats
    split: dict[str, float | None]
    flip_mean: float | None = None
    banding: dict[str, Any] | None = None
    gamut: dict[str, Any] | None = None
    non_finite: dict[str, int] | None = None
    notes: list[str] | None = None
    method: str | None = None
    referred: str | None = None


@dataclass(frozen=True, kw_only=True)
class TriangleRecord:
    """Where a variant's headline ΔE00 exceeds the sum of its budget chain's links (per pixel).

    ``n`` finite pixels, ``frac_over`` the fraction of them over by more than 1e-3 ΔE00,
    ``max_over`` the largest excess (0 when none): :func:`compare.analysis.budget.triangle_excess`.
    """

    n: int
    frac_over: float
    max_over: float


@dataclass(frozen=True, kw_only=True)
class BudgetTermRecord:
    """One link of the error budget: ΔE00 of ``source``'s image against ``target``'s.

    ``key`` is ``<source>-<target>``; ``effect`` names what the pair isolates; ``skipped`` the
    ladder steps between them that the scene does not render; ``stats`` and ``split`` as in a
    variant, with the floor of both images' noise; ``triangle`` only on a variant's spectral link
    (its whole chain's check). ``group``: ``"heuristic"`` (a heuristic shortcut, measured with the
    heuristic renderer), ``"spectral"`` (the last heuristic image → ``model``) or ``"physical"``
    (a ladder step); ``files``: where its ΔE00 map is (``{"delta_e": path}``, or
    ``{"delta_e": path, "channel": name}`` for a channel of a variant's maps EXR).
    """

    key: str
    source: str
    target: str
    effect: str
    skipped: list[str]
    stats: Stats
    split: dict[str, float | None]
    non_finite: dict[str, int]
    triangle: TriangleRecord | None = None
    group: Literal["heuristic", "spectral", "physical"] | None = None
    files: dict[str, str] | None = None

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> BudgetTermRecord:
        """The record of its JSON form (e.g. a cached variant's)."""
        tri = d.get("triangle")
        return cls(**{**d, "triangle": TriangleRecord(**tri) if isinstance(tri, dict) else tri})


@dataclass(frozen=True, kw_only=True)
class BudgetRecord:
    """The links of a scene's error budget between its rendered ladder steps (every variant's)."""

    terms: list[BudgetTermRecord]


@dataclass(frozen=True, kw_only=True)
class VariantRecord(ComparisonFields):
    """One measured variant: a heuristic or GL render setting, or a reference convergence level.

    Times are seconds of wall-clock time on the recording machine (docs/report.md gives each
    field's definition). Fields that only timed variants have are None for reference levels.
    """

    id: str
    renderer: Literal["heuristic", "gl", "reference"]
    settings: dict[str, Any]
    wall_s: float
    wall_s_iqr: float | None = None
    wall_s_min: float | None = None
    wall_s_max: float | None = None
    samples_s: list[float] | None = None
    first_call_s: float | None = None
    compile_s: float | None = None
    compile_s_source: Literal["renderer", "first_call_minus_median"] | None = None
    compile_s_last_call: float | None = None
    prepare_s: float | None = None
    prepare_s_last_call: float | None = None
    files: dict[str, str]
    cached: bool = False
    measured_utc: str | None = None
    budget: BudgetTermRecord | None = None
    heuristic_links: list[BudgetTermRecord] | None = None


@dataclass(frozen=True, kw_only=True)
class VariantOutcome:
    """What :func:`compare.experiment.tasks.variant_task` returns: the record, or why there is none.

    ``outcome`` is ``ok`` (``record`` set), ``unavailable`` (the renderer is missing here) or
    ``refused`` (the renderer rejected the settings); ``reason`` is the message then.
    """

    id: str
    renderer: str
    outcome: Outcome
    reason: str | None = None
    record: VariantRecord | None = None


@dataclass(frozen=True, kw_only=True)
class ConvergenceLevel:
    """The reference at one lower sample count, compared with the converged reference."""

    spp: int
    seed: int
    wall_s: float
    wall_s_total: float
    stats: Stats
    split: dict[str, float | None]
    files: dict[str, str]


@dataclass(frozen=True, kw_only=True)
class NoiseFloorRecord:
    """Mean and p95 ΔE00 between the two independent halves of the reference's samples."""

    mean: float | None
    p95: float | None


@dataclass(frozen=True, kw_only=True)
class LadderStepRecord:
    """One step of a scene's effect ladder (docs/report.md, ``scenes[].ladder``).

    A step that is not rendered has ``same_as`` (the step whose image it is) and ``reason``;
    its render fields (``spp`` to ``files``) are None.
    """

    name: str
    rendered: bool
    reason: str
    path_traced: bool
    same_as: str | None
    spp: int | None
    integrator: str | None
    noise_floor: NoiseFloorRecord | None
    stop_reason: str | None
    wall_s: float | None
    cached: bool | None
    files: dict[str, str] | None


@dataclass(frozen=True, kw_only=True)
class ReferenceRecord:
    """The converged spectral reference of a scene and its convergence curve."""

    spp: int | None
    seed: int
    max_time_s: float | None
    stop_reason: str | None
    variant: str | None
    integrator: str | None
    wall_s: float
    wall_s_total: float
    noise_floor: NoiseFloorRecord
    settings: dict[str, Any]
    cached: bool
    pass_times_s: list[float] | None
    convergence: list[ConvergenceLevel]
    files: dict[str, str]


@dataclass(frozen=True, kw_only=True)
class EncodingRecord:
    """One framebuffer encoding applied to a converged image (its error against itself), with
    CAMBI of the decoded image (``{"score", "unavailable", "settings"}``; None when not run)."""

    bits: int
    curve: Literal["srgb", "linear", "lstar"]
    dither: bool
    stats: Stats
    banding: dict[str, Any] | None
    cambi: dict[str, Any] | None = None


@dataclass(frozen=True, kw_only=True)
class EncodingStudyRecord:
    """Encoding name -> :class:`EncodingRecord`, the dither's seed, and what image was encoded."""

    encodings: dict[str, EncodingRecord]
    seed: int
    source: str | None = None


@dataclass(frozen=True, kw_only=True)
class ImageSize:
    width: int
    height: int


@dataclass(frozen=True, kw_only=True)
class SceneRecord:
    """Everything a run measured for one scene."""

    name: str
    file: str
    description: str
    image: ImageSize
    objects: list[str]
    features: dict[str, bool]
    sweep_axes: dict[str, list[Any]]
    left_out: dict[str, str]
    reference: ReferenceRecord
    variants: list[VariantRecord]
    encoding_study: EncodingStudyRecord
    stage_s: dict[str, float]
    ladder: list[LadderStepRecord] | None = None
    budget: BudgetRecord | None = None
    #: What this run did that a reader must know: cache entries found invalid and re-rendered
    #: (or that could not be replaced), each said once.
    notes: list[str] | None = None


@dataclass(frozen=True, kw_only=True)
class Summary:
    """``summary.json``: the record of a run (docs/report.md)."""

    schema_version: int
    provenance: dict[str, Any]
    settings: dict[str, Any]
    scenes: list[SceneRecord] = field(default_factory=list)


#: Record class -> JSON pointer of its definition in ``summary.schema.json``.
SCHEMA_DEFS: dict[type, str] = {
    Summary: "",
    SceneRecord: "/$defs/scene",
    ReferenceRecord: "/$defs/scene/properties/reference",
    NoiseFloorRecord: "/$defs/scene/properties/reference/properties/noise_floor",
    ConvergenceLevel: "/$defs/scene/properties/reference/properties/convergence/items",
    VariantRecord: "/$defs/variant",
    EncodingStudyRecord: "/$defs/scene/properties/encoding_study",
    EncodingRecord: "/$defs/scene/properties/encoding_study/properties/encodings/additionalProperties",
    ImageSize: "/$defs/scene/properties/image",
    LadderStepRecord: "/$defs/ladder_step",
    BudgetRecord: "/$defs/scene/properties/budget",
    BudgetTermRecord: "/$defs/budget_term",
    TriangleRecord: "/$defs/budget_term/properties/triangle",
}



# ------------------------------------------------------------------ check.json (docs/check.md)


@dataclass(frozen=True, kw_only=True)
class MovedRow:
    """One statistic that moved (or disappeared) since the baseline.

    ``baseline`` and ``new`` are the statistic's values (None: missing on that side),
    ``difference`` new - baseline (None when one is missing), ``allowed`` the tolerance, ``maps``
    the new run's EXR of the variant's ΔE00 maps, relative to the run's folder (None: none).
    """

    scene: str
    variant: str
    mask: str
    statistic: str
    baseline: float | None
    new: float | None
    difference: float | None
    allowed: float
    maps: str | None = None


@dataclass(frozen=True, kw_only=True)
class CheckRecord:
    """``check.json``: what a regression check compared and what moved.

    ``checked`` counts the statistics compared; ``moved`` lists those beyond their tolerance;
    ``notes`` what was not checked (new variants, links); ``run`` the folder of the new run's
    report; ``baseline`` the baseline file.
    """

    schema_version: int
    kind: Literal["compare-check"] = "compare-check"
    baseline: str
    checked: int
    moved: list[MovedRow]
    notes: list[str]
    run: str


#: Record class -> JSON pointer of its definition in ``check.schema.json``.
CHECK_SCHEMA_DEFS: dict[type, str] = {
    CheckRecord: "",
    MovedRow: "/$defs/moved",
}


# ------------------------------------------------------------------ stability.json
# (docs/stability.md). A step that could not run has ``outcome`` != "ok" and its ``reason``;
# its figures are then None.


@dataclass(frozen=True, kw_only=True)
class PairStats:
    """ΔE00 between two renders of one case, coverage flips and non-finite pixels excluded.

    ``max``, ``p99``, ``mean`` in ΔE00 (None when no pixel is comparable, or the step failed);
    ``pixels`` compared, ``coverage_changed`` and ``nonfinite_excluded`` pixel counts.
    """

    outcome: Outcome = "ok"
    reason: str | None = None
    max: float | None = None
    p99: float | None = None
    mean: float | None = None
    pixels: int = 0
    coverage_changed: int = 0
    nonfinite_excluded: int = 0
    #: pixels whose ΔE00 is non-finite although both renders are finite there (a metric defect)
    nonfinite_metric: int = 0
    #: fraction of the compared pixels with ΔE00 > 5 (the scale cases' criterion)
    frac_above_5: float | None = None


@dataclass(frozen=True, kw_only=True)
class HeuristicCheck:
    """One shading mode of the heuristic renderer on one case."""

    outcome: Outcome = "ok"
    reason: str | None = None
    nonfinite_f32: int = 0
    nonfinite_f64: int = 0
    nonfinite_perturbed: int | None = None
    #: smallest and largest float32 framebuffer value (a clamped render must lie in [0, 1])
    framebuffer_min: float | None = None
    framebuffer_max: float | None = None
    f32_vs_f64: PairStats | None = None
    perturbation: PairStats | None = None
    vs_control: PairStats | None = None
    warnings: list[str] = field(default_factory=list)


@dataclass(frozen=True, kw_only=True)
class GLCheck:
    """Mesa (OSMesa) on one case: its non-finite count and its ΔE00 against the heuristic renderer."""

    outcome: Outcome = "ok"
    reason: str | None = None
    nonfinite: int | None = None
    vs_heuristic: PairStats | None = None
    path: str | None = None
    warnings: list[str] = field(default_factory=list)


@dataclass(frozen=True, kw_only=True)
class ReferenceLevel:
    """The reference at one sample count: non-finite pixels and its half-vs-half noise floor."""

    spp: int
    seed: int
    nonfinite: int
    noise_floor_mean: float | None
    noise_floor_p95: float | None
    variant: str | None
    integrator: str | None


@dataclass(frozen=True, kw_only=True)
class ReferenceCheck:
    """The reference at increasing spp on one case, and the slope of its noise against spp."""

    outcome: Outcome = "ok"
    reason: str | None = None
    levels: list[ReferenceLevel] = field(default_factory=list)
    slope: float | None = None
    nonfinite: int = 0
    warnings: list[str] = field(default_factory=list)


@dataclass(frozen=True, kw_only=True)
class StabilityCaseRecord:
    """One case of the stability study: what each renderer did, the verdict and its reason."""

    name: str
    description: str
    expect_valid: bool | None
    loaded: bool
    load_error: str | None = None
    perturbation_load_error: str | None = None
    heuristic: dict[str, HeuristicCheck] = field(default_factory=dict)
    gl: GLCheck | None = None
    reference: ReferenceCheck | None = None
    #: faces of zero float64 area the mesh builder left out (compare.scene.geometry.zero_area_faces)
    dropped_faces: int = 0
    #: the reference against the control case's reference (scale cases), None where not run
    reference_vs_control: PairStats | None = None
    verdict: str
    reason: str
    wall_s: float


@dataclass(frozen=True, kw_only=True)
class StabilityStudyRecord:
    """``stability.json``: settings, thresholds, every case, verdict counts, provenance."""

    schema_version: int
    provenance: dict[str, Any]
    settings: dict[str, Any]
    thresholds: dict[str, float]
    cases: list[StabilityCaseRecord]
    counts: dict[str, int]
    wall_s: float
