"""Reading and writing triangle meshes: .ply (ASCII and binary), .off and .obj.

Reading never repairs: a file with duplicated or degenerate faces, non-manifold edges or vertices,
or unreferenced vertices is returned as stored, with a :class:`~meshgeo.MeshWarning` that counts
what was found (repair with :func:`meshgeo.clean_mesh`). Files that cannot be a triangle mesh raise
:class:`MeshFileError` naming the path and the problem.

Notes
-----
PLY and OBJ go through meshio's format readers (``meshio.ply``, ``meshio.obj``), never
``meshio.read``, which prints and calls ``sys.exit(1)`` on a file it cannot parse. Traps of meshio
5.3 handled here:

- the PLY header reader loops forever on a file that ends before ``end_header``: the header is
  checked first;
- PLY faces named ``vertex_index`` (common, and allowed by the format) raise ``KeyError``: the
  header is rewritten to ``vertex_indices`` in memory;
- the OBJ reader fails when the numbers of ``vt`` or ``vn`` lines differ from the number of
  vertices (usual in real files): those lines, unused here, are dropped before parsing; relative
  (negative) OBJ indices are not resolved and raise as out of range;
- the OFF reader splits the counts line on single spaces, rejects ``OFF n m e`` on one line,
  ``COFF``/``NOFF`` and per-face colours, and reports a short file as a reshape error: OFF is
  parsed here instead (plain text, so nothing is lost).

Every count a header announces is checked against the file before anything is allocated: a file
whose header announces more than its size can hold, whose data stop short of the announced counts
(a cut file, even one cut at a record boundary), or which goes on past them, is refused with a
:class:`MeshFileError` naming the counts. A text file may end without a final end of line, as
other readers allow; its last record must then be complete (a face line with all its vertices, a
vertex line with its three coordinates), so a file cut inside its last record is refused. A cut
that leaves a complete record (``4687`` cut to ``46`` in the last face) cannot be told from a
file written that way: it is caught only when the index falls out of range. Limits: at most
``2**31 - 1`` vertices and faces (what the formats index with 32-bit integers), and a file no
larger than the memory available when it is read.
"""

import io as _io
import os
import re
import warnings
from collections.abc import Mapping
from pathlib import Path

import meshio
import numpy as np
import numpy.typing as npt

# meshio's format modules export only read(filename); their buffer readers let us hand over a
# patched header without a temporary file. Private, so imported here, in one place.
from meshio.obj._obj import read_buffer as _obj_read_buffer
from meshio.ply._ply import read_buffer as _ply_read_buffer

from . import work
from ._checks import MeshWarning, as_mesh
from ._typing import FloatArray, IntArray, PathLike
from .array_store import atomic_write
from .cleaning import MeshDefects, find_defects

_FORMATS = {".ply": "ply", ".off": "off", ".obj": "obj"}
_OFF_KEYWORDS = {"OFF", "COFF", "NOFF", "CNOFF", "NCOFF", "STOFF", "STCOFF", "STNOFF"}
_MAX_FILE_INDEX = int(np.iinfo(np.int32).max)  # faces are written as 32-bit integers
_PLY_HEADER_LIMIT = 1 << 20  # bytes; a header longer than 1 MiB is not a mesh header
_MAX_COUNT = _MAX_FILE_INDEX  # vertices or faces announced by a header
# PLY scalar types and their sizes in bytes (binary), from the PLY format description.
_PLY_SIZES = {
    "char": 1, "int8": 1, "uchar": 1, "uint8": 1, "short": 2, "int16": 2, "ushort": 2,
    "uint16": 2, "int": 4, "int32": 4, "uint": 4, "uint32": 4, "float": 4, "float32": 4,
    "double": 8, "float64": 8, "int64": 8, "uint64": 8,
}


class MeshFileError(ValueError):
    """A mesh file that is unreadable or not a valid triangle mesh; the message names the path."""


