"""Mesh files: PLY (ASCII and binary) and Wavefront OBJ, read into vertex and face arrays.

PLY follows Greg Turk's format description ("The PLY Polygon File Format", 1994; the element /
property header, ``format ascii | binary_little_endian | binary_big_endian 1.0``, the scalar
types ``char uchar short ushort int uint float double`` and their sized aliases ``int8 … float64``,
and ``property list <count type> <item type> <name>``). The body is parsed with numpy in a few
vectorised passes rather than row by row:

-   binary: every element whose list properties all have one length (a triangle or quad mesh)
    is a fixed-size record, read with one ``numpy.frombuffer``; a list of mixed lengths, which
    needs a row-by-row walk, is handed to ``plyfile`` (a maintained reader, slower);
-   ASCII: the body's tokens are counted per line (so every row is checked to hold exactly the
    values its element declares), then parsed at once; integer properties must be written as
    integers (``1.5`` or ``1.0`` as a face index is refused, never truncated).

Every malformed input raises :class:`compare.core.errors.SceneError` naming the file (and the scene key
that points at it): ``not a PLY file``, ``unsupported PLY format``, a bad header line (its number
and text), a float face-index or count type, ``truncated``, a row with the wrong number of values,
a non-integer index, an index out of range, a face with fewer than 3 vertices, no faces, NaN/Inf
coordinates.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from compare.core.errors import SceneError
from compare.scene import files
from compare.scene.obj import ObjSyntaxError, parse_obj
from compare.scene.obj_vertices import split_vertices

# PLY scalar type names -> numpy type codes (byte order added per file)
PLY_TYPES = {"char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2", "int16": "i2",
             "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
             "float": "f4", "float32": "f4", "double": "f8", "float64": "f8"}
PLY_FORMATS = {"ascii": None, "binary_little_endian": "<", "binary_big_endian": ">"}
FACE_INDEX_NAMES = ("vertex_indices", "vertex_index")


@dataclass(frozen=True)
class MeshData:
    """A mesh file's contents in its local frame.

    Attributes
    ----------
    positions : (V, 3) float64
        Vertex positions, finite.
    normals : (V, 3) float64 or None
        The file's vertex normals normalised to unit length (exactly zero where the file's normal
        is zero), or None when the file has none.
    faces : (F, 3) int32
        Triangles, polygons fan-triangulated ``(v0, vk, vk+1)``; indices in ``[0, V)``.
    face_part : (F,) int32 or None
        OBJ files: the index into ``parts`` of each triangle's (group, material); else None.
    parts : tuple of (group name, material name)
        OBJ files: the file's (``g``/``o``, ``usemtl``) parts in order of first use (``""``: no
        ``usemtl``).
    obj_mtllibs : tuple of str
        OBJ files: the ``mtllib`` statements as written.
    obj_ignored : tuple of (statement, count)
        OBJ files: the statements read past (``vt``, ``l``, ``p``, ...).
    """

    positions: np.ndarray
    normals: np.ndarray | None
    faces: np.ndarray
    face_part: np.ndarray | None = None
    parts: tuple = ()
    obj_mtllibs: tuple = ()
    obj_ignored: tuple = ()

    def part_faces(self, group: str | None, usemtl: str | None) -> np.ndarray:
        """(F,) bool: the triangles written under ``group`` and ``usemtl`` (None: any)."""
        if self.face_part is None:
            return np.ones(len(self.faces), dtype=bool)
        keep = [(group is None or g == group) and (usemtl is None or m == usemtl) for g, m in self.parts]
        return np.asarray(keep, dtype=bool)[self.face_part] if keep else np.zeros(len(self.faces), dtype=bool)

    @property
    def nbytes(self) -> int:
        extra = sum(a.nbytes for a in (self.normals, self.face_part) if a is not None)
        return int(self.positions.nbytes + self.faces.nbytes + extra)


class _Bad(Exception):
    """A format problem inside a reader; turned into a SceneError naming the file."""


@dataclass(frozen=True)
class PlyProperty:
    name: str
    dtype: str                      # numpy code of the value (the list item for a list)
    count_dtype: str | None = None  # numpy code of a list's length; None for a scalar


@dataclass(frozen=True)
class PlyElement:
    name: str
    count: int
    properties: tuple[PlyProperty, ...]


@dataclass(frozen=True)
class PlyHeader:
    format: str
    elements: tuple[PlyElement, ...]
    body_offset: int


# ------------------------------------------------------------------------------------------------
# Header

def _header_lines(data: bytes) -> tuple[list[str], int]:
    """The header's lines (``ply`` to ``end_header``) and the offset of the body."""
    if not data.startswith(b"ply") or data[3:4] not in (b"\n", b"\r"):
        raise _Bad("not a PLY file (no 'ply' magic line)")
    end = -1
    pos = 0
    while True:
        nl = data.find(b"\n", pos)
        if nl < 0:
            break
        if data[pos:nl].strip() == b"end_header":
            end = nl + 1
            break
        pos = nl + 1
    if end < 0:
        raise _Bad("no 'end_header' line")
    try:
        return data[:end].decode("ascii").splitlines(), end
    except UnicodeDecodeError:
        raise _Bad("the header is not ASCII text") from None


