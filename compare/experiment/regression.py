"""Regression check of pooled ΔE statistics against a stored baseline (docs/check.md).

A **baseline** is a JSON file::

    {"schema_version": 1, "kind": "compare-baseline",
     "provenance": {...},                      # who/what/where made it (compare.core.provenance)
     "settings": {"quick": true, ...},         # the run settings the check re-uses
     "scenes": [{"name": "diffuse_sphere",
                 "file": "../scenes/diffuse_sphere.toml",     # relative to the baseline file
                 "noise_floor": {"mean": 0.04, "p95": 0.11},  # of the scene's reference
                 "variants": {"gouraud-linear-blinn-t32": {
                     "all": {"mean": {"value": 1.234, "tolerance": {"abs": 0.04, "rel": 0.0,
                                                                    "source": "noise_floor"}},
                             ...}, ...}, ...}}]}

A statistic *holds* when ``|new - value| <= max(abs, rel * |value|)``. Default tolerances come
from the scene's reference noise floor (:func:`default_tolerance`); a tolerance whose
``source`` is ``"user"`` was written by hand and is kept by ``--update-baseline``.

Besides the variants, ``variants`` holds the error budget's links (:func:`comparisons`):
``budget:<source>-<target>`` for a scene's links between ladder steps and
``budget:<source>-<target>:<variant id>`` for each of a variant's own links (its heuristic links and
its spectral link). Their statistics carry the
noise floor of both images of the pair, so the same default tolerances apply.
"""

from __future__ import annotations

import json
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from compare.core.errors import CacheError, InputError, SceneError, shorten
from compare.core.imageio import atomic_write_text, read_exr, write_png
from compare.core.provenance import provenance
from compare.core.records import CheckRecord, MovedRow, from_json, to_json
from compare.core.textfmt import fmt
from compare.experiment.plan import ExperimentSettings
from compare.experiment.run import run_scenes
from compare.report.check_page import check_html
from compare.report.figures import map_rgb8
from compare.scene import files
from compare.scene.load import load_scene

SCHEMA_VERSION = 1
KIND = "compare-baseline"

#: ΔE-valued statistics and which noise floor bounds their jitter: a re-rendered reference moves
#: each pixel's ΔE by at most about its own noise (triangle inequality), so a mask's mean, median
#: and mean |ΔL|, |ΔC|, |ΔH| move by at most the mask's mean floor and its tails by at most the
#: mask's p95 floor. The floors are the mask's own (``noise_floor_mean``/``noise_floor_p95`` of
#: the stats), else the scene's reference floor.
DELTA_E_STATS = {"mean": "mean", "median": "mean", "p95": "p95", "p99": "p95", "max": "p95",
                 "mean_abs_dL": "mean", "mean_abs_dC": "mean", "mean_abs_dH": "mean"}
#: Fractions of a mask's pixels: one noise floor moves a pixel across a threshold only where it
#: is within the floor of it; 0.01 (1 % of the mask) is ~10 px of a 32 x 32 image, and never less
#: than one pixel of the mask (1/n).
FRACTION_STATS = ("frac_above_1", "frac_above_2", "frac_above_2_3")
FRACTION_ABS = 0.01
#: Floor of every ΔE tolerance: the ΔE maps are float32 (relative rounding 6e-8) and pooled in
#: a different order by another numpy build; 1e-3 ΔE00 is 1000x below the JND and far above that.
MIN_ABS = 1e-3


@dataclass(frozen=True)
class CheckResult:
    """What :func:`check_against_baseline` found.

    ``exit_code`` is 0 when every statistic holds and 1 when something moved; ``moved`` lists
    what moved; ``checked`` counts the statistics compared; ``summary`` is the new run's summary.
    """

    exit_code: int
    moved: tuple[MovedRow, ...]
    checked: int
    summary: dict[str, Any] = field(repr=False, default_factory=dict)
    out_dir: Path | None = None
    notes: tuple[str, ...] = ()


# ----------------------------------------------------------------------------- tolerances