def _mesh_path(path: PathLike) -> tuple[Path, str]:
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"`path` must be a str or os.PathLike; got {type(path).__name__}")
    path = Path(path)
    fmt = _FORMATS.get(path.suffix.lower())
    if fmt is None:
        raise MeshFileError(
            f"{path}: unsupported extension {path.suffix!r}; expected one of .ply, .off, .obj"
        )
    return path, fmt


def _check_count(path, what, count):
    if count < 0:
        raise MeshFileError(f"{path}: negative {what} count in the header ({count})")
    if count > _MAX_COUNT:
        raise MeshFileError(
            f"{path}: the header announces {count} {what}; at most {_MAX_COUNT} are supported "
            "(mesh files index vertices with 32-bit integers)"
        )


def _last_line(data):
    """The last line of a text file without its end of line, or None when the file ends with one."""
    tail = data.rstrip(b" \t")
    if not tail or tail.endswith((b"\n", b"\r")):
        return None
    return tail.rsplit(b"\n", 1)[-1].split(b"#", 1)[0].strip() or None


def _cut_record(path, line, need):
    """The error for a last line without end of line that lacks values: the file was cut in it."""
    return MeshFileError(
        f"{path}: the last line ({line[-40:].decode('utf-8', 'replace')!r}) has no end of line and "
        f"{need}: the file is cut inside its last record"
    )


def _check_last_off_record(path, data, n_faces):
    # the counts hold, so only the last face line can be cut short: it must hold its vertex count
    line = _last_line(data)
    if line is None or n_faces == 0:
        return
    words = line.split()
    try:
        need = int(words[0])
    except ValueError:
        return  # not a count: the face parser names it
    if len(words) - 1 < need:
        raise _cut_record(path, line, f"holds {len(words) - 1} of its face's {need} vertices")


def _check_last_obj_record(path, data):
    # OBJ has no counts: a last line cut inside its record is seen by what it lacks
    line = _last_line(data)
    if line is None:
        return
    words = line.split()
    if words[0] == b"f" and len(words) < 4:
        raise _cut_record(path, line, f"holds {len(words) - 1} of a face's 3 vertices")
    if words[0] == b"v" and len(words) < 4:
        raise _cut_record(path, line, f"holds {len(words) - 1} of a vertex's 3 coordinates")


# --------------------------------------------------------------------------- OFF
def _read_off(path, data):
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise MeshFileError(f"{path}: not a text OFF file (binary OFF is not supported)") from None
    lines = []
    for raw in text.splitlines():
        line = raw.split("#", 1)[0].strip()
        if line:
            lines.append(line)
    if not lines:
        raise MeshFileError(f"{path}: the file is empty")
    head = lines[0].split()
    if head[0] not in _OFF_KEYWORDS:
        raise MeshFileError(
            f"{path}: expected an OFF header ('OFF', 'COFF', 'NOFF', ...) on the first line; "
            f"found {lines[0][:40]!r}"
        )
    if len(head) > 1 and head[1].upper() == "BINARY":
        raise MeshFileError(f"{path}: binary OFF is not supported")
    if len(head) > 1:  # 'OFF n m e' on one line
        counts, body = head[1:], lines[1:]
    else:
        counts, body = (lines[1].split() if len(lines) > 1 else []), lines[2:]
    try:
        n_vertices, n_faces = int(counts[0]), int(counts[1])
    except (IndexError, ValueError):
        raise MeshFileError(
            f"{path}: expected '<vertices> <faces> <edges>' after the OFF keyword; "
            f"found {' '.join(counts)!r}"
        ) from None
    if n_vertices < 0 or n_faces < 0:
        raise MeshFileError(
            f"{path}: negative counts in the header ({n_vertices} vertices, {n_faces} faces)"
        )
    _check_count(path, "vertices", n_vertices)
    _check_count(path, "faces", n_faces)
    if len(body) < n_vertices + n_faces:
        raise MeshFileError(
            f"{path}: the header announces {n_vertices} vertices and {n_faces} faces, "
            f"but only {len(body)} data lines follow (truncated file?)"
        )
    if len(body) > n_vertices + n_faces:
        raise MeshFileError(
            f"{path}: the header announces {n_vertices} vertices and {n_faces} faces, "
            f"but {len(body)} data lines follow (the counts disagree with the content)"
        )
    _check_last_off_record(path, data, n_faces)
    try:
        vertices = _parse_off_vertices(body[:n_vertices])
    except (ValueError, OverflowError) as exc:
        raise MeshFileError(f"{path}: bad vertex line ({exc})") from None
    try:
        faces = _parse_off_faces(path, body[n_vertices : n_vertices + n_faces])
    except OverflowError:
        raise MeshFileError(
            f"{path}: a face line holds an index beyond 64-bit integers (at most {_MAX_FILE_INDEX} "
            "is meaningful)"
        ) from None
    except ValueError as exc:
        if isinstance(exc, MeshFileError):
            raise
        raise MeshFileError(f"{path}: bad face line ({exc})") from None
    return vertices, faces, {}


