"""Reading point clouds: a PLY with vertices only (ASCII or binary), .xyz/.pts text, .npy.

Text files are read as CloudCompare and Open3D read them: one point a line, its first three
numbers ``x y z`` (separated by spaces, tabs, commas or semicolons), further columns (normals,
colours, intensity) ignored; blank lines and comment lines (``#`` or ``//``) skipped, a first line
of column names (``X Y Z R G B``, ``//X Y Z``) and a first line holding only the point count (the
``.pts`` convention) skipped. A ``.npy`` file must hold a real ``(n, 3)`` array; it is loaded with
``allow_pickle=False``, so an object array is refused, not unpickled.

Every file is checked as a surface sample before it is returned: finite coordinates (the bad rows
located by line), no two equal points (a pair named), more than one point, more than
``n_neighbors`` points when a neighbourhood size is given, and not all on one line. Errors are
:class:`PointCloudFileError` (a ``ValueError``) naming the file, what was expected and what was
found.
"""

import os
import re
from pathlib import Path

import numpy as np

from ._typing import FloatArray, PathLike

#: The file name suffixes read as point clouds (``.ply`` only when it holds no faces).
CLOUD_SUFFIXES = (".ply", ".xyz", ".pts", ".npy")
#: A cloud whose second principal extent is below this fraction of its first lies on a line.
COLLINEAR_RTOL = 1e-12

_PLY_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2", "int16": "i2",
    "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}
_SEPARATORS = re.compile(r"[\s,;]+")


class PointCloudFileError(ValueError):
    """A point-cloud file that cannot be read or is not a usable surface sample; the message
    names the path, what was expected and what was found."""


def read_point_cloud(path: PathLike, *, n_neighbors: int | None = None) -> FloatArray:
    """Read and check a point cloud from a ``.ply`` (vertices only), ``.xyz``, ``.pts`` or
    ``.npy`` file.

    Parameters
    ----------
    path : str or os.PathLike
        The file; its suffix chooses the format.
    n_neighbors : int, optional
        The neighbourhood size the cloud will be used with: the file must hold more points.

    Returns
    -------
    points : (n, 3) float64 array, C-contiguous
        Finite, pairwise distinct, not all on one line.

    Raises
    ------
    PointCloudFileError
        The file is missing or unreadable; an unknown suffix; a PLY with faces (a mesh) or
        without ``x y z`` vertex properties; a text line whose first three fields are not
        numbers; a ``.npy`` array of the wrong shape or dtype, or an object array; NaN or inf
        coordinates; duplicated points; a single point or fewer than ``n_neighbors + 1``; all
        points on one line.
    TypeError
        ``path`` is not a path, or ``n_neighbors`` not an integer.

    Examples
    --------
    >>> import numpy as np, tempfile, os
    >>> p = np.random.default_rng(0).random((50, 3))
    >>> path = os.path.join(tempfile.mkdtemp(), "cloud.xyz")
    >>> np.savetxt(path, p, header="x y z", comments="//")
    >>> read_point_cloud(path).shape
    (50, 3)
    """
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"`path` must be a str or os.PathLike; got {type(path).__name__}")
    if n_neighbors is not None and (isinstance(n_neighbors, (bool, np.bool_))
                                    or not isinstance(n_neighbors, (int, np.integer))):
        raise TypeError(f"`n_neighbors` must be an integer or None; got "
                        f"{type(n_neighbors).__name__}")
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in CLOUD_SUFFIXES:
        raise PointCloudFileError(f"{path}: expected a point cloud ({', '.join(CLOUD_SUFFIXES)});"
                                  f" found the suffix {path.suffix!r}")
    if not path.is_file():
        raise PointCloudFileError(f"{path}: no such file")
    try:
        if suffix == ".npy":
            points, lines = _read_npy(path), None
        elif suffix == ".ply":
            points, lines = _read_ply(path), None
        else:
            fast = _read_text_fast(path)
            if fast is not None:
                try:
                    return check_point_cloud(fast, path, n_neighbors=n_neighbors)
                except PointCloudFileError:
                    pass  # read again line by line, to name the lines in the message
            points, lines = _read_text(path)
    except OSError as exc:
        raise PointCloudFileError(f"{path}: unreadable ({exc.strerror or exc})") from None
    return check_point_cloud(points, path, n_neighbors=n_neighbors, lines=lines)


def ply_face_count(path: PathLike) -> int:
    """Number of faces a PLY file's header announces (0 when it has no ``face`` element).

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    count : int

    Raises
    ------
    PointCloudFileError
        The header is not a PLY header.
    """
    _, elements, _ = _ply_header(Path(path))
    return sum(count for name, count, _ in elements if name == "face")