def default_tolerance(statistic: str, mask_stats: dict[str, Any] | None,
                      noise_floor: dict[str, Any] | None = None) -> dict[str, Any] | None:
    """The default tolerance of ``statistic`` of a mask (its pooled ``mask_stats``).

    ΔE statistics: the mask's noise floor (``noise_floor_mean`` or ``noise_floor_p95`` in
    ``mask_stats``, else ``noise_floor["mean"/"p95"]`` of the scene's reference), at least
    :data:`MIN_ABS`. Fractions: :data:`FRACTION_ABS`, at least one pixel (1/``n``). Returns ``{"abs", "rel", "source"}``, or
    None for a value that is not checked (counts, flags, the floors themselves, FLIP).
    """
    if statistic in DELTA_E_STATS:
        which = DELTA_E_STATS[statistic]
        nf = (mask_stats or {}).get(f"noise_floor_{which}")
        if not _finite_number(nf):
            nf = (noise_floor or {}).get(which)
        floor = float(nf) if _finite_number(nf) else 0.0
        return {"abs": max(floor, MIN_ABS), "rel": 0.0, "source": "noise_floor"}
    if statistic in FRACTION_STATS:
        # at least one pixel of the mask may cross the threshold (small masks: 1/n > 1 %)
        n = (mask_stats or {}).get("n")
        one_px = 1.0 / n if _finite_number(n) and n > 0 else 0.0
        return {"abs": max(FRACTION_ABS, one_px), "rel": 0.0, "source": "default"}
    return None


def _finite_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def allowed(value: float, tolerance: dict[str, Any]) -> float:
    """``max(abs, rel * |value|)``: how far a statistic may move."""
    return max(float(tolerance.get("abs", 0.0)), float(tolerance.get("rel", 0.0)) * abs(value))


# ----------------------------------------------------------------------------- baseline file


def _rel_file(file: str, baseline_dir: Path) -> str:
    return os.path.relpath(Path(file).resolve(), baseline_dir.resolve())


BUDGET_PREFIX = "budget:"


def comparisons(scene: dict[str, Any]) -> list[tuple[str, dict[str, Any], str | None]]:
    """``(id, stats, maps file)`` of every comparison of a summary scene a baseline can hold.

    The variants (their ``id``, ΔE maps EXR), the scene's error-budget links between ladder
    steps (``budget:<key>``, no maps file) and each variant's own links, its heuristic links
    then its spectral link (``budget:<key>:<variant id>``; their maps are channels of the
    variant's maps EXR, not the ``delta_e`` a moved-row picture shows, so none is named).
    """
    out = []
    for v in scene.get("variants", []):
        out.append((v["id"], v.get("stats") or {}, (v.get("files") or {}).get("delta_e")))
    for t in (scene.get("budget") or {}).get("terms", []):
        out.append((f"{BUDGET_PREFIX}{t['key']}", t.get("stats") or {}, None))
    for v in scene.get("variants", []):
        for b in [*(v.get("heuristic_links") or []), *([v["budget"]] if v.get("budget") else [])]:
            out.append((f"{BUDGET_PREFIX}{b['key']}:{v['id']}", b.get("stats") or {}, None))
    return out