def _parse_off_vertices(lines):
    rows = [line.split() for line in lines]
    lengths = np.fromiter(map(len, rows), dtype=np.int64, count=len(rows))
    if len(rows) and lengths.min() < 3:
        k = int(np.argmin(lengths))
        raise ValueError(f"vertex {k} has fewer than 3 coordinates: {lines[k]!r}")
    if np.any(lengths != 3):  # COFF/NOFF: colours or normals after x y z
        rows = [row[:3] for row in rows]
    return np.array(rows, dtype=np.float64).reshape(-1, 3)


def _parse_off_faces(path, lines):
    rows = [line.split() for line in lines]
    sizes = np.array([int(row[0]) for row in rows], dtype=np.int64)
    if np.any(sizes != 3):
        kinds, how_many = np.unique(sizes, return_counts=True)
        found = ", ".join(f"{c} with {k} vertices" for k, c in zip(kinds, how_many))
        raise MeshFileError(
            f"{path}: only triangle meshes are supported; found faces {found} (triangulate first)"
        )
    lengths = np.fromiter(map(len, rows), dtype=np.int64, count=len(rows))
    if len(rows) and lengths.min() < 4:
        k = int(np.argmin(lengths))
        raise ValueError(f"face {k} has fewer than 3 indices: {lines[k]!r}")
    if np.any(lengths != 4):  # colours after the indices
        rows = [row[:4] for row in rows]
    return np.array(rows, dtype=np.int64).reshape(-1, 4)[:, 1:]


# --------------------------------------------------------------------------- PLY / OBJ
def _check_ply_header(path, data):
    """Refuse a file that is not PLY or whose header has no end (meshio hangs without
    ``end_header``)."""
    if not data.startswith(b"ply"):
        raise MeshFileError(f"{path}: not a PLY file (it does not start with 'ply')")
    if data.find(b"end_header", 0, _PLY_HEADER_LIMIT) < 0:
        raise MeshFileError(f"{path}: the PLY header has no 'end_header' line (truncated or "
                            "not PLY)")


def _ply_buffer(data):
    """The file for meshio, with ``vertex_index`` patched to ``vertex_indices`` (a checked
    header)."""
    end = data.find(b"end_header", 0, _PLY_HEADER_LIMIT)
    header = data[:end]
    lines = header.split(b"\n")
    patched = [
        line[: -len(b"vertex_index")] + b"vertex_indices"
        if line.startswith(b"property list") and line.rstrip(b"\r").endswith(b" vertex_index")
        else line
        for line in (raw.rstrip(b"\r") for raw in lines)
    ]
    return _io.BytesIO(b"\n".join(patched) + data[end:])