def _header_property(words: list[str], where: str) -> PlyProperty:
    """``property <type> <name>`` or ``property list <count type> <item type> <name>``."""
    if len(words) == 3 and words[1] in PLY_TYPES:
        return PlyProperty(words[2], PLY_TYPES[words[1]])
    if len(words) == 5 and words[1] == "list" and words[2] in PLY_TYPES and words[3] in PLY_TYPES:
        if PLY_TYPES[words[2]][0] == "f":
            raise _Bad(f"{where}: a list length must have an integer type, got {words[2]!r}")
        return PlyProperty(words[4], PLY_TYPES[words[3]], PLY_TYPES[words[2]])
    raise _Bad(f"{where}: expected 'property <type> <name>' or 'property list <count type> "
               f"<item type> <name>' with types among {', '.join(PLY_TYPES)}")


def parse_ply_header(data: bytes) -> PlyHeader:
    """The header of a PLY file held in ``data``; raises ``_Bad`` with the reason."""
    lines, end = _header_lines(data)
    fmt = None
    elements: list[list] = []
    for lineno, raw in enumerate(lines[1:-1], 2):
        words = raw.split()
        if not words or words[0] in ("comment", "obj_info"):
            continue
        where = f"header line {lineno} {raw.strip()!r}"
        if words[0] == "format":
            if len(words) != 3 or words[1] not in PLY_FORMATS or words[2] != "1.0":
                raise _Bad(f"{where}: unsupported PLY format (allowed: ascii, binary_little_endian, "
                           "binary_big_endian; version 1.0)")
            fmt = words[1]
        elif words[0] == "element":
            if len(words) != 3 or not words[2].isdigit():
                raise _Bad(f"{where}: expected 'element <name> <count>' with a count >= 0")
            elements.append([words[1], int(words[2]), []])
        elif words[0] == "property":
            if not elements:
                raise _Bad(f"{where}: a property before any element")
            prop = _header_property(words, where)
            if any(p.name == prop.name for p in elements[-1][2]):
                raise _Bad(f"{where}: property {prop.name!r} declared twice")
            elements[-1][2].append(prop)
        else:
            raise _Bad(f"{where}: unknown header keyword {words[0]!r}")
    if fmt is None:
        raise _Bad("no 'format' line in the header")
    return PlyHeader(fmt, tuple(PlyElement(n, c, tuple(p)) for n, c, p in elements), end)


# ------------------------------------------------------------------------------------------------
# Bodies: each returns {element name: {property name: array}}; a list property gives
# (flat values, lengths) of its rows