def build_baseline(summary: dict[str, Any], baseline_dir: Path, *,
                   previous: dict[str, Any] | None = None) -> dict[str, Any]:
    """The baseline document of a run ``summary`` (see the module docstring).

    Tolerances marked ``"source": "user"`` in ``previous`` are carried over.
    """

    user: dict[tuple[str, str, str, str], dict[str, Any]] = {}
    for sc in (previous or {}).get("scenes", []):
        for vid, masks in sc.get("variants", {}).items():
            for mask, stats in masks.items():
                for st, entry in stats.items():
                    tol = entry.get("tolerance", {})
                    if tol.get("source") == "user":
                        user[(sc["name"], vid, mask, st)] = tol
    scenes = []
    for sc in summary["scenes"]:
        nf = (sc.get("reference") or {}).get("noise_floor") or {}
        variants: dict[str, Any] = {}
        for cid, cstats, _ in comparisons(sc):
            masks: dict[str, Any] = {}
            for mask, stats in cstats.items():
                entries = {}
                for st, value in stats.items():
                    tol = user.get((sc["name"], cid, mask, st)) or default_tolerance(st, stats, nf)
                    if tol is None or not _finite_number(value):
                        continue
                    # 7 significant digits: the maps are float32 (6e-8 relative), far below MIN_ABS
                    entries[st] = {"value": float(f"{value:.7g}"),
                                   "tolerance": {**tol, "abs": float(f"{tol['abs']:.4g}")}}
                if entries:
                    masks[mask] = entries
            variants[cid] = masks
        scenes.append({"name": sc["name"], "file": _rel_file(sc["file"], baseline_dir),
                       "noise_floor": {"mean": nf.get("mean"), "p95": nf.get("p95")},
                       "variants": variants})
    prov = provenance(time.time())
    prov["from_run"] = summary.get("provenance", {}).get("git")
    return {"schema_version": SCHEMA_VERSION, "kind": KIND, "provenance": prov,
            "settings": dict(summary.get("settings", {})), "scenes": scenes}


def dump_baseline(doc: Any, level: int = 0) -> str:
    """JSON text of a baseline: indented, with each statistic's entry on one line (small diffs)."""
    pad, inner = " " * level, " " * (level + 1)
    if isinstance(doc, dict) and doc and not ("value" in doc and "tolerance" in doc):
        items = [f"{inner}{json.dumps(str(k))}: {dump_baseline(v, level + 1)}" for k, v in doc.items()]
        return "{\n" + ",\n".join(items) + "\n" + pad + "}"
    if isinstance(doc, list) and doc and any(isinstance(x, (dict, list)) for x in doc):
        return "[\n" + ",\n".join(inner + dump_baseline(x, level + 1) for x in doc) + "\n" + pad + "]"
    return json.dumps(doc, allow_nan=False)


def write_baseline(summary: dict[str, Any], path: str | os.PathLike, *,
                   previous: dict[str, Any] | None = None) -> dict[str, Any]:
    """Write the baseline of ``summary`` to ``path`` (atomically) and return it."""

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    doc = build_baseline(summary, path.parent, previous=previous)
    atomic_write_text(path, dump_baseline(doc) + "\n")
    return doc


BASELINE_SCHEMA = Path(__file__).resolve().parents[1] / "report" / "schema" / "baseline.schema.json"
#: A baseline of the 19-scene suite is about 2 MB; 256 MiB refuses a runaway file before reading it.
MAX_BASELINE_BYTES = 256 << 20


def _refuse_constant(name: str) -> float:
    raise ValueError(f"{name} is not a number a baseline may hold (statistics are finite)")


def _parse_baseline(path: Path) -> Any:
    """The JSON document of ``path``; InputError for anything that is not a regular file of JSON."""

    try:
        raw = files.read_bytes(path, what="baseline file", max_bytes=MAX_BASELINE_BYTES)
    except SceneError as exc:
        raise InputError(str(exc)) from None
    try:
        return json.loads(raw.decode("utf-8"), parse_constant=_refuse_constant)
    except UnicodeDecodeError as exc:
        raise InputError(f"{path}: not a JSON baseline (not UTF-8 text, byte {exc.start})") from None
    except RecursionError:
        raise InputError(f"{path}: not a JSON baseline (arrays or objects nested too deeply to parse)") from None
    except ValueError as exc:
        # JSONDecodeError, NaN/Infinity, and an integer literal over Python's 4300-digit limit
        raise InputError(f"{path}: not a JSON baseline ({shorten(str(exc), 200)})") from None