def _ply_layout(path, data):
    """Parse the PLY header: format, ``[(element, count, properties)]`` and the data offset.

    A property is ``(name, type)`` or ``(name, (count_type, item_type))`` for a list.
    """
    end = data.find(b"end_header", 0, _PLY_HEADER_LIMIT)
    stop = data.find(b"\n", end)
    offset = len(data) if stop < 0 else stop + 1
    fmt, elements = None, []
    for raw in data[:end].split(b"\n")[1:]:
        words = raw.decode("ascii", "replace").split()
        if not words or words[0] in ("comment", "obj_info"):
            continue
        if words[0] == "format" and len(words) >= 2:
            fmt = words[1]
        elif words[0] == "element" and len(words) == 3:
            try:
                count = int(words[2])
            except ValueError:
                raise MeshFileError(f"{path}: bad PLY element count in {raw[:60]!r}") from None
            _check_count(path, {"vertex": "vertices", "face": "faces"}.get(words[1], words[1]),
                         count)
            elements.append((words[1], count, []))
        elif words[0] == "property" and elements:
            if len(words) == 5 and words[1] == "list":
                elements[-1][2].append((words[4], (words[2], words[3])))
            elif len(words) == 3:
                elements[-1][2].append((words[2], words[1]))
            else:
                raise MeshFileError(f"{path}: bad PLY property line {raw[:60]!r}")
    if fmt not in ("ascii", "binary_little_endian", "binary_big_endian"):
        raise MeshFileError(f"{path}: unknown PLY format {fmt!r} (expected ascii or binary)")
    for name, _, properties in elements:
        for prop, kind in properties:
            for t in kind if isinstance(kind, tuple) else (kind,):
                if t not in _PLY_SIZES:
                    raise MeshFileError(f"{path}: unknown PLY type {t!r} of {name}.{prop}")
    return fmt, elements, offset


def _ply_counts(elements):
    counts = {name: count for name, count, _ in elements}
    return counts.get("vertex", 0), counts.get("face", 0)


def _check_ply_size(path, fmt, elements, n_data):
    """Refuse a header announcing more data than the file holds (before anything is allocated)."""
    need = 0
    for _, count, properties in elements:
        if fmt == "ascii":  # each value is at least one character and a separator
            per = 2 * len(properties)
        else:  # lists counted as empty: a lower bound
            per = sum(_PLY_SIZES[k[0] if isinstance(k, tuple) else k] for _, k in properties)
        need += count * per
    if need > n_data:
        nv, nf = _ply_counts(elements)
        raise MeshFileError(
            f"{path}: the header announces {nv} vertices and {nf} faces, which need at least "
            f"{need} bytes of data; the file holds {n_data} after its header "
            "(truncated file or corrupt header)"
        )


def _check_ply_records(path, elements, body):
    """ASCII PLY: one line per record, each with as many values as its properties need (so a last
    record cut short is refused; one without its end of line but complete is read)."""
    lines = [line for line in body.split(b"\n") if line.strip()]
    expected = sum(count for _, count, _ in elements)
    if len(lines) != expected:
        nv, nf = _ply_counts(elements)
        raise MeshFileError(
            f"{path}: the header announces {nv} vertices and {nf} faces ({expected} lines); "
            f"{len(lines)} data lines follow ("
            + ("truncated file" if len(lines) < expected
               else "the counts disagree with the content") + ")"
        )
    start = 0
    for name, count, properties in elements:
        kinds = [k for _, k in properties]
        n_lists = sum(isinstance(k, tuple) for k in kinds)
        if n_lists > 1 or (n_lists == 1 and not isinstance(kinds[0], tuple)):
            start += count
            continue  # a layout this reader does not check value by value
        for i, line in enumerate(lines[start : start + count]):
            values = line.split()
            want = len(kinds)
            if n_lists:
                try:
                    want += int(values[0])
                except (IndexError, ValueError):
                    want = -1
            if len(values) != want:
                raise MeshFileError(
                    f"{path}: {name} {i} has {len(values)} values where its properties need "
                    f"{want if want >= 0 else 'a list length first'}: "
                    f"{line[:60].decode('utf-8', 'replace')!r}"
                )
        start += count


