"""One conversion of the package's values to plain JSON, for records and for cache keys.

Records (``summary.json``, ``stability.json``, ``check.json``) and content hashes both need
numpy scalars, paths, dataclasses and metric objects as plain Python values. Doing it in one
place keeps the two from drifting apart: a value converted one way for the record and another
way for the key would make a cache entry that no record can be traced back to.
"""

from __future__ import annotations

import json
from dataclasses import fields, is_dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np


def jsonable(x: Any, *, arrays: Literal["drop", "list"] = "drop",
             nonfinite: Literal["null", "keep"] = "null") -> Any:
    """Plain-JSON form of ``x``: numpy scalars to Python, paths to strings, objects to dicts.

    An object with an ``as_dict()`` method is converted by it (the metric records decide their
    own public form); any other dataclass field by field.

    Parameters
    ----------
    x
        Any nesting of dicts, lists, tuples, dataclasses, numpy scalars/arrays, paths.
    arrays
        ``"drop"``: arrays are records' pixel maps, which live in EXR files, so a dict entry
        holding one is left out and a bare array becomes ``None``; ``"list"``: arrays become
        nested lists (cache keys, where every input counts).
    nonfinite
        ``"null"``: NaN and ±Inf become ``None`` (JSON has no NaN; a record counts its non-finite
        values elsewhere and never turns them into numbers); ``"keep"``: they stay floats, for
        ``json.dumps(allow_nan=True)`` in cache keys and sidecars that are read back by Python.
    """
    kw = {"arrays": arrays, "nonfinite": nonfinite}
    if hasattr(x, "as_dict") and not isinstance(x, type):
        x = x.as_dict()
    elif is_dataclass(x) and not isinstance(x, type):
        x = {f.name: getattr(x, f.name) for f in fields(x)}
    if isinstance(x, dict):
        return {str(k): jsonable(v, **kw) for k, v in x.items()
                if not (arrays == "drop" and isinstance(v, np.ndarray))}
    if isinstance(x, (list, tuple)):
        return [jsonable(v, **kw) for v in x]
    if isinstance(x, np.ndarray):
        return None if arrays == "drop" else jsonable(x.tolist(), **kw)
    if isinstance(x, (np.bool_, bool)):
        return bool(x)
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, (float, np.floating)):
        v = float(x)
        return v if nonfinite == "keep" or np.isfinite(v) else None
    if isinstance(x, Path):
        return str(x)
    return x


def canonical_json(x: Any) -> str:
    """Compact JSON of ``x`` with sorted keys, arrays as lists, non-finite floats kept.

    Equal inputs give equal text whatever the dict order: the input of a content hash.
    """
    return json.dumps(jsonable(x, arrays="list", nonfinite="keep"), sort_keys=True,
                      separators=(",", ":"), allow_nan=True)

