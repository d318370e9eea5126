"""Wavefront OBJ geometry, parsed with vectorised numpy passes (no per-line Python for the bulk).

The format is the one of Wavefront's *Advanced Visualizer* manual, appendix B1 ("Object Files
(.obj)"): ``v x y z [w]`` positions (a trailing ``r g b`` vertex colour is read past), ``vn``
normals, ``vt`` texture coordinates (read past: the comparator has no textures), ``f`` polygons
whose corners are ``v``, ``v/vt``, ``v/vt/vn`` or ``v//vn`` with 1-based indices or negative ones
counting back from the latest entry, and the state statements ``g``/``o`` (the current object),
``usemtl`` (the current material), ``s`` (the smoothing group; ``off`` or ``0`` = none) and
``mtllib`` (the material libraries).

How it is fast: the lines holding ``v``, ``vn`` and ``f`` (all but a handful of a large file) are
found from the bytes at each line start; their numbers are gathered into one buffer per kind and
converted at once (pandas' C reader for rows of one width, else :func:`numpy.fromstring`), and
the corner layout of each face line is
derived from its counts of tokens and slashes. Only the other statements (``g``, ``usemtl``,
``s``, ...) are walked in Python. Where the bulk conversion stops early (a malformed number), the
offending line is found and named. A 1,000,000-triangle file parses in well under 2 s
(``benchmarks/bench_obj.py``).

Every problem raises :class:`ObjSyntaxError` carrying the 1-based line number and the statement;
:mod:`compare.scene.obj_scene` and :mod:`compare.scene.meshfile` turn it into a
:class:`~compare.core.errors.SceneError` naming the file.
"""

from __future__ import annotations

import io
import re
import warnings
from dataclasses import dataclass, field

import numpy as np

_WS = np.zeros(256, dtype=bool)
_WS[[9, 10, 11, 12, 13, 32]] = True
_COMMENT = re.compile(rb"#[^\n]*")
#: Statements of the format the comparator does not draw: read past and counted (the scene
#: importer records them as left out). Anything else is an error naming its line.
IGNORED = frozenset({"vt", "vp", "l", "p", "curv", "curv2", "surf", "cstype", "deg", "bmat", "step",
                     "parm", "trim", "hole", "scrv", "sp", "end", "con", "mg", "bevel", "c_interp",
                     "d_interp", "lod", "shadow_obj", "trace_obj", "ctech", "stech", "maplib", "usemap",
                     "call", "csh", "vw", "vc", "t"})


class ObjSyntaxError(ValueError):
    """A malformed OBJ statement: ``line`` (1-based) and the statement keyword ``key``."""

    def __init__(self, message: str, *, line: int | None = None, key: str | None = None):
        self.line, self.key = line, key
        where = f"line {line}: " if line is not None else ""
        super().__init__(f"{where}{key + ': ' if key else ''}{message}")


@dataclass(frozen=True)
class ObjGeometry:
    """The geometry of an OBJ file, faces in file order.

    Attributes
    ----------
    positions : (V, 3) float64
        ``v`` positions (the file's ``w``/colour columns dropped), possibly non-finite (the
        caller refuses those).
    normals : (N, 3) float64
        ``vn`` normals as written (not normalised).
    corner_v, corner_n : (C,) int64
        0-based position and normal index of each face corner; ``corner_n`` is -1 where the
        corner has no normal.
    face_lengths : (F,) int64
        Corners per face, each >= 3.
    face_part : (F,) int32
        Index into ``parts`` of each face.
    face_smooth : (F,) int64
        The smoothing group each face was written in (0: ``s off``, the format's default).
    face_line : (F,) int64
        1-based line of each face (for messages).
    parts : tuple of (object name, material name)
        One entry per (``g``/``o`` name, ``usemtl``) state that holds faces, in order of first use;
        the name is ``"default"`` before any ``g``/``o``, the material ``""`` before any ``usemtl``.
    mtllibs : tuple of str
        The ``mtllib`` file names, in order.
    ignored : dict str -> int
        Statements read past (``vt``, ``l``, ``p``, ...) and how often each occurs.
    """

    positions: np.ndarray
    normals: np.ndarray
    corner_v: np.ndarray
    corner_n: np.ndarray
    face_lengths: np.ndarray
    face_part: np.ndarray
    face_smooth: np.ndarray
    face_line: np.ndarray
    parts: tuple[tuple[str, str | None], ...]
    mtllibs: tuple[str, ...]
    ignored: dict[str, int] = field(default_factory=dict)
    smoothing_used: bool = False