def _check_ply_content(path, fmt, elements, body, n_points, faces):
    """The content read must match the header: counts, and every byte accounted for."""
    nv, nf = _ply_counts(elements)
    if n_points != nv or len(faces) != nf:
        raise MeshFileError(
            f"{path}: the header announces {nv} vertices and {nf} faces; the file holds "
            f"{n_points} vertices and {len(faces)} faces (truncated file?)"
        )
    if fmt == "ascii":
        return  # checked record by record before parsing
    expected = 0
    for name, count, properties in elements:
        fixed = [k for _, k in properties if not isinstance(k, tuple)]
        lists = [k for _, k in properties if isinstance(k, tuple)]
        per = sum(_PLY_SIZES[k] for k in fixed) + sum(_PLY_SIZES[k[0]] for k in lists)
        expected += count * per
        if lists:
            if name != "face" or len(lists) != 1:
                return  # other lists are not read: their length is unknown here
            expected += faces.size * _PLY_SIZES[lists[0][1]]
    if expected != len(body):
        raise MeshFileError(
            f"{path}: the header announces {nv} vertices and {nf} faces, which take {expected} "
            f"bytes; the file holds {len(body)} after its header "
            f"({'truncated file' if expected > len(body) else 'data past the announced counts'})"
        )


def _obj_without_attributes(text):
    """Drop ``vt``/``vn`` lines: meshio rejects files whose counts differ from the vertex count."""
    return "\n".join(
        line for line in text.splitlines()
        if not line.lstrip().startswith(("vt ", "vn ", "vt\t", "vn\t"))
    )


#: The binary PLY types meshio 5.3's binary reader knows, as it reads them ("uchar" as signed, as
#: meshio does); a file with any other type goes to meshio, which then names the problem.
_PLY_BINARY_TYPES = {
    "uchar": "i1", "uint": "u4", "uint8": "u1", "uint16": "u2", "uint32": "u4", "uint64": "u8",
    "int": "i4", "int8": "i1", "int32": "i4", "int64": "i8", "float": "f4", "float32": "f4",
    "double": "f8",
}
_PLY_FORMAT_LINES = {"format binary_little_endian 1.0": "<", "format binary_big_endian 1.0": ">"}
_PLY_FACE_LISTS = ("vertex_indices", "vertex_index")


def _ply_fast_layout(data, end):
    """``(byte order, vertex properties [(name, type)], count type, index type, n_v, n_f)`` of a
    binary PLY header of the one plain layout, or None (any other layout goes to meshio).

    The plain layout: the exact format line meshio accepts, ``element vertex`` with scalar
    properties including x, y, z, then ``element face`` with the single list ``vertex_indices``
    (or ``vertex_index``), every line in meshio's spelling (single spaces), nothing else but
    comments and ``obj_info``.
    """
    try:
        lines = [line.strip() for line in data[:end].decode("ascii").split("\n")]
    except UnicodeDecodeError:
        return None
    lines = [line for line in lines if line and not line.startswith(("comment", "obj_info"))]
    if len(lines) < 6 or lines[0] != "ply" or lines[1] not in _PLY_FORMAT_LINES:
        return None
    if any(line != " ".join(line.split()) for line in lines):
        return None
    words = [line.split() for line in lines[2:]]
    if words[0][:2] != ["element", "vertex"] or len(words[0]) != 3:
        return None
    vertex = []
    k = 1
    while k < len(words) and words[k][0] == "property":
        if len(words[k]) != 3 or words[k][1] not in _PLY_BINARY_TYPES:
            return None
        vertex.append((words[k][2], words[k][1]))
        k += 1
    names = [name for name, _ in vertex]
    if len(set(names)) != len(names) or not {"x", "y", "z"} <= set(names):
        return None
    rest = words[k:]
    if (len(rest) != 2 or rest[0][:2] != ["element", "face"] or len(rest[0]) != 3
            or len(rest[1]) != 5 or rest[1][:2] != ["property", "list"]
            or rest[1][4] not in _PLY_FACE_LISTS):
        return None
    count_type, index_type = rest[1][2], rest[1][3]
    if (count_type not in _PLY_BINARY_TYPES or index_type not in _PLY_BINARY_TYPES
            or _PLY_BINARY_TYPES[count_type][0] == "f" or _PLY_BINARY_TYPES[index_type][0] == "f"):
        return None
    n_vertices, n_faces = int(words[0][2]), int(rest[0][2])
    if n_vertices == 0 or n_faces == 0:
        return None
    return (_PLY_FORMAT_LINES[lines[1]], vertex, count_type, index_type, n_vertices, n_faces)


