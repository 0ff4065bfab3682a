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
"""

import io as _io
import os
import warnings
from pathlib import Path

import meshio
import numpy as np

# meshio's format modules export only read(filename); their buffer readers let us hand over a
# patched header without a temporary file. Private, so imported here, in one place.
from meshio.obj._obj import read_buffer as _obj_read_buffer
from meshio.ply._ply import read_buffer as _ply_read_buffer

from ._checks import MeshWarning
from .array_store import atomic_write

_FORMATS = {".ply": "ply", ".off": "off", ".obj": "obj"}
_OFF_KEYWORDS = {"OFF", "COFF", "NOFF", "CNOFF", "NCOFF", "STOFF", "STCOFF", "STNOFF"}
_MAX_FILE_INDEX = int(np.iinfo(np.int32).max)  # faces are written as 32-bit integers
_PLY_HEADER_LIMIT = 1 << 20  # bytes; a header longer than 1 MiB is not a mesh header


class MeshFileError(ValueError):
    """A mesh file that is unreadable or is not a valid triangle mesh; the message names the path."""


def _mesh_path(path):
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"`path` must be a str or os.PathLike; got {type(path).__name__}")
    path = Path(path)
    fmt = _FORMATS.get(path.suffix.lower())
    if fmt is None:
        raise MeshFileError(
            f"{path}: unsupported extension {path.suffix!r}; expected one of .ply, .off, .obj"
        )
    return path, fmt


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
    if len(body) < n_vertices + n_faces:
        raise MeshFileError(
            f"{path}: the header announces {n_vertices} vertices and {n_faces} faces, "
            f"but only {len(body)} data lines follow (truncated file?)"
        )
    try:
        vertices = _parse_off_vertices(body[:n_vertices])
    except ValueError as exc:
        raise MeshFileError(f"{path}: bad vertex line ({exc})") from None
    try:
        faces = _parse_off_faces(path, body[n_vertices : n_vertices + n_faces])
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
def _ply_buffer(path, data):
    """Check the PLY header (meshio hangs without ``end_header``) and patch ``vertex_index``."""
    if not data.startswith(b"ply"):
        raise MeshFileError(f"{path}: not a PLY file (it does not start with 'ply')")
    end = data.find(b"end_header", 0, _PLY_HEADER_LIMIT)
    if end < 0:
        raise MeshFileError(f"{path}: the PLY header has no 'end_header' line (truncated or not PLY)")
    header = data[:end]
    lines = header.split(b"\n")
    patched = [
        line[: -len(b"vertex_index")] + b"vertex_indices"
        if line.startswith(b"property list") and line.rstrip(b"\r").endswith(b" vertex_index")
        else line
        for line in (raw.rstrip(b"\r") for raw in lines)
    ]
    return _io.BytesIO(b"\n".join(patched) + data[end:])


def _obj_without_attributes(text):
    """Drop ``vt``/``vn`` lines: meshio rejects files whose counts differ from the vertex count."""
    return "\n".join(
        line for line in text.splitlines() if not line.lstrip().startswith(("vt ", "vn ", "vt\t", "vn\t"))
    )


def _read_with_meshio(path, fmt, data):
    try:
        if fmt == "ply":
            mesh = _ply_read_buffer(_ply_buffer(path, data))
        else:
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
    vertex_data = {
        name: np.asarray(values, dtype=np.float64)
        for name, values in mesh.point_data.items()
        if np.ndim(values) == 1 and len(values) == len(points)
    }
    return points, faces, vertex_data


def _validated(path, points, faces):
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
    if lo < 0 or hi >= len(v):
        raise MeshFileError(
            f"{path}: faces must index vertices 0..{len(v) - 1}; found indices in [{lo}, {hi}]"
        )
    return v, f


def read_mesh(path, *, return_vertex_data=False):
    """Read a triangle mesh from a .ply (ASCII or binary), .off or .obj file.

    Parameters
    ----------
    path : str or os.PathLike
        The format is chosen by the extension (case-insensitive).
    return_vertex_data : bool, optional
        Also return the scalar per-vertex properties stored in the file (PLY only).

    Returns
    -------
    v : (n, 3) float64 array
    f : (m, 3) int64 array
        Faces as stored, 0-based; nothing removed or reordered.
    vertex_data : dict of str to (n,) float64 array
        Only with ``return_vertex_data``.

    Raises
    ------
    FileNotFoundError
        ``path`` does not exist.
    MeshFileError (a ValueError)
        Unsupported extension; unparsable file; non-triangle faces (quads, polygons, mixed);
        no vertices or no triangles; NaN or inf coordinates; face indices out of range.

    Warns
    -----
    MeshWarning
        When the mesh has duplicated, degenerate or zero-area faces, non-manifold edges or
        vertices, or unreferenced vertices, with the count of each (see
        :func:`meshgeo.find_defects`). The mesh is returned unchanged.
    """
    from .cleaning import find_defects

    path, fmt = _mesh_path(path)
    if not path.exists():
        raise FileNotFoundError(f"mesh file not found: {path}")
    if not path.is_file():
        raise MeshFileError(f"{path}: not a regular file")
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
    v, f = _validated(path, points, faces)

    defects = find_defects(v, f)
    if not defects.is_clean:
        warnings.warn(
            f"{path.name}: {defects.summary()} (returned as stored; see meshgeo.clean_mesh)",
            MeshWarning,
            stacklevel=2,
        )
    if return_vertex_data:
        return v, f, vertex_data
    return v, f


# --------------------------------------------------------------------------- writing
def write_mesh(path, v, f, vertex_data=None, *, binary=True):
    """Write a triangle mesh to .ply, .off or .obj, atomically (temporary file, then rename).

    Parameters
    ----------
    path : str or os.PathLike
        Destination; the format is chosen by the extension. Parent directories are created.
    v : (n, 3) float array
    f : (m, 3) int array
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
    from ._checks import as_mesh

    path, fmt = _mesh_path(path)
    v, f = as_mesh(v, f)
    point_data = {}
    for name, values in (vertex_data or {}).items():
        if not isinstance(name, str) or not name.isidentifier():
            raise ValueError(f"`vertex_data` keys must be identifier-like strings; got {name!r}")
        array = np.asarray(values)
        if array.dtype == object or not np.issubdtype(array.dtype, np.number) or array.shape != (len(v),):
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
            f"`v` has {len(v)} vertices; mesh files index vertices with 32-bit integers "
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

    return atomic_write(path, write)