def _read_binary(data: bytes, header: PlyHeader, wanted: set[str]) -> dict | None:
    """Fixed-record binary body; None when a list has rows of different lengths (not fixed)."""
    order = PLY_FORMATS[header.format]
    off = header.body_offset
    out: dict = {}
    for el in header.elements:
        # A list's length is read from the first row; the element is a fixed record if every row
        # repeats it, which is checked once the records are read.
        fields, lengths, cur = [], {}, off
        for p in el.properties:
            if p.count_dtype is None:
                fields.append((p.name, order + p.dtype))
                cur += np.dtype(p.dtype).itemsize
                continue
            if el.count == 0:
                n = 0
            else:
                csz = np.dtype(p.count_dtype).itemsize
                if cur + csz > len(data):
                    raise _Bad(f"truncated in element {el.name!r}")
                n = int(np.frombuffer(data, order + p.count_dtype, 1, cur)[0])
                if n < 0:
                    raise _Bad(f"element {el.name!r}: a negative list length")
            lengths[p.name] = n
            fields.append(("_n_" + p.name, order + p.count_dtype))
            fields.append((p.name, order + p.dtype, (n,)) if n else (p.name, order + p.dtype, (0,)))
            cur += np.dtype(p.count_dtype).itemsize + n * np.dtype(p.dtype).itemsize
        rec = np.dtype(fields)
        if el.count * rec.itemsize > len(data) - off:
            if lengths and el.count:
                # fewer bytes than fixed records need: either truncated or mixed list lengths
                return None
            raise _Bad(f"truncated: element {el.name!r} needs {el.count} rows of {rec.itemsize} bytes")
        arr = np.frombuffer(data, rec, el.count, off)
        for name, n in lengths.items():
            if el.count and not (arr["_n_" + name] == n).all():
                return None
        if el.name in wanted:
            cols = {}
            for p in el.properties:
                if p.count_dtype is None:
                    cols[p.name] = arr[p.name]
                else:
                    n = lengths[p.name]
                    cols[p.name] = (arr[p.name].reshape(-1), np.full(el.count, n, dtype=np.int64))
            out[el.name] = cols
        off += el.count * rec.itemsize
    return out


_WHITESPACE = np.zeros(256, dtype=bool)
_WHITESPACE[[9, 10, 11, 12, 13, 32]] = True          # what bytes.split() splits on


def _ascii_rows(body: bytes) -> tuple[np.ndarray, np.ndarray]:
    """(first token, number of tokens) of each non-blank line of a whitespace-separated body."""
    b = np.frombuffer(body, dtype=np.uint8)
    ws = _WHITESPACE[b]
    start = ~ws
    start[1:] &= ws[:-1]                               # a token starts after whitespace
    starts = np.flatnonzero(start)
    line = np.searchsorted(np.flatnonzero(b == 10), starts)      # line number of each token
    first = np.flatnonzero(np.concatenate(([True], line[1:] != line[:-1]))) if len(line) else line
    return first, np.diff(np.append(first, len(starts)))


def _read_ascii(data: bytes, header: PlyHeader, wanted: set[str]) -> dict:
    body = data[header.body_offset:]
    row_first, row_ntok = _ascii_rows(body)
    values = np.array(body.split(), dtype=np.bytes_)
    out: dict = {}
    row = 0
    for el in header.elements:
        if row + el.count > len(row_first):
            raise _Bad(f"truncated: element {el.name!r} needs {el.count} rows, "
                       f"{max(0, len(row_first) - row)} left")
        first = row_first[row:row + el.count]
        ntok = row_ntok[row:row + el.count]
        pos = np.zeros(el.count, dtype=np.int64)          # token offset inside the row
        cols = {}
        for p in el.properties:
            short = (ntok - pos) < 1
            if short.any():
                raise _Bad(f"element {el.name!r} row {int(np.argmax(short))}: too few values")
            if p.count_dtype is None:
                if el.name in wanted:
                    cols[p.name] = _ascii_parse(values[first + pos], p.dtype, el.name, p.name)
                pos = pos + 1
                continue
            n = _ascii_parse(values[first + pos], p.count_dtype, el.name, p.name + " (list length)")
            if (n < 0).any():
                raise _Bad(f"element {el.name!r}: a negative list length")
            short = (ntok - pos - 1) < n
            if short.any():
                bad = int(np.argmax(short))
                raise _Bad(f"element {el.name!r} row {bad}: the list {p.name!r} declares {int(n[bad])} "
                           f"values, the row has {int(ntok[bad] - pos[bad] - 1)}")
            if el.name in wanted:
                # token index of every list item, row after row
                item0 = first + pos + 1
                flat = np.repeat(item0 - np.concatenate(([0], np.cumsum(n)[:-1])), n) + np.arange(n.sum())
                cols[p.name] = (_ascii_parse(values[flat], p.dtype, el.name, p.name), n)
            pos = pos + 1 + n
        extra = pos != ntok
        if extra.any():
            bad = int(np.argmax(extra))
            raise _Bad(f"element {el.name!r} row {bad}: {int(ntok[bad])} values, expected {int(pos[bad])}")
        if el.name in wanted:
            out[el.name] = cols
        row += el.count
    return out