def _read_ply_fast(data, offset):
    """``(points, faces, vertex_data)`` of a binary PLY of the plain layout whose faces are all
    triangles, read with ``np.frombuffer`` on structured dtypes; None otherwise.

    None (then meshio reads the file and names its problems) unless the header is of the plain
    layout (:func:`_ply_fast_layout`), the body holds exactly the announced vertices and
    triangles, byte for byte, and every face's count is 3. What it returns is what meshio's
    binary reader returns for such a file (the same dtypes, read with the same byte order).
    """
    end = data.find(b"end_header", 0, _PLY_HEADER_LIMIT)
    layout = _ply_fast_layout(data, end)
    if layout is None:
        return None
    order, vertex, count_type, index_type, n_vertices, n_faces = layout
    vertex_dtype = np.dtype([(name, order + _PLY_BINARY_TYPES[t]) for name, t in vertex])
    face_dtype = np.dtype([("count", order + _PLY_BINARY_TYPES[count_type]),
                           ("data", order + _PLY_BINARY_TYPES[index_type], (3,))])
    n_vertex_bytes = n_vertices * vertex_dtype.itemsize
    if len(data) - offset != n_vertex_bytes + n_faces * face_dtype.itemsize:
        return None
    records = np.frombuffer(data, dtype=face_dtype, count=n_faces, offset=offset + n_vertex_bytes)
    if not np.all(records["count"] == 3):
        return None
    table = np.frombuffer(data, dtype=vertex_dtype, count=n_vertices, offset=offset)
    points = np.empty((n_vertices, 3), dtype=np.result_type(*(table[c].dtype for c in "xyz")))
    for column, name in enumerate("xyz"):
        points[:, column] = table[name]
    faces = records["data"]
    vertex_data = {name: np.asarray(table[name], dtype=np.float64)
                   for name, _ in vertex if name not in ("x", "y", "z")}
    return points, faces, vertex_data


def _read_with_meshio(path, fmt, data):
    try:
        if fmt == "ply":
            _check_ply_header(path, data)
            ply_format, elements, offset = _ply_layout(path, data)
            _check_ply_size(path, ply_format, elements, len(data) - offset)
            if ply_format == "ascii":
                _check_ply_records(path, elements, data[offset:])
            else:
                fast = _read_ply_fast(data, offset)
                if fast is not None:
                    return fast
            mesh = _ply_read_buffer(_ply_buffer(data))
        else:
            _check_last_obj_record(path, data)
            mesh = _obj_read_buffer(_io.StringIO(_obj_without_attributes(data.decode("utf-8"))))
    except MeshFileError:
        raise
    except Exception as exc:  # meshio raises ReadError, ValueError, IndexError, KeyError, ...
        detail = str(exc) or type(exc).__name__
        raise MeshFileError(f"{path}: not a readable {fmt.upper()} mesh ({detail})") from None

    kinds = {}
    for cell in mesh.cells:
        if len(cell.data):
            kinds[cell.type] = kinds.get(cell.type, 0) + len(cell.data)
    if set(kinds) - {"triangle"}:
        found = ", ".join(f"{n} {kind}" for kind, n in kinds.items())
        raise MeshFileError(
            f"{path}: only triangle meshes are supported; found {found} cells (triangulate first)"
        )
    blocks = [c.data for c in mesh.cells if c.type == "triangle"]
    faces = np.concatenate(blocks) if blocks else np.zeros((0, 3), dtype=np.int64)
    points = np.asarray(mesh.points)
    if fmt == "ply":
        _check_ply_content(path, ply_format, elements, data[offset:], len(points), faces)
    vertex_data = {
        name: np.asarray(values, dtype=np.float64)
        for name, values in mesh.point_data.items()
        if np.ndim(values) == 1 and len(values) == len(points)
    }
    return points, faces, vertex_data


