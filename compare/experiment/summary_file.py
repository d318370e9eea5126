"""The ``summary.json`` file: schema version, assembly, validation, CSV, read/write (docs/report.md).

``summary.json`` is the record of a run; ``index.html`` and ``summary.csv`` are derived from it
(and the EXR files) alone, so a report can be rebuilt, and any plot redrawn, without rendering.
The JSON Schema lives in ``compare/report/schema/summary.schema.json``.
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path
from typing import Any

from compare.analysis.heuristic_chain import HEURISTIC_LINKS
from compare.core.errors import InputError
from compare.core.imageio import atomic_write_text
from compare.core.provenance import provenance
from compare.core.records import SceneRecord, Summary, from_json
from compare.reference.ladder import STEP_NAMES

#: 2: every record field is always written (``null`` when it does not apply), the pooled
#: fraction above 2.3 is ``frac_above_2_3`` at its source, records are :mod:`compare.core.records`.
SCHEMA_VERSION = 2
SCHEMA_PATH = Path(__file__).resolve().parents[1] / "report" / "schema" / "summary.schema.json"

#: Statistics of each mask copied into ``summary.csv`` (mask "all"), in column order.
CSV_STATS = ("mean", "median", "p95", "p99", "max", "frac_above_1", "frac_above_2",
             "noise_floor_p95", "resolved")
#: Masks whose mean and p95 also get CSV columns.
CSV_MASKS = ("interior", "silhouette", "background")


def build_summary(scenes: list[SceneRecord], *, settings: dict[str, Any], started: float,
                  wall_s: float) -> Summary:
    """Assemble the summary of a run (``scenes`` are the per-scene records of the runner)."""
    prov = provenance(started)
    prov["wall_s"] = wall_s
    prov["seeds"] = {s.name: {"reference": s.reference.seed,
                              "convergence": [c.seed for c in s.reference.convergence],
                              "encoding_dither": s.encoding_study.seed} for s in scenes}
    return Summary(schema_version=SCHEMA_VERSION, provenance=prov, settings=settings, scenes=scenes)


def load_schema() -> dict[str, Any]:
    return json.loads(SCHEMA_PATH.read_text())


def validate_summary(summary: dict[str, Any]) -> None:
    """Raise :class:`InputError` naming the first violation of the schema (JSON path + message)."""
    import jsonschema

    validator = jsonschema.Draft202012Validator(load_schema())
    errors = sorted(validator.iter_errors(summary), key=lambda e: list(e.absolute_path))
    if errors:
        e = errors[0]
        where = "/".join(str(p) for p in e.absolute_path) or "(root)"
        raise InputError(f"summary.json does not match schema version {SCHEMA_VERSION}: "
                         f"at {where}: {e.message} ({len(errors)} error(s))")


#: Statistics of mask "all" whose 95 % interval gets ``_ci95_lo`` / ``_ci95_hi`` columns.
CSV_INTERVALS = ("mean", "p95")


def _number(x: Any) -> int | float | None:
    """``x`` if it is a number (not a bool), else None: a CSV column holds one kind of value."""
    return x if isinstance(x, (int, float)) and not isinstance(x, bool) else None


def _banding_columns(v: dict[str, Any]) -> dict[str, Any]:
    b = v.get("banding") or {}
    return {"banding_score": b.get("banding_score"), "banded": b.get("banded"),
            "cambi_score": (b.get("cambi") or {}).get("score")}


def summary_csv(summary: dict[str, Any]) -> str:
    """One row per scene x variant: settings, wall time, pooled ΔE00 of mask "all" (+ others).

    ``tessellation`` is numeric (empty for exact or file geometry; ``tessellation_source`` says
    which); ``all_<stat>_ci95_lo/hi`` are the 95 % interval of :data:`CSV_INTERVALS`."""
    cols = ["scene", "variant", "renderer", "shading", "workflow", "specular", "tessellation", "spp",
            "wall_s", "wall_s_iqr", "compile_s", "cached"]
    cols += [f"all_{k}" for k in CSV_STATS]
    cols += [f"all_{k}_ci95_{e}" for k in CSV_INTERVALS for e in ("lo", "hi")]
    cols += ["banding_score", "banded", "cambi_score", "tessellation_source"]
    cols += [f"{m}_{k}" for m in CSV_MASKS for k in ("mean", "p95")]
    cols += ["dL", "dC", "dH", "flip_mean"]
    # the error budget: mean ΔE00 (all pixels) of the link ending at each heuristic link's image
    # (empty where the variant does not take it) and at each ladder step
    cols += [f"budget_{t}_mean" for t in (*(lk.name for lk in HEURISTIC_LINKS), *STEP_NAMES)]
    cols += ["budget_frac_over_sum"]
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=cols, lineterminator="\n")
    w.writeheader()
    for s in summary["scenes"]:
        for v in s["variants"]:
            st = v.get("settings", {})
            tess = st.get("effective_tessellation", st.get("tessellation"))
            row = {"scene": s["name"], "variant": v["id"], "renderer": v["renderer"],
                   "shading": st.get("effective_shading", st.get("shading")),
                   "workflow": st.get("effective_workflow", st.get("workflow")),
                   "specular": st.get("effective_specular", st.get("specular")),
                   "tessellation": _number(tess),
                   "tessellation_source": None if tess is None or _number(tess) is not None else tess,
                   "spp": st.get("spp"), "wall_s": v.get("wall_s"), "wall_s_iqr": v.get("wall_s_iqr"),
                   "compile_s": v.get("compile_s"), "cached": v.get("cached"), "flip_mean": v.get("flip_mean"),
                   **_banding_columns(v)}
            stats = v.get("stats") or {}
            for k in CSV_STATS:
                row[f"all_{k}"] = (stats.get("all") or {}).get(k)
            for k in CSV_INTERVALS:
                ci = ((stats.get("all") or {}).get("ci95") or {}).get(k) or [None, None]
                row[f"all_{k}_ci95_lo"], row[f"all_{k}_ci95_hi"] = ci
            for m in CSV_MASKS:
                for k in ("mean", "p95"):
                    row[f"{m}_{k}"] = (stats.get(m) or {}).get(k)
            for k in ("dL", "dC", "dH"):
                row[k] = (v.get("split") or {}).get(k)
            if v.get("budget"):
                for t in [*(v.get("heuristic_links") or []), v["budget"],
                          *((s.get("budget") or {}).get("terms") or [])]:
                    if f"budget_{t['target']}_mean" in cols:
                        row[f"budget_{t['target']}_mean"] = ((t.get("stats") or {}).get("all") or {}).get("mean")
                row["budget_frac_over_sum"] = (v["budget"].get("triangle") or {}).get("frac_over")
            w.writerow(row)
    return buf.getvalue()


LONG_COLUMNS = ("scene", "variant", "renderer", "mask", "statistic", "value", "ci95_lo", "ci95_hi")


def summary_long_csv(summary: dict[str, Any]) -> str:
    """One row per scene x variant x mask x statistic (tidy data for pandas, R, a spreadsheet).

    ``mask`` and ``statistic`` are the JSON's names (``scenes[].variants[].stats.<mask>.<statistic>``);
    ``value`` is the number (booleans such as ``resolved`` as 1/0), ``ci95_lo``/``ci95_hi`` its
    95 % interval where one was computed. Nested entries (``ci95``, ``corrected``, ...) are left
    to the JSON, except ``corrected`` statistics, written as ``corrected_<statistic>``."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(LONG_COLUMNS)
    for s in summary["scenes"]:
        for v in s["variants"]:
            for mask, st in (v.get("stats") or {}).items():
                st = st or {}
                ci = st.get("ci95") or {}
                for k, x in st.items():
                    if isinstance(x, bool):
                        x = int(x)
                    if isinstance(x, (int, float)):
                        lo, hi = ci.get(k) or (None, None)
                        w.writerow([s["name"], v["id"], v["renderer"], mask, k, x, lo, hi])
                for k, x in (st.get("corrected") or {}).items():
                    if isinstance(x, (int, float)) and not isinstance(x, bool):
                        w.writerow([s["name"], v["id"], v["renderer"], mask, f"corrected_{k}", x, None, None])
    return buf.getvalue()