def check_point_cloud(points: np.ndarray, path: PathLike, *, n_neighbors: int | None = None,
                      lines: np.ndarray | None = None) -> FloatArray:
    """Check ``points`` read from ``path`` as a surface sample (see :func:`read_point_cloud`).

    Parameters
    ----------
    points : (n, 3) array
    path : str or os.PathLike
        Named in the messages.
    n_neighbors : int, optional
        The file must hold more points than this.
    lines : (n,) int array, optional
        The file line of each point (1-based), to locate bad rows.

    Returns
    -------
    points : (n, 3) float64 array, C-contiguous

    Raises
    ------
    PointCloudFileError
        As :func:`read_point_cloud`.
    """
    where = (lambda rows: "lines " + ", ".join(str(int(lines[r])) for r in rows)) if \
        lines is not None else (lambda rows: "rows " + ", ".join(str(int(r)) for r in rows))
    points = np.ascontiguousarray(points, dtype=np.float64)
    n = len(points)
    if n == 0:
        raise PointCloudFileError(f"{path}: expected points (x y z); found none")
    bad = np.flatnonzero(~np.isfinite(points).all(axis=1))
    if len(bad):
        raise PointCloudFileError(
            f"{path}: expected finite coordinates; found {len(bad)} points with NaN or inf "
            f"({where(bad[:5])}{', ...' if len(bad) > 5 else ''}); remove those rows")
    if n == 1:
        raise PointCloudFileError(f"{path}: expected a surface sample; found a single point")
    if n_neighbors is not None and n <= n_neighbors:
        raise PointCloudFileError(
            f"{path}: expected more than {n_neighbors} points (each point's neighbourhood holds "
            f"{n_neighbors} others); found {n}")
    order = np.lexsort(points.T[::-1])  # equal points become neighbours (np.unique: 2.6x)
    same = (points[order[1:]] == points[order[:-1]]).all(axis=1)
    if same.any():
        k = int(np.flatnonzero(same)[0])
        pair = np.sort(order[[k, k + 1]])
        raise PointCloudFileError(
            f"{path}: expected distinct points; found {int(same.sum())} duplicates "
            f"({where(pair)} are both {points[pair[0]].tolist()}); remove them "
            "(np.unique(points, axis=0))")
    extent = np.linalg.svd(points - points.mean(axis=0), compute_uv=False)
    if not extent[1] > COLLINEAR_RTOL * extent[0]:
        raise PointCloudFileError(
            f"{path}: expected points spanning a surface; found all {n} on one line (principal "
            f"extents {extent[0]:.3g}, {extent[1]:.3g}, {extent[2]:.3g})")
    return points


def _read_npy(path):
    try:
        array = np.load(path, allow_pickle=False)
    except ValueError as exc:
        if "allow_pickle" in str(exc):
            raise PointCloudFileError(f"{path}: expected a numeric (n, 3) array; found an object "
                                      "array (not loaded: it would need unpickling)") from None
        raise PointCloudFileError(f"{path}: not a .npy array file ({exc})") from None
    if not isinstance(array, np.ndarray):
        raise PointCloudFileError(f"{path}: expected one (n, 3) array; found an archive of "
                                  "several (.npz)")
    if array.dtype == bool or not (np.issubdtype(array.dtype, np.floating)
                                   or np.issubdtype(array.dtype, np.integer)):
        raise PointCloudFileError(f"{path}: expected a real (n, 3) array; found dtype "
                                  f"{array.dtype}")
    if array.ndim != 2 or array.shape[1] != 3:
        raise PointCloudFileError(f"{path}: expected an array of shape (n, 3); found shape "
                                  f"{array.shape}")
    return array


#: Lines read ahead to find where a text cloud's numbers start (its header and count lines).
_HEAD_LINES = 20


def _read_text_fast(path):
    """numpy's text reader on a whitespace-separated file whose header is only at its top, or
    None (commas or semicolons, ragged or unusual lines: :func:`_read_text` reads those; 200 000
    lines: 0.8 s instead of 7 s)."""
    with open(path, "rb") as fh:
        head = [fh.readline() for _ in range(_HEAD_LINES)]
    skip = 0
    for raw in head:
        line = raw.decode("utf-8", "replace").strip()
        if not line or line.startswith(("#", "//")):
            skip += 1
            continue
        fields = line.split()
        try:
            [float(x) for x in fields[:3]]
        except ValueError:
            skip += 1  # a header of column names
            continue
        if len(fields) == 1:
            skip += 1  # the .pts count line
            continue
        if len(fields) < 3 or "," in line or ";" in line:
            return None
        break
    else:
        return None
    try:
        return np.loadtxt(path, dtype=np.float64, comments=("#", "//"), skiprows=skip,
                          usecols=(0, 1, 2), ndmin=2)
    except ValueError:
        return None