def _ascii_parse(tokens: np.ndarray, code: str, element: str, prop: str) -> np.ndarray:
    """Numbers of one property: float64, or int64 for integer types, where numpy's integer parse
    refuses '1.5', '1.0' and '1e3' (never truncates)."""
    try:
        return tokens.astype(np.float64 if code[0] == "f" else np.int64)
    except (ValueError, OverflowError):
        kind = "a number" if code[0] == "f" else "an integer"
        for t in tokens:               # name the first offender (the vectorised parse does not)
            try:
                float(t) if code[0] == "f" else int(t)
            except ValueError:
                break
        raise _Bad(f"element {element!r} property {prop!r}: {t.decode('ascii', 'replace')!r} is not {kind}") from None


def _read_with_plyfile(data: bytes, header: PlyHeader) -> dict:
    """Bodies the fixed-record reader cannot take (binary lists of mixed lengths)."""
    import io

    from plyfile import PlyData
    ply = PlyData.read(io.BytesIO(data))
    out = {}
    for el in header.elements:
        if el.name not in ("vertex", "face"):
            continue
        data = ply[el.name].data
        cols = {}
        for p in el.properties:
            if p.count_dtype is None:
                cols[p.name] = np.asarray(data[p.name])
            else:
                rows = data[p.name]
                n = np.fromiter((len(r) for r in rows), dtype=np.int64, count=len(rows))
                flat = np.concatenate([np.asarray(r) for r in rows]) if len(rows) else np.zeros(0)
                cols[p.name] = (flat, n)
        out[el.name] = cols
    return out


def read_ply(data: bytes) -> tuple[np.ndarray, np.ndarray | None, np.ndarray, np.ndarray]:
    """Positions (V, 3), normals (V, 3) or None, flat face indices and per-face lengths of PLY bytes.

    Raises ``_Bad`` (a format problem).
    """
    header = parse_ply_header(data)
    names = [e.name for e in header.elements]
    if "vertex" not in names:
        raise _Bad("no 'vertex' element")
    if "face" not in names:
        raise _Bad("no 'face' element (a point cloud has no surface to render)")
    vprops = {p.name: p for p in header.elements[names.index("vertex")].properties}
    for c in ("x", "y", "z"):
        if c not in vprops or vprops[c].count_dtype is not None:
            raise _Bad(f"the vertex element has no scalar property {c!r}")
    fprops = {p.name: p for p in header.elements[names.index("face")].properties}
    fname = next((c for c in FACE_INDEX_NAMES if c in fprops), None)
    if fname is None or fprops[fname].count_dtype is None:
        raise _Bad("the face element has no list property 'vertex_indices'")
    if fprops[fname].dtype[0] == "f":
        raise _Bad(f"face indices are declared as floating point ({fprops[fname].dtype}); "
                   "they must have an integer type")
    wanted = {"vertex", "face"}
    if header.format == "ascii":
        body = _read_ascii(data, header, wanted)
    else:
        body = _read_binary(data, header, wanted)
        if body is None:
            body = _read_with_plyfile(data, header)
    v = body["vertex"]
    pos = np.stack([np.asarray(v[c], dtype=np.float64) for c in ("x", "y", "z")], 1)
    nrm = None
    if all(c in v and not isinstance(v[c], tuple) for c in ("nx", "ny", "nz")):
        nrm = np.stack([np.asarray(v[c], dtype=np.float64) for c in ("nx", "ny", "nz")], 1)
    flat, lengths = body["face"][fname]
    return pos, nrm, np.asarray(flat).astype(np.int64, copy=False), np.asarray(lengths, dtype=np.int64)