def validate_baseline(doc: Any, path: str | os.PathLike = "baseline") -> None:
    """Raise :class:`InputError` naming the first violation of ``baseline.schema.json``.

    The message is ``<file>: <JSON path>: <what is wrong>`` (e.g. ``b.json: $.scenes[0]: 1 is
    not of type 'object'``), bounded in length whatever the document holds.
    """
    import jsonschema
    from jsonschema.exceptions import best_match

    from compare.core.errors import shorten

    validator = jsonschema.Draft202012Validator(json.loads(BASELINE_SCHEMA.read_text()))
    error = best_match(validator.iter_errors(doc))
    if error is not None:
        raise InputError(f"{path}: {shorten(error.json_path, 160)}: {shorten(error.message, 300)} "
                         f"(baseline schema version {SCHEMA_VERSION})")


def read_baseline(path: str | os.PathLike) -> dict[str, Any]:
    """Read and validate a baseline; :class:`InputError` names the file, the JSON path and the problem."""
    path = Path(path)
    if not path.exists() and not path.is_symlink():
        raise InputError(f"{path}: baseline file not found (create one with --update-baseline --scenes ...)")
    doc = _parse_baseline(path)
    if not isinstance(doc, dict) or doc.get("kind") != KIND:
        raise InputError(f'{path}: not a compare baseline (expected "kind": "{KIND}")')
    if doc.get("schema_version") != SCHEMA_VERSION:
        from compare.core.errors import shorten
        raise InputError(f"{path}: schema_version {shorten(repr(doc.get('schema_version')), 40)} is not "
                         f"supported (expected {SCHEMA_VERSION})")
    validate_baseline(doc, path)
    return doc


def scene_paths(baseline: dict[str, Any], baseline_path: Path) -> list[Path]:
    """The scene files a baseline names, resolved against the baseline's folder."""
    out = []
    for i, sc in enumerate(baseline["scenes"]):
        try:
            p = (baseline_path.parent / sc["file"]).resolve()
            found = p.is_file()
        except (OSError, ValueError) as exc:       # a name too long for the file system, a NUL byte
            raise InputError(f"{baseline_path}: $.scenes[{i}].file: cannot be opened ({exc})") from None
        if not found and (p.exists() or p.is_symlink()):
            # there, but a directory, a FIFO or a device: say which (the loader would refuse it too)
            try:
                files.regular_file(p, what="scene file", max_bytes=files.MAX_SCENE_BYTES)
            except SceneError as exc:
                raise InputError(f"{baseline_path}: $.scenes[{i}].file: {exc}") from None
        if not found:
            raise InputError(f"{baseline_path}: scene {sc['name']!r}: file {sc['file']} not found ({p})")
        out.append(p)
    return out


# ----------------------------------------------------------------------------- the check


def compare_summary(baseline: dict[str, Any], summary: dict[str, Any]) -> tuple[list[MovedRow], int]:
    """Every stored statistic against the new ``summary``: (moved rows, statistics checked)."""
    moved: list[MovedRow] = []
    checked = 0
    new_scenes = {s["name"]: s for s in summary.get("scenes", [])}
    for sc in baseline["scenes"]:
        new_sc = new_scenes.get(sc["name"])
        new_vars = {cid: (cstats, cmaps) for cid, cstats, cmaps in comparisons(new_sc or {})}
        for vid, masks in sc["variants"].items():
            nstats, maps = new_vars.get(vid, ({}, None))
            for mask, stats in masks.items():
                new_stats = nstats.get(mask) or {}
                for st, entry in stats.items():
                    checked += 1
                    value, tol = float(entry["value"]), entry["tolerance"]
                    lim = allowed(value, tol)
                    new = new_stats.get(st)
                    if not isinstance(new, (int, float)) or not math.isfinite(new):
                        moved.append(MovedRow(scene=sc["name"], variant=vid, mask=mask, statistic=st,
                                              baseline=value, new=None if new is None else float(new),
                                              difference=None, allowed=lim, maps=maps))
                        continue
                    diff = float(new) - value
                    if abs(diff) > lim:
                        moved.append(MovedRow(scene=sc["name"], variant=vid, mask=mask, statistic=st,
                                              baseline=value, new=float(new), difference=diff, allowed=lim,
                                              maps=maps))
    return moved, checked