@dataclass
class _Lines:
    """Line table of the (comment-blanked) text, which ends with a newline."""

    data: bytes
    start: np.ndarray         # first byte of each line (its keyword, once re-pointed)
    end: np.ndarray           # the line's newline
    kind: np.ndarray          # 0 other (walked in Python), 1 v, 2 vn, 3 f, 5 vt, 4 empty


_KIND_OF = {"v": 1, "vn": 2, "f": 3, "vt": 5}


def _line_table(data: bytes) -> _Lines:
    b = np.frombuffer(data, dtype=np.uint8)
    end = np.flatnonzero(b == 10)
    start = np.concatenate(([0], end[:-1] + 1))
    pad = np.concatenate((b, np.full(3, 32, dtype=np.uint8)))
    c0, c1, c2 = pad[start], pad[start + 1], pad[start + 2]
    kind = np.zeros(len(start), dtype=np.int8)
    kind[(c0 == ord("v")) & _WS[c1]] = 1
    kind[(c0 == ord("v")) & (c1 == ord("n")) & _WS[c2]] = 2
    kind[(c0 == ord("v")) & (c1 == ord("t")) & _WS[c2]] = 5
    kind[(c0 == ord("f")) & _WS[c1]] = 3
    kind[start == end] = 4
    return _Lines(data, start, end, kind)


def _gather(lines: _Lines, rows: np.ndarray, skip: int) -> np.ndarray:
    """(bytes,) uint8: the lines ``rows`` after their first ``skip`` bytes, each with its newline."""
    b = np.frombuffer(lines.data, dtype=np.uint8)
    selected = np.zeros(len(lines.start), dtype=bool)
    selected[rows] = True
    mask = np.repeat(selected, lines.end - lines.start + 1)      # every byte of a selected line
    mask[(lines.start[rows][:, None] + np.arange(skip)).reshape(-1)] = False
    return b[mask]


def _per_row(positions: np.ndarray, row_ends: np.ndarray) -> np.ndarray:
    """How many of the sorted ``positions`` fall in each row (rows end at the sorted ``row_ends``)."""
    return np.diff(np.searchsorted(positions, row_ends), prepend=0)