def write_summary(out_dir: Path, summary: dict[str, Any]) -> None:
    """Validate, then write ``summary.json``, ``summary.csv`` and ``summary_long.csv``
    atomically into ``out_dir``."""

    validate_summary(summary)
    out_dir = Path(out_dir)
    atomic_write_text(out_dir / "summary.json", json.dumps(summary, indent=1, allow_nan=False) + "\n")
    atomic_write_text(out_dir / "summary.csv", summary_csv(summary))
    atomic_write_text(out_dir / "summary_long.csv", summary_long_csv(summary))


def read_summary(out_dir: Path) -> Summary:
    """Load, validate and type ``out_dir/summary.json``; InputError naming the file when it is bad.

    Returns the :class:`compare.core.records.Summary` the run wrote (records all the way down;
    ``to_json`` of it gives the file's JSON again).
    """
    path = Path(out_dir) / "summary.json"
    try:
        summary = json.loads(path.read_text())
    except FileNotFoundError:
        raise InputError(f"{path}: no summary.json (run `python -m compare run` or `report` first)") from None
    except (ValueError, RecursionError) as exc:
        # ValueError: not JSON, not UTF-8, or an integer over 4300 digits; RecursionError: nested
        # too deeply to parse. An OSError (permissions, a folder in its place) is the
        # environment's, not the input's: it reaches the CLI as exit 3.
        from compare.core.errors import shorten
        raise InputError(f"{path}: unreadable summary ({shorten(str(exc) or type(exc).__name__, 200)})") from None
    if not isinstance(summary, dict):
        raise InputError(f"{path}: not a summary (expected a JSON object, got {type(summary).__name__})")
    if summary.get("schema_version") != SCHEMA_VERSION:
        raise InputError(f"{path}: schema_version {summary.get('schema_version')!r}, "
                         f"this version reads {SCHEMA_VERSION}")
    validate_summary(summary)
    try:
        return from_json(Summary, summary)
    except ValueError as exc:
        raise InputError(f"{path}: {exc}") from None