def _read_text(path):
    """Points and the 1-based line of each, from a whitespace/comma/semicolon-separated file."""
    text = path.read_text(errors="replace")
    rows, lines = [], []
    first_data = True
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#") or line.startswith("//"):
            continue
        fields = [s for s in _SEPARATORS.split(line) if s]
        try:
            values = [float(s) for s in fields[:3]]
        except ValueError:
            values = None
        if first_data and values is None:  # a header of column names
            first_data = False
            continue
        if first_data and len(fields) == 1 and values is not None and values[0].is_integer():
            first_data = False  # the .pts count line
            continue
        first_data = False
        if values is None or len(values) < 3:
            raise PointCloudFileError(
                f"{path}: line {number}: expected at least three numbers x y z; found "
                f"{raw.strip()[:60]!r}")
        rows.append(values)
        lines.append(number)
    return (np.array(rows, dtype=np.float64).reshape(-1, 3),
            np.array(lines, dtype=np.int64))


def _ply_header(path):
    with open(path, "rb") as fh:
        head = fh.read(1 << 16)
    end = head.find(b"end_header")
    if not head.startswith(b"ply") or end < 0:
        raise PointCloudFileError(f"{path}: expected a PLY header (ply ... end_header); found "
                                  f"{head[:20]!r}")
    stop = head.index(b"\n", end) + 1 if b"\n" in head[end:] else len(head)
    fmt, elements = None, []
    for line in head[:stop].decode("ascii", "replace").splitlines():
        words = line.split()
        if not words:
            continue
        if words[0] == "format":
            fmt = words[1] if len(words) > 1 else None
        elif words[0] == "element" and len(words) == 3:
            elements.append((words[1], int(words[2]), []))
        elif words[0] == "property" and elements:
            elements[-1][2].append(words[1:])
    if fmt not in ("ascii", "binary_little_endian", "binary_big_endian"):
        raise PointCloudFileError(f"{path}: expected a PLY format ascii or binary; found {fmt!r}")
    return fmt, elements, stop


def _read_ply(path):
    fmt, elements, stop = _ply_header(path)
    faces = sum(count for name, count, _ in elements if name == "face")
    if faces:
        raise PointCloudFileError(f"{path}: expected a point cloud (a PLY with vertices only); "
                                  f"found {faces} faces: a mesh (read it with meshgeo.read_mesh)")
    if not elements or elements[0][0] != "vertex":
        raise PointCloudFileError(f"{path}: expected a PLY whose first element is 'vertex'; "
                                  f"found {[e[0] for e in elements]}")
    _, n, props = elements[0]
    if any(p[0] == "list" for p in props):
        raise PointCloudFileError(f"{path}: expected scalar vertex properties; found a list")
    names = [p[1] for p in props]
    if not {"x", "y", "z"} <= set(names):
        raise PointCloudFileError(f"{path}: expected vertex properties x, y, z; found "
                                  f"{', '.join(names)}")
    columns = [names.index(c) for c in ("x", "y", "z")]
    if fmt == "ascii":
        rows = []
        with open(path, "rb") as fh:
            fh.seek(stop)
            for _ in range(n):
                line = fh.readline()
                if not line:
                    break
                rows.append(line.split())
        if len(rows) < n or any(len(r) < len(names) for r in rows):
            raise PointCloudFileError(f"{path}: expected {n} vertex lines of {len(names)} "
                                      f"numbers; the file stops short")
        try:
            table = np.array([[float(r[c]) for c in columns] for r in rows], dtype=np.float64)
        except ValueError:
            raise PointCloudFileError(f"{path}: expected numbers in the vertex lines") from None
        return table.reshape(-1, 3)
    order = "<" if fmt == "binary_little_endian" else ">"
    try:
        dtype = np.dtype([(f"p{i}", order + _PLY_TYPES[p[0]]) for i, p in enumerate(props)])
    except KeyError as exc:
        raise PointCloudFileError(f"{path}: unknown PLY property type {exc.args[0]!r}") from None
    size = path.stat().st_size
    if size - stop < n * dtype.itemsize:
        raise PointCloudFileError(f"{path}: expected {n} vertices of {dtype.itemsize} bytes; "
                                  f"the file holds {size - stop} bytes after its header")
    data = np.fromfile(path, dtype=dtype, count=n, offset=stop)
    return np.column_stack([data[f"p{c}"].astype(np.float64) for c in columns])