def _token_counts(buf: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(tokens per row, row end positions) of a newline-terminated uint8 buffer."""
    ws = _WS[buf]
    starts = ~ws
    starts[1:] &= ws[:-1]
    ends = np.flatnonzero(buf == 10)
    return _per_row(np.flatnonzero(starts), ends), ends


def _convert(buf: np.ndarray, dtype, expected: int) -> np.ndarray | None:
    """All numbers of ``buf`` at once; None when the conversion stops early (a malformed token)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            out = np.fromstring(buf.tobytes(), dtype=dtype, sep=" ")
        except (ValueError, DeprecationWarning, OverflowError):
            return None
    return out if out.size == expected else None


def _table_floats(buf: np.ndarray, nrows: int, ncols: int) -> np.ndarray | None:
    """The floats of rows that all hold ``ncols`` numbers, by pandas' C reader (about 3x faster than
    :func:`numpy.fromstring` here, and the same values: both round correctly on 6-9 digit
    decimals, ``benchmarks/bench_obj.py``); None when pandas is missing or refuses a token (the
    caller then converts with numpy and names the offending line)."""
    try:
        import pandas as pd
    except ImportError:
        return None
    try:
        table = pd.read_csv(io.BytesIO(buf.tobytes()), sep=r"\s+", header=None, index_col=False,
                            dtype=np.float64, engine="c", na_filter=False)
    except (ValueError, pd.errors.ParserError):
        return None
    vals = table.to_numpy(dtype=np.float64)
    return vals.reshape(-1) if vals.shape == (nrows, ncols) else None


def _first_bad_row(buf: np.ndarray, convert) -> tuple[int, str]:
    """(row, token) of the first token ``convert`` refuses (the slow path names the offender)."""
    for i, row in enumerate(buf.tobytes().split(b"\n")):
        for tok in row.split():
            try:
                convert(tok)
            except (ValueError, OverflowError):
                return i, tok.decode("utf-8", "replace")
    return 0, ""


def _vectors(lines: _Lines, kind: int, key: str, need: int, allowed: tuple[int, ...]) -> np.ndarray:
    """(rows, 3) float64 of the ``v``/``vn`` lines (extra columns such as ``w`` dropped)."""
    rows = np.flatnonzero(lines.kind == kind)
    skip = 1 if kind == 1 else 2
    if len(rows) == 0:
        return np.zeros((0, need))
    buf = _gather(lines, rows, skip)
    ntok, _ = _token_counts(buf)
    bad = ~np.isin(ntok, allowed)
    if bad.any():
        i = int(np.argmax(bad))
        raise ObjSyntaxError(f"{int(ntok[i])} numbers, expected {' or '.join(map(str, allowed))}",
                             line=int(rows[i]) + 1, key=key)
    vals = _table_floats(buf, len(rows), int(ntok[0])) if (ntok == ntok[0]).all() else None
    if vals is None:
        vals = _convert(buf, np.float64, int(ntok.sum()))
    if vals is None:
        i, tok = _first_bad_row(buf, float)
        raise ObjSyntaxError(f"{tok!r} is not a number", line=int(rows[i]) + 1, key=key)
    first = np.concatenate(([0], np.cumsum(ntok)[:-1]))
    out = vals[first[:, None] + np.arange(need)].reshape(-1, need)
    bad = ~np.isfinite(out).all(axis=1)
    if bad.any():
        i = int(np.argmax(bad))
        raise ObjSyntaxError(f"non-finite (NaN/Inf) value {out[i].tolist()}, expected finite numbers",
                             line=int(rows[i]) + 1, key=key)
    return out


def _state(lines: _Lines) -> tuple[list, dict[str, int], list[str]]:
    """The state statements in order: (line index, 'part'|'smooth', value); ignored counts; mtllibs."""
    events: list = []
    ignored: dict[str, int] = {}
    mtllibs: list[str] = []
    for i in np.flatnonzero(lines.kind == 0):
        raw = lines.data[lines.start[i]:lines.end[i]]
        try:
            text = raw.decode("utf-8").strip()
        except UnicodeDecodeError:
            raise ObjSyntaxError("not UTF-8 text", line=int(i) + 1) from None
        if not text:
            continue
        key, rest = (re.split(r"\s+", text, maxsplit=1) + [""])[:2]
        if key in _KIND_OF:
            _restate(lines, int(i), key)
        elif key in ("g", "o"):
            events.append((int(i), "object", " ".join(rest.split()) or "default"))
        elif key == "usemtl":
            events.append((int(i), "material", rest))
        elif key == "s":
            events.append((int(i), "smooth", _smoothing(rest, int(i) + 1)))
        elif key == "mtllib":
            mtllibs.append(rest)
        elif key in IGNORED:
            ignored[key] = ignored.get(key, 0) + 1
        else:
            raise ObjSyntaxError(f"unknown statement {key[:40]!r} (allowed: v, vn, vt, f, g, o, usemtl, s, "
                                 "mtllib and the free-form geometry statements, which are read past)",
                                 line=int(i) + 1)
    return events, ignored, mtllibs


def _restate(lines: _Lines, i: int, key: str) -> None:
    """A ``v``/``vn``/``f`` line written with leading whitespace: re-point its start at the keyword."""
    raw = lines.data[lines.start[i]:lines.end[i]]
    lines.start[i] += len(raw) - len(raw.lstrip())
    lines.kind[i] = _KIND_OF[key]


def _smoothing(rest: str, line: int) -> int:
    if rest in ("off", "", "0"):
        return 0
    try:
        g = int(rest.split()[0])
    except ValueError:
        raise ObjSyntaxError(f"{rest[:40]!r}, expected a group number or 'off'", line=line, key="s") from None
    if g < 0:
        raise ObjSyntaxError(f"{g}, expected a group number >= 0 or 'off'", line=line, key="s")
    return g


def _corners(lines: _Lines, rows: np.ndarray) -> tuple[np.ndarray, ...]:
    """(v, vn, has vn, vt, has vt, corners per face) of the ``f`` lines: indices as written.

    A face's corners share one layout: ``v``, ``v/vt``, ``v/vt/vn`` or ``v//vn``; the layout of
    each line follows from its counts of tokens, slashes and double slashes.
    """
    buf = _gather(lines, rows, 1)
    ntok, ends = _token_counts(buf)
    slash = buf == 47
    nsl = _per_row(np.flatnonzero(slash), ends)
    ndbl = _per_row(np.flatnonzero(slash[:-1] & slash[1:]), ends)
    per = nsl // np.maximum(ntok, 1)
    double = ndbl == ntok
    bad = (ntok < 3) | (per * ntok != nsl) | (per > 2) | ((ndbl > 0) & ~(double & (per == 2)))
    if bad.any():
        i = int(np.argmax(bad))
        what = (f"{int(ntok[i])} corners, expected at least 3" if ntok[i] < 3 else
                "corners written with different v/vt/vn layouts, expected one layout per face")
        raise ObjSyntaxError(what, line=int(rows[i]) + 1, key="f")
    nnum = per + 1 - double                          # numbers per corner: v//vn has two
    buf[slash] = 32
    vals = _convert(buf, np.int64, int((ntok * nnum).sum()))
    if vals is None:
        i, tok = _first_bad_row(buf, int)
        raise ObjSyntaxError(f"{tok!r} is not an integer index", line=int(rows[i]) + 1, key="f")
    c_num, c_per, c_dbl = (np.repeat(a, ntok) for a in (nnum, per, double))
    first = np.cumsum(c_num) - c_num
    last = len(vals) - 1
    v = vals[first]
    has_n, has_t = c_per == 2, (c_per >= 1) & ~c_dbl
    n = vals[np.minimum(first + np.where(c_dbl, 1, 2), last)]
    t = vals[np.minimum(first + 1, last)]
    return v, n, has_n, t, has_t, ntok


_PLURAL = {"vertex": "vertices", "normal": "normals", "texture": "texture coordinates"}


def _resolve(raw: np.ndarray, before: np.ndarray, count: int, rows: np.ndarray, what: str) -> np.ndarray:
    """0-based indices of 1-based/negative OBJ indices; ``before`` = entries defined above each corner."""
    idx = np.where(raw > 0, raw - 1, before + raw)
    bad = (raw == 0) | (idx < 0) | (idx >= np.where(raw > 0, count, before))
    if bad.any():
        i = int(np.argmax(bad))
        r = int(raw[i])
        if r == 0:
            why = "index 0 is not an OBJ index (they start at 1)"
        elif count == 0:
            why = f"index {r}: the file defines no {_PLURAL[what]}"
        else:
            why = f"index {r} is out of range (1..{count}, or -1..-{int(before[i])} at this line)"
        raise ObjSyntaxError(f"{what} {why}", line=int(rows[i]) + 1, key="f")
    return idx


def parse_obj(data: bytes) -> ObjGeometry:
    """Parse OBJ bytes (UTF-8, an optional byte-order mark, LF or CRLF line ends).

    Returns
    -------
    ObjGeometry
        Positions, normals, face corners and their groups (see :class:`ObjGeometry`).

    Raises
    ------
    ObjSyntaxError
        A malformed statement, with its line: a non-number, a face of fewer than 3 corners, mixed
        corner layouts in a face, an index of 0 or out of range, an unknown statement; no faces.
    """
    if data.startswith(b"\xef\xbb\xbf"):
        data = b"   " + data[3:]          # same length: the line table's offsets stay those of the file
    # comments blanked in place (same length: line numbers and offsets stay the file's)
    data = _COMMENT.sub(lambda m: b" " * len(m.group()), data)
    if not data.endswith(b"\n"):
        data += b"\n"
    lines = _line_table(data)
    events, ignored, mtllibs = _state(lines)
    positions = _vectors(lines, 1, "v", 3, (3, 4, 6, 7))
    normals = _vectors(lines, 2, "vn", 3, (3,))
    frows = np.flatnonzero(lines.kind == 3)
    if len(frows) == 0:
        raise ObjSyntaxError("no faces ('f' statements): nothing to render")
    raw_v, raw_n, has_n, raw_t, has_t, lengths = _corners(lines, frows)
    corner_rows = np.repeat(frows, lengths)
    v_before = np.cumsum(lines.kind == 1)[corner_rows]
    corner_v = _resolve(raw_v, v_before, len(positions), corner_rows, "vertex")
    corner_n = np.full(len(raw_n), -1, dtype=np.int64)
    if has_n.any():
        n_before = np.cumsum(lines.kind == 2)[corner_rows[has_n]]
        corner_n[has_n] = _resolve(raw_n[has_n], n_before, len(normals), corner_rows[has_n], "normal")
    if has_t.any():       # texture coordinates are not drawn, but a bad index is still a bad file
        t_before = np.cumsum(lines.kind == 5)[corner_rows[has_t]]
        _resolve(raw_t[has_t], t_before, int((lines.kind == 5).sum()), corner_rows[has_t], "texture")
    n_vt = int((lines.kind == 5).sum())
    if n_vt:
        ignored["vt"] = n_vt
    part, smooth, parts, used = _face_state(events, frows)
    return ObjGeometry(positions=positions, normals=normals, corner_v=corner_v, corner_n=corner_n,
                       face_lengths=lengths.astype(np.int64), face_part=part, face_smooth=smooth,
                       face_line=frows.astype(np.int64) + 1, parts=parts, mtllibs=tuple(mtllibs),
                       ignored=ignored, smoothing_used=used)


def _face_state(events: list, frows: np.ndarray):
    """Per face: its part index and smoothing group, from the state statements above it."""
    obj, mat, smooth = "default", "", 0
    seg_line, seg_key, seg_smooth = [-1], [("default", "")], [0]
    for line, what, value in events:
        if what == "object":
            obj = value
        elif what == "material":
            mat = value
        else:
            smooth = value
        seg_line.append(line)
        seg_key.append((obj, mat))
        seg_smooth.append(smooth)
    seg = np.searchsorted(np.asarray(seg_line), frows, side="right") - 1
    keys = {}
    seg_part = np.array([keys.setdefault(k, len(keys)) for k in seg_key], dtype=np.int32)
    part_raw = seg_part[seg]
    # keep only parts that hold faces, numbered by first use
    used, first = np.unique(part_raw, return_index=True)
    order = used[np.argsort(first)]
    remap = np.full(len(keys), -1, dtype=np.int32)
    remap[order] = np.arange(len(order), dtype=np.int32)
    names = list(keys)
    parts = tuple(names[i] for i in order)
    smooth_arr = np.asarray(seg_smooth, dtype=np.int64)[seg]
    return remap[part_raw], smooth_arr, parts, any(s > 0 for s in seg_smooth)