def _validated(path, points, faces, fmt=None):
    if points.ndim != 2 or points.shape[0] == 0:
        raise MeshFileError(f"{path}: the mesh has no vertices")
    if points.shape[1] != 3:
        raise MeshFileError(f"{path}: vertices must have 3 coordinates; found {points.shape[1]}")
    if len(faces) == 0:
        raise MeshFileError(f"{path}: the mesh has no triangles")
    v = np.ascontiguousarray(points, dtype=np.float64)
    bad = ~np.isfinite(v).all(axis=1)
    if bad.any():
        raise MeshFileError(
            f"{path}: {int(bad.sum())} vertices have NaN or inf coordinates "
            f"(first: vertex {int(np.argmax(bad))})"
        )
    f = np.ascontiguousarray(faces, dtype=np.int64)
    lo, hi = int(f.min()), int(f.max())
    if fmt == "obj" and (lo < 0 or hi >= len(v)):
        # OBJ counts vertices from 1 and meshio subtracted 1: report the indices of the file
        lo, hi = lo + 1, hi + 1
        detail = ""
        if lo < 0:
            detail = " (relative, negative, indices are not supported)"
        elif lo == 0:
            detail = " (0 is not a vertex: OBJ counts from 1)"
        raise MeshFileError(
            f"{path}: OBJ faces must index vertices 1..{len(v)}; found indices in [{lo}, {hi}]"
            f"{detail}"
        )
    if lo < 0 or hi >= len(v):
        raise MeshFileError(
            f"{path}: faces must index vertices 0..{len(v) - 1}; found indices in [{lo}, {hi}]"
        )
    return v, f


def read_mesh(path: PathLike, *, return_vertex_data: bool = False, return_defects: bool = False
              ) -> (tuple[FloatArray, IntArray]
                    | tuple[FloatArray, IntArray, dict[str, FloatArray]]
                    | tuple[FloatArray, IntArray, MeshDefects]
                    | tuple[FloatArray, IntArray, dict[str, FloatArray], MeshDefects]):
    """Read a triangle mesh from a .ply (ASCII or binary), .off or .obj file.

    Parameters
    ----------
    path : str or os.PathLike
        The format is chosen by the extension (case-insensitive).
    return_vertex_data : bool, optional
        Also return the scalar per-vertex properties stored in the file (PLY only).
    return_defects : bool, optional
        Also return what :func:`meshgeo.find_defects` found (the warning's counts), to pass on to
        :func:`meshgeo.clean_mesh` (``defects=``) so that the search is not repeated.

    Returns
    -------
    vertices : (n, 3) float64 array
    faces : (m, 3) int64 array
        Faces as stored, 0-based; nothing removed or reordered.
    vertex_data : dict of str to (n,) float64 array
        Only with ``return_vertex_data``.
    defects : MeshDefects
        Only with ``return_defects`` (last).

    Raises
    ------
    FileNotFoundError
        ``path`` does not exist.
    MeshFileError (a ValueError)
        Unsupported extension; unparsable file; non-triangle faces (quads, polygons, mixed);
        no vertices or no triangles; NaN or inf coordinates; face indices out of range;
        content that disagrees with the counts of the header (truncated file, last record cut short,
        data past the counts); counts above ``2**31 - 1``; a file larger than available memory.

    Warns
    -----
    MeshWarning
        When the mesh has duplicated, degenerate or zero-area faces, non-manifold edges or
        vertices, or unreferenced vertices, with the count of each (see
        :func:`meshgeo.find_defects`). The mesh is returned unchanged.
    """
    path, fmt = _mesh_path(path)
    if not path.exists():
        raise FileNotFoundError(f"mesh file not found: {path}")
    if not path.is_file():
        raise MeshFileError(f"{path}: not a regular file")
    size, available = path.stat().st_size, work.available_memory()
    if available is not None and size > available:
        raise MeshFileError(
            f"{path}: the file has {size} bytes, more than the {available} bytes of memory "
            "available to read it"
        )
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise MeshFileError(f"{path}: cannot be read ({exc.strerror or exc})") from None
    if not data.strip():
        raise MeshFileError(f"{path}: the file is empty")
    if fmt == "off":
        points, faces, vertex_data = _read_off(path, data)
    else:
        points, faces, vertex_data = _read_with_meshio(path, fmt, data)
    v, f = _validated(path, points, faces, fmt)

    defects = find_defects(v, f)
    if not defects.is_clean:
        warnings.warn(
            f"{path.name}: {defects.summary()} (returned as stored; see meshgeo.clean_mesh)",
            MeshWarning,
            stacklevel=2,
        )
    out: tuple = (v, f)
    if return_vertex_data:
        out += (vertex_data,)
    if return_defects:
        out += (defects,)
    return out