# ------------------------------------------------------------------------------------------------
# OBJ

def read_obj(data: bytes):
    """Positions, normals or None, flat face indices, lengths and per-polygon parts of OBJ bytes.

    Parsed by :func:`compare.scene.obj.parse_obj`; vertices are split by
    :func:`compare.scene.obj_vertices.split_vertices` (OBJ normals belong to face corners, and
    smoothing groups decide which faces share a vertex normal).
    """
    try:
        geo = parse_obj(data)
    except ObjSyntaxError as exc:
        raise _Bad(str(exc)) from None
    pos, nrm, flat = split_vertices(geo)
    return pos, nrm, flat, geo.face_lengths, geo.face_part, geo




# ------------------------------------------------------------------------------------------------
# Entry point

def fan_triangulate(flat: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Triangles ``(v0, vk, vk+1)``, k = 1 … n-2, of polygons stored back to back.

    Parameters
    ----------
    flat : (sum(lengths),) int64
        The polygons' vertex indices, one polygon after the other.
    lengths : (P,) int64
        Vertices per polygon, each >= 3.

    Returns
    -------
    (sum(lengths - 2), 3) int64, in polygon order.
    """
    if len(lengths) and (lengths == 3).all():
        return flat.reshape(-1, 3)
    ntri = lengths - 2
    start = np.concatenate(([0], np.cumsum(lengths)[:-1]))
    first_tri = np.concatenate(([0], np.cumsum(ntri)[:-1]))
    poly = np.repeat(np.arange(len(lengths)), ntri)
    k = np.arange(int(ntri.sum())) - first_tri[poly] + 1
    s = start[poly]
    return np.stack([flat[s], flat[s + k], flat[s + k + 1]], axis=1)


def normalise_rows(v: np.ndarray) -> np.ndarray:
    """(N, 3) rows scaled to unit length; rows of zero length stay exactly zero (no NaN)."""
    n = np.linalg.norm(v, axis=1, keepdims=True)
    out = np.zeros_like(v)
    ok = n[:, 0] > 0.0
    out[ok] = v[ok] / n[ok]
    return out


def check_mesh_path(path: str | Path, *, file: object = None, key: str | None = None) -> Path:
    """``path`` as a Path if it names a ``.ply`` or ``.obj`` file that is a regular file, else a SceneError
    (:func:`compare.scene.files.regular_file`: missing, a directory, a FIFO, a device, too large)."""
    p = Path(path)
    if p.suffix.lower() not in (".ply", ".obj"):
        raise SceneError(f"got {str(p)!r}, expected a .ply or .obj file", file=file, key=key)
    files.regular_file(p, what="mesh file", max_bytes=files.MAX_MESH_BYTES, file=file, key=key)
    return p


def read_mesh_file(path: str | Path, *, file: object = None, key: str | None = None) -> MeshData:
    """Read a PLY or OBJ triangle/polygon mesh (see the module notes for the formats).

    Parameters
    ----------
    path
        The mesh file (``.ply`` or ``.obj``).
    file, key
        The scene file and key path (``objects[3].file``) for error messages.

    Returns
    -------
    MeshData
        Positions (V, 3) float64, the file's unit normals (V, 3) or None, faces (F, 3) int32.

    Raises
    ------
    SceneError
        Missing, unreadable or corrupt file, non-finite coordinates, indices out of range, no faces.
    """
    p = check_mesh_path(path, file=file, key=key)
    data = files.read_bytes(p, what="mesh file", max_bytes=files.MAX_MESH_BYTES, file=file, key=key)
    return read_mesh_bytes(data, p, file=file, key=key)


def read_mesh_bytes(data: bytes, path: str | Path, *, file: object = None, key: str | None = None) -> MeshData:
    """Parse a mesh file's bytes; ``path`` gives the format (its suffix) and the name in errors.

    Returns and raises as :func:`read_mesh_file`.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in (".ply", ".obj"):
        raise SceneError(f"got {str(p)!r}, expected a .ply or .obj file", file=file, key=key)
    kind = "PLY" if suffix == ".ply" else "OBJ"
    part, extra = None, {}
    try:
        if suffix == ".ply":
            pos, nrm, flat, lengths = read_ply(data)
        else:
            pos, nrm, flat, lengths, part, geo = read_obj(data)
            extra = {"parts": geo.parts, "obj_mtllibs": geo.mtllibs, "obj_ignored": tuple(sorted(geo.ignored.items()))}
    except _Bad as exc:
        raise SceneError(f"got {str(p)!r}: corrupt or unsupported {kind} file ({exc})", file=file, key=key) from None
    except Exception as exc:       # noqa: BLE001 - plyfile's fallback may raise anything on bad data
        raise SceneError(f"got {str(p)!r}: corrupt {kind} file ({type(exc).__name__}: {exc})",
                         file=file, key=key) from None

    def fail(msg):
        return SceneError(f"got {str(p)!r}: {msg}", file=file, key=key)

    if len(lengths) and lengths.min() < 3:
        raise fail(f"corrupt mesh (a face with {int(lengths.min())} vertices)")
    if len(lengths) == 0:
        raise fail("the mesh has no faces")
    faces = fan_triangulate(flat, lengths)
    if faces.min() < 0 or faces.max() >= pos.shape[0]:
        raise fail(f"corrupt mesh (face index out of range 0..{pos.shape[0] - 1})")
    if not np.isfinite(pos).all() or (nrm is not None and not np.isfinite(nrm).all()):
        raise fail("the mesh has non-finite (NaN/Inf) coordinates")
    if nrm is not None:
        nrm = normalise_rows(nrm)
    if part is not None:
        part = np.repeat(part, lengths - 2).astype(np.int32)     # fan_triangulate keeps polygon order
    return MeshData(positions=pos, normals=nrm, faces=faces.astype(np.int32), face_part=part, **extra)



# ------------------------------------------------------------------------------------------------
# The loader's check of a PLY header before the file is read (the reader's own parser)


def check_ply_header(path: Path, *, file: object = None, key: str | None = None) -> None:
    """Refuse a PLY whose header cannot describe a mesh the reader should parse.

    Checks, from the header alone (at most :data:`compare.scene.files.MAX_PLY_HEADER` bytes
    read, parsed by :func:`parse_ply_header`): face indices stored as a float type
    (a reader would truncate them to other vertices); counts that need more bytes than the file
    has (each binary element takes at least the sum of its scalar sizes, each ASCII one at least
    one byte per property), which would otherwise make the reader allocate for 10¹² elements.
    A header the parser refuses (a malformed line, a missing ``end_header``) is left to the reader,
    which gives the parser's message.
    """

    size = files.regular_file(path, what="mesh file", max_bytes=files.MAX_MESH_BYTES, file=file, key=key).st_size
    head = files.read_bytes(path, what="mesh file", max_bytes=files.MAX_MESH_BYTES, file=file, key=key,
                            limit=files.MAX_PLY_HEADER)
    try:
        header = parse_ply_header(head)
    except _Bad:
        return
    body = size - header.body_offset
    shown = f"got {str(path)!r}: "
    needed = 0
    for el in header.elements:
        _check_face_index_type(el, shown, file, key)
        if header.format == "ascii":
            per = max(len(el.properties), 1)
        else:
            per = sum(int(np.dtype(p.count_dtype or p.dtype).itemsize) for p in el.properties)
        needed += el.count * per
        if needed > body:
            raise SceneError(f"{shown}corrupt PLY file (truncated: its header claims {el.count} {el.name} elements, "
                             f"which need at least {needed} bytes; the file has {body} after the header)",
                             file=file, key=key)


def _check_face_index_type(element, shown: str, file, key) -> None:
    """Face indices of a float type would be truncated to other vertices: refused."""
    for prop in element.properties:
        if element.name == "face" and prop.count_dtype is not None \
                and prop.name in FACE_INDEX_NAMES and prop.dtype.startswith("f"):
            type_name = next(n for n, c in PLY_TYPES.items() if c == prop.dtype)
            integers = sorted(n for n, c in PLY_TYPES.items() if not c.startswith("f"))
            raise SceneError(f"{shown}PLY face indices of type {type_name!r}, expected an integer "
                             f"type ({', '.join(integers)})", file=file, key=key)