def moved_table(moved: list[MovedRow] | tuple[MovedRow, ...]) -> str:
    """A fixed-width text table of what moved, by how much (ΔE00 units or fractions)."""
    head = ("scene", "variant", "mask", "statistic", "baseline", "new", "change", "allowed", "maps")
    rows = [head]
    for m in moved:
        rows.append((m.scene, m.variant, m.mask, m.statistic, fmt(m.baseline, 4), fmt(m.new, 4),
                     "missing" if m.difference is None else f"{m.difference:+.4g}", f"{m.allowed:.3g}",
                     m.maps or "–"))
    widths = [max(len(r[i]) for r in rows) for i in range(len(head))]
    return "\n".join("  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows) + "\n"


def _write_moved_maps(moved: list[MovedRow], run_dir: Path, out_dir: Path) -> None:
    """A PNG of the ΔE00 map (the report's fixed 0-10 magma scale) of every variant that moved."""

    done = set()
    for m in moved:
        if not m.maps or (m.scene, m.variant) in done:
            continue
        done.add((m.scene, m.variant))
        try:
            channels, _ = read_exr(run_dir / m.maps)
        except (CacheError, OSError):
            continue
        de = channels.get("delta_e")
        if de is None:
            continue
        # the report's fixed 0-10 magma scale, non-finite ΔE in cyan
        write_png(out_dir / "moved" / f"{m.scene}__{m.variant}__delta_e.png", map_rgb8(de))


def check_against_baseline(baseline_path: str | os.PathLike, *, out_dir: str | os.PathLike,
                           scheduler: str | None = None, cache: bool = True,
                           progress: bool = False, scenes: list[str] | None = None,
                           seed: int | None = None, memory_budget: int | None = None) -> CheckResult:
    """Re-run the baseline's scenes at its settings and compare every stored statistic.

    Parameters
    ----------
    baseline_path
        The baseline JSON (see the module docstring).
    out_dir
        Where the new run's report goes (``out_dir/run``), ``check.json``, the check's page
        ``index.html`` and, when something moved, ``moved.txt`` and
        ``moved/<scene>__<variant>__delta_e.png``.
    scheduler, cache, progress, memory_budget
        Passed to :func:`compare.experiment.run.run_scenes`.
    scenes
        Names of the baseline's scenes to check (default: all of them).
    seed
        Base seed of the references instead of the baseline's (None: the baseline's); the
        tolerances come from the noise floors, so a new seed tests that the baseline holds beyond
        one particular noise pattern.

    Returns
    -------
    CheckResult
        ``exit_code`` 0 when everything holds, 1 when something moved.
    """

    baseline_path = Path(baseline_path)
    baseline = read_baseline(baseline_path)
    if scenes is not None:
        known = [sc["name"] for sc in baseline["scenes"]]
        unknown = sorted(set(scenes) - set(known))
        if unknown:
            raise InputError(f"{baseline_path}: no scene {unknown} in this baseline; it has {known}")
        baseline = {**baseline, "scenes": [sc for sc in baseline["scenes"] if sc["name"] in scenes]}
    paths = scene_paths(baseline, baseline_path)
    check_not_vacuous(baseline, baseline_path, paths)
    out_dir = Path(out_dir)
    run_dir = out_dir / "run"
    settings = experiment_settings(baseline.get("settings", {}), ExperimentSettings, seed=seed)
    summary = run_scenes(paths, out_dir=run_dir, cache=cache, scheduler=scheduler, progress=progress,
                         memory_budget=memory_budget, settings=settings)
    moved, checked = compare_summary(baseline, summary)
    notes = []
    known = {(sc["name"], vid) for sc in baseline["scenes"] for vid in sc["variants"]}
    for sc in summary["scenes"]:
        for cid, _, _ in comparisons(sc):
            if (sc["name"], cid) not in known:
                what = "budget link" if cid.startswith(BUDGET_PREFIX) else "variant"
                notes.append(f"{sc['name']}/{cid}: new {what}, not in the baseline (not checked)")
    report = CheckRecord(schema_version=CHECK_SCHEMA_VERSION, baseline=str(baseline_path), checked=checked,
                         moved=list(moved), notes=notes, run=str(run_dir))
    write_check(report, out_dir / "check.json")
    if moved:
        atomic_write_text(out_dir / "moved.txt", moved_table(moved))
        _write_moved_maps(moved, run_dir, out_dir)
    atomic_write_text(out_dir / "index.html", check_html(report, out_dir))
    return CheckResult(exit_code=1 if moved else 0, moved=tuple(moved), checked=checked, summary=summary,
                       out_dir=out_dir, notes=tuple(notes))


CHECK_SCHEMA = BASELINE_SCHEMA.with_name("check.schema.json")
CHECK_SCHEMA_VERSION = 1


def _check_errors(doc: Any) -> list:
    import jsonschema
    validator = jsonschema.Draft202012Validator(json.loads(CHECK_SCHEMA.read_text()))
    return sorted(validator.iter_errors(doc), key=lambda e: list(e.absolute_path))


def write_check(record: CheckRecord, path: Path) -> None:
    """Validate ``record`` against ``check.schema.json`` and write it atomically to ``path``."""
    doc = to_json(record)
    errors = _check_errors(doc)
    if errors:        # a writer bug, not a user's input: keep its traceback
        raise AssertionError(f"check record does not match its schema: {errors[0].message}")
    atomic_write_text(Path(path), json.dumps(doc, indent=1, allow_nan=False) + "\n")


def read_check(path: str | os.PathLike) -> CheckRecord:
    """Read ``check.json`` back as a :class:`CheckRecord`; InputError naming the file when it is bad."""
    from compare.core.errors import shorten
    path = Path(path)
    try:
        doc = json.loads(path.read_text())
    except FileNotFoundError:
        raise InputError(f"{path}: no check.json (run `compare check` first)") from None
    except (OSError, ValueError, RecursionError) as exc:
        raise InputError(f"{path}: unreadable check record ({shorten(str(exc) or type(exc).__name__, 200)})") from None
    if not isinstance(doc, dict) or doc.get("schema_version") != CHECK_SCHEMA_VERSION:
        got = doc.get("schema_version") if isinstance(doc, dict) else type(doc).__name__
        raise InputError(f"{path}: schema_version {shorten(repr(got), 40)}, this version reads "
                         f"{CHECK_SCHEMA_VERSION}")
    errors = _check_errors(doc)
    if errors:
        where = "/".join(str(p) for p in errors[0].absolute_path) or "(root)"
        raise InputError(f"{path}: at {where}: {shorten(errors[0].message, 200)} (check schema version "
                         f"{CHECK_SCHEMA_VERSION})")
    return from_json(CheckRecord, doc)


def check_not_vacuous(baseline: dict[str, Any], baseline_path: Path, paths: list[Path]) -> None:
    """Refuse a check that could only pass because it compares nothing, before rendering.

    Raises
    ------
    InputError
        The (selected) baseline holds no statistic, or a scene file now names another scene
        than the baseline's (every statistic of it would read as "missing").
    """
    n = sum(len(st) for sc in baseline["scenes"] for m in sc["variants"].values() for st in m.values())
    if n == 0:
        raise InputError(f"{baseline_path}: the baseline holds no statistics to compare (no variants or "
                         "empty statistics); a check of nothing cannot pass. Re-create it with "
                         "--update-baseline --scenes FILE ...")
    for sc, p in zip(baseline["scenes"], paths):
        name = load_scene(p).name
        if name != sc["name"]:
            raise InputError(f"{baseline_path}: scene {sc['name']!r}: its file {p} now describes the scene "
                             f"{name!r}; rename it back or re-create the baseline (--update-baseline)")


def experiment_settings(settings: dict[str, Any], cls, *, seed: int | None = None):
    """The :class:`compare.experiment.plan.ExperimentSettings` a baseline was made with (its
    ``seed`` replaced when one is given)."""
    # Timing rounds do not change any image or statistic: a check renders each variant once.
    return cls.from_dict(settings, warmup=0, repeats=1, **({} if seed is None else {"seed": seed}))