# --------------------------------------------------------------------------- writing
def write_mesh(path: PathLike, vertices: npt.ArrayLike, faces: npt.ArrayLike,
               vertex_data: Mapping[str, npt.ArrayLike] | None = None, *, binary: bool = True
               ) -> Path:
    """Write a triangle mesh to .ply, .off or .obj, atomically (temporary file, then rename).

    Parameters
    ----------
    path : str or os.PathLike
        Destination; the format is chosen by the extension. Parent directories are created.
    vertices : (n, 3) float array
    faces : (m, 3) int array
    vertex_data : dict of str to (n,) array, optional
        Scalar per-vertex fields, stored as float64 vertex properties in PLY. OFF and OBJ cannot
        store them: they are then left out with a :class:`~meshgeo.MeshWarning`.
    binary : bool, optional
        Binary little-endian PLY (default) or ASCII PLY; ignored for OFF and OBJ (always text).

    Returns
    -------
    path : pathlib.Path

    Notes
    -----
    Coordinates round-trip exactly through binary PLY (float64 properties) and through OFF/OBJ
    (shortest repr of each float). A reader never sees a half-written file: the data go to a
    temporary sibling first, which is fsynced and then renamed onto ``path``.
    """
    path, fmt = _mesh_path(path)
    v, f = as_mesh(vertices, faces)
    point_data = {}
    for name, values in (vertex_data or {}).items():
        if not isinstance(name, str) or not name.isidentifier():
            raise ValueError(f"`vertex_data` keys must be identifier-like strings; got {name!r}")
        array = np.asarray(values)
        if (array.dtype == object or not np.issubdtype(array.dtype, np.number)
                or array.shape != (len(v),)):
            raise ValueError(
                f"`vertex_data[{name!r}]` must be a real (n,) array with n = {len(v)}; "
                f"got shape {array.shape}, dtype {array.dtype}"
            )
        point_data[name] = np.ascontiguousarray(array, dtype=np.float64)
    if point_data and fmt != "ply":
        warnings.warn(
            f"{path.name}: .{fmt} cannot store vertex data; not written: {sorted(point_data)}",
            MeshWarning,
            stacklevel=2,
        )
        point_data = {}
    if len(v) > _MAX_FILE_INDEX + 1:
        raise ValueError(
            f"`vertices` has {len(v)} vertices; mesh files index vertices with 32-bit integers "
            f"(at most {_MAX_FILE_INDEX + 1} vertices)"
        )
    # 32-bit indices: what the formats store (meshio would print a warning and cast itself).
    mesh = meshio.Mesh(v, [("triangle", f.astype(np.int32))], point_data=point_data)

    def write(tmp):
        if fmt == "ply":
            meshio.ply.write(str(tmp), mesh, binary=binary)
        elif fmt == "off":
            meshio.off.write(str(tmp), mesh)
        else:
            meshio.obj.write(str(tmp), mesh)
        _drop_timestamp(tmp)

    return atomic_write(path, write)


#: meshio's header comment, with its version and the time of writing (PLY, OBJ).
_MESHIO_COMMENT = re.compile(rb"^(comment|#) Created by meshio[^\n]*\n", re.MULTILINE)


def _drop_timestamp(path):
    """Replace meshio's timestamped header comment, so one mesh always gives the same bytes."""
    with open(path, "r+b") as fh:
        head = fh.read(4096)
        match = _MESHIO_COMMENT.search(head)
        if match is None:
            return
        rest = fh.read()
        fh.seek(0)
        fh.write(head[:match.start()] + match.group(1) + b" written by meshgeo\n"
                 + head[match.end():] + rest)
        fh.truncate()
