"""The meshes the mesh parts run on: FAUST or the built-in shape family, and the assignment meshes.

A :class:`MeshCollection` is a labelled list of meshes loaded on demand (FAUST: 100 files of 6 890
vertices each), with a content key per mesh for caches. :func:`shape_collection` gives FAUST when a
directory is passed and the synthetic :mod:`eikgeo.parts.shared.shape_family` otherwise.
:func:`man_pair` and
:func:`sphero_pair` give the assignment's meshes from ``--assets`` (cleaned) or built-in stand-ins.

Every missing or unreadable file raises :class:`eikgeo.runtime.io.InputError` with one line saying
which
file and why.
"""

import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import meshgeo
from eikgeo.parts.shared.shape_family import shape_family
from eikgeo.runtime.io import InputError, cache_key
from meshgeo import file_digest
from meshgeo.cloud_io import ply_face_count

#: FAUST training registrations: ``tr_reg_000`` … ``tr_reg_099``; subject ``i // 10``, pose ``i %
#: 10``.
FAUST_COUNT = 100
FAUST_POSES = 10
FAUST_EXTENSIONS = (".off", ".ply")


@dataclass(frozen=True)
class MeshCollection:
    """Labelled meshes, loaded on demand.

    Attributes
    ----------
    names : tuple of str
    subjects, poses : (n,) int64 arrays
    description : str
        Where the meshes come from, for the report.
    up : str
        The world axis pointing up in these meshes (``'y'`` for FAUST and the family).
    loader : callable
        ``loader(i) -> (v, f)``.
    keys : tuple of str
        A content key per mesh (file digest or construction parameters), for caches.
    shared_faces : bool
        Whether all meshes have the same triangulation (vertex ``j`` corresponds across meshes).
    paths : tuple of Path
        The file of each mesh, when they come from files (empty for built-in meshes), so worker
        processes can read them themselves.
    """

    names: tuple
    subjects: np.ndarray
    poses: np.ndarray
    description: str
    up: str
    loader: object
    keys: tuple
    shared_faces: bool = True
    paths: tuple = ()

    def __len__(self):
        return len(self.names)

    def load(self, i):
        """``(v, f)`` of mesh ``i``."""
        return self.loader(int(i))

    def subset(self, indices):
        """The collection restricted to ``indices`` (in that order)."""
        indices = [int(i) for i in indices]
        loader = self.loader
        return MeshCollection(
            tuple(self.names[i] for i in indices), self.subjects[indices], self.poses[indices],
            self.description + f" (subset of {len(indices)})", self.up,
            lambda j: loader(indices[j]), tuple(self.keys[i] for i in indices), self.shared_faces,
            tuple(self.paths[i] for i in indices) if self.paths else ())


# --------------------------------------------------------------------------- reading files
def method_lines(numbers):
    """``"mesh: Laplacian; geodesics by method"`` for every input a part's ``numbers`` name one
    for (per-mesh entries with ``laplacian``/``geodesics``, or a ``laplacian`` mapping), for the
    command's printed summary."""
    lines = []
    top = numbers.get("laplacian") if isinstance(numbers, dict) else None
    if isinstance(top, dict):
        lines += [f"{name}: {label}" for name, label in top.items()]
    for name, x in (numbers.items() if isinstance(numbers, dict) else ()):
        if isinstance(x, dict) and ("laplacian" in x or "geodesics" in x):
            said = [x["laplacian"]] if "laplacian" in x else []
            said += [f"geodesics by {x['geodesics']}"] if "geodesics" in x else []
            lines.append(f"{x.get('name', name)}: {'; '.join(said)}")
    return lines


#: The Laplacians the parts name in their outputs (``UserMesh.laplacian``).
LAPLACIANS = {
    "cotangent": "cotangent Laplacian (half-cotangent weights)",
    "robust": "robust Laplacian (intrinsic Delaunay on the tufted cover)",
    "point_cloud": "point-cloud Laplacian (robust, on the local tangent triangulations)",
}
#: How the parts compute geodesic distance (``UserMesh.geodesics``).
GEODESICS = {
    "mesh": "fast marching on the mesh",
    "cloud": "fast marching on the point cloud's local triangulations",
}
#: The suffixes always read as point clouds (a ``.ply`` is one when it has no faces).
CLOUD_ONLY_SUFFIXES = (".xyz", ".pts", ".npy")


def is_point_cloud_file(path):
    """Whether ``path`` holds a point cloud: ``.xyz``/``.pts``/``.npy``, or a PLY without faces."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix in CLOUD_ONLY_SUFFIXES:
        return True
    if suffix != ".ply" or not path.is_file():
        return False
    try:
        return ply_face_count(path) == 0
    except (meshgeo.PointCloudFileError, OSError, ValueError):
        return False  # not a PLY header: the mesh reader names the problem


def load_mesh_file(path, what="mesh", *, return_defects=False):
    """``(v, f)`` from a .ply/.off/.obj file, or `InputError` naming the file and the reason.

    Defect warnings of :func:`meshgeo.read_mesh` are returned, not shown: ``(v, f, warnings)``;
    with ``return_defects`` also its :class:`meshgeo.MeshDefects` (for ``clean_mesh(defects=)``).
    """
    path = Path(path)
    if not path.exists():
        raise InputError(f"{what} not found: {path} does not exist")
    if not path.is_file():
        raise InputError(f"{what} unreadable: {path} is not a regular file")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", meshgeo.MeshWarning)
        try:
            v, f, defects = meshgeo.read_mesh(path, return_defects=True)
        except (meshgeo.MeshFileError, ValueError, OSError) as exc:
            raise InputError(f"{what} unreadable: {exc}") from None
    notes = [str(w.message) for w in caught if issubclass(w.category, meshgeo.MeshWarning)]
    return (v, f, notes, defects) if return_defects else (v, f, notes)


def faust_file(faust_dir, index):
    """Path of ``tr_reg_<index>`` in ``faust_dir`` (.off preferred, else .ply), or ``None``."""
    faust_dir = Path(faust_dir)
    stem = f"tr_reg_{index:03d}"
    for ext in FAUST_EXTENSIONS:
        path = faust_dir / (stem + ext)
        if path.is_file():
            return path
    return None


def faust_collection(faust_dir, *, indices=None, missing="raise"):
    """The FAUST training registrations in ``faust_dir`` as a :class:`MeshCollection`.

    Parameters
    ----------
    faust_dir : path
        Directory holding ``tr_reg_000`` … ``tr_reg_099`` as ``.off`` or ``.ply``.
    indices : sequence of int, optional
        Which registrations (default all 100).
    missing : {'raise', 'skip'}
        A requested registration that is absent raises (``'raise'``), or is left out
        (``'skip'``: any subset present is used, in index order; none present still raises).

    Raises
    ------
    InputError
        The directory does not exist, or a requested file is missing (the first one is named,
        with the number missing). Unreadable files raise when loaded.
    """
    if missing not in ("raise", "skip"):
        raise ValueError(f"`missing` must be 'raise' or 'skip'; got {missing!r}")
    faust_dir = Path(faust_dir)
    if not faust_dir.is_dir():
        raise InputError(f"FAUST directory not found: {faust_dir} is not a directory")
    indices = list(range(FAUST_COUNT)) if indices is None else [int(i) for i in indices]
    bad = [i for i in indices if not 0 <= i < FAUST_COUNT]
    if bad:
        raise ValueError(f"`indices` must lie in 0..{FAUST_COUNT - 1}; got {bad[:5]}")
    paths = [faust_file(faust_dir, i) for i in indices]
    absent = [i for i, p in zip(indices, paths) if p is None]
    if absent and (missing == "raise" or len(absent) == len(indices)):
        raise InputError(
            f"FAUST mesh not found: {faust_dir / f'tr_reg_{absent[0]:03d}'}.off (or .ply) does not "
            f"exist ({len(absent)} of {len(indices)} registrations missing)")
    if absent:
        indices, paths = zip(*[(i, p) for i, p in zip(indices, paths) if p is not None])

    def loader(j):
        v, f, _ = load_mesh_file(paths[j], "FAUST mesh")
        return v, f

    idx = np.asarray(indices, dtype=np.int64)
    return MeshCollection(
        names=tuple(p.stem for p in paths), subjects=idx // FAUST_POSES, poses=idx % FAUST_POSES,
        description=f"FAUST training registrations from {faust_dir} ({len(paths)} meshes)",
        up="y", loader=loader, keys=tuple(file_digest(p)[:24] for p in paths), paths=tuple(paths))


def file_collection(paths, *, labels=None, what="mesh"):
    """User mesh files as a :class:`MeshCollection` (each file checked to exist before any work).

    Parameters
    ----------
    paths : sequence of path
        ``.ply`` / ``.off`` / ``.obj`` files; their stems name the meshes (distinct stems needed,
        since output files are named after them).
    labels : sequence of int, optional
        A class label per mesh (the ``subjects``); default one class per mesh.
    what : str
        What the files are, for error messages (e.g. ``"--mesh"``).

    Raises
    ------
    InputError
        A file is missing or not a regular file (all missing ones are named), or two files share
        a stem. Unreadable files raise when loaded.
    """
    paths = [Path(p) for p in paths]
    if not paths:
        raise InputError(f"{what}: no mesh files given")
    absent = [str(p) for p in paths if not p.is_file()]
    if absent:
        raise InputError(f"{what} not found: {', '.join(absent)} "
                         f"({'does' if len(absent) == 1 else 'do'} not exist or not a regular "
                         "file)")
    stems = [p.stem for p in paths]
    clash = sorted({s for s in stems if stems.count(s) > 1})
    if clash:
        raise InputError(f"{what}: several files are named {clash[0]!r} (outputs are named after "
                         f"the file stem; rename one)")
    labels = np.arange(len(paths)) if labels is None else np.asarray(labels, dtype=np.int64)
    if labels.shape != (len(paths),):
        raise ValueError(f"`labels` must have one entry per path ({len(paths)}); got shape "
                         f"{labels.shape}")

    def loader(j):
        v, f, _ = load_mesh_file(paths[j], what)
        return v, f

    return MeshCollection(
        names=tuple(stems), subjects=labels, poses=np.zeros(len(paths), np.int64),
        description=f"{len(paths)} mesh file(s): {', '.join(p.name for p in paths[:5])}"
                    f"{' ...' if len(paths) > 5 else ''}",
        up="y", loader=loader, keys=tuple(file_digest(p)[:24] for p in paths),
        shared_faces=False, paths=tuple(paths))


def family_collection(family):
    """A :class:`eikgeo.parts.shared.shape_family.ShapeFamily` as a :class:`MeshCollection`."""
    base = family.cache_key()
    names = tuple(f"s{s}_p{p}" for s, p in zip(family.subjects, family.poses))
    return MeshCollection(
        names=names, subjects=family.subjects.copy(), poses=family.poses.copy(),
        description=family.description(), up="y", loader=family.mesh,
        keys=tuple(cache_key(family=base, index=i) for i in range(len(family))))


def mesh_file_record(path):
    """The digest record beside a written built-in mesh file: ``<file>.sha256``."""
    path = Path(path)
    return path.with_name(path.name + ".sha256")


def _verified(path):
    """Why the mesh file ``path`` cannot be used (None if its digest record matches it)."""
    record = mesh_file_record(path)
    if not record.is_file():
        return f"it has no digest record {record.name}"
    try:
        expected = record.read_text(encoding="ascii").strip()
        found = file_digest(path)
    except (OSError, UnicodeDecodeError) as exc:
        return f"it cannot be read ({exc})"
    if found != expected:
        return f"its SHA-256 {found[:16]}… does not match its record {expected[:16]}…"
    return None


def collection_files(collection, folder):
    """Files of the meshes of ``collection``: its own, or its built-in meshes written to ``folder``.

    A built-in mesh is written once as binary PLY (exact coordinates), named after its key
    (``mesh-<key>.ply``), with the file's SHA-256 in ``mesh-<key>.ply.sha256``. Every later call
    verifies each file against that record before it is used; a file that is missing, truncated,
    changed or without its record is written again from the mesh (with a `meshgeo.MeshWarning`
    naming it and why, when a file was there), so a damaged cache never changes a result and
    never drops a mesh.
    """
    if collection.paths:
        return [Path(p) for p in collection.paths]
    folder = Path(folder)
    files = []
    for i, key in enumerate(collection.keys):
        path = folder / f"mesh-{key}.ply"
        problem = _verified(path) if path.exists() else "missing"
        if problem is not None:
            if problem != "missing":
                warnings.warn(f"ignoring the cached mesh {path}: {problem}; writing it again",
                              meshgeo.MeshWarning, stacklevel=2)
            meshgeo.write_mesh(path, *collection.load(i))
            digest = file_digest(path)
            meshgeo.atomic_write(mesh_file_record(path),
                                 lambda tmp, d=digest: tmp.write_text(d + "\n", encoding="ascii"))
        files.append(path)
    return files


def shape_collection(faust=None, *, quick=False):
    """FAUST from ``faust`` if given, else the built-in shape family.

    With ``quick`` the family is built at low resolution (4 subjects × 4 poses) and FAUST is cut to
    subjects 0–3 in poses 0–3 (16 meshes).
    """
    if faust is not None:
        indices = [10 * s + p for s in range(4) for p in range(4)] if quick else None
        return faust_collection(faust, indices=indices)
    if quick:
        return family_collection(shape_family(4, 4, resolution="low"))
    return family_collection(shape_family(10, 10, resolution="normal"))


# --------------------------------------------------------------------------- assignment meshes
@dataclass(frozen=True)
class NamedMesh:
    """A mesh with its name, where it came from and what was done to it."""

    name: str
    v: np.ndarray
    f: np.ndarray
    source: str
    up: str = "z"
    #: As ``UserMesh``'s: an assignment mesh is a cleaned manifold mesh.
    kind = "mesh"
    non_manifold = 0
    is_cloud = False
    laplacian = "cotangent"
    geodesics = "mesh"


def assignment_mesh(assets, name, *, clean=True):
    """``assets/name`` read and, with ``clean``, repaired by :func:`meshgeo.clean_mesh`.

    Cleaning removes duplicated and degenerate faces, cuts non-manifold edges down to two faces
    and splits pinched vertices (``make_manifold=True``); the returned ``source`` says what was
    found and removed.
    """
    path = Path(assets) / name
    v, f, notes, defects = load_mesh_file(path, f"assignment mesh {name}", return_defects=True)
    source = f"{path} ({len(v)} vertices, {len(f)} faces)"
    if clean:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", meshgeo.MeshWarning)
            v, f, _, report = meshgeo.clean_mesh(v, f, make_manifold=True, return_report=True,
                                                 defects=defects)
        if report.changed:
            source += f"; cleaned: {report.summary()} → {len(v)} vertices, {len(f)} faces"
        else:
            source += "; clean as stored"
    return NamedMesh(Path(name).stem, v, f, source)


def man_pair(assets=None, *, quick=False):
    """``man1``/``man2`` from ``assets`` (cleaned), or two poses of one family subject."""
    if assets is not None:
        return [assignment_mesh(assets, f"man{i}.ply") for i in (1, 2)]
    family = shape_family(1, 4, resolution="low")
    out = []
    for label, pose in (("man1", 0), ("man2", 3)):
        v, f = family.mesh(pose)
        out.append(NamedMesh(label, v, f,
                             f"built-in stand-in: subject 0, pose {pose} of the shape family "
                             f"(low resolution, {len(v)} vertices)", up="y"))
    return out


#: Built-in spherocylinders: the same total length 1 with radii 1/3 and 1/10, like the assignment's.
SPHERO_RADII = (1.0 / 3.0, 0.1)


def sphero_pair(assets=None, *, quick=False):
    """``sphero_cyl1``/``sphero_cyl2`` from ``assets``, or two built-in capsules.

    The stand-ins are capsules of total length 1 (cylinder plus two caps) and radii 1/3 and 1/10,
    triangulated like the assignment's pair (one shared triangulation), so they are far from
    isometric in the ordinary metric while their caps are the same unit-area
    hemispheres in the scale-invariant metric (Gaussian curvature vanishes on the cylinders).
    """
    if assets is not None:
        return [assignment_mesh(assets, f"sphero_cyl{i}.ply") for i in (1, 2)]
    out = []
    for i, radius in enumerate(SPHERO_RADII, start=1):
        # the assignment's construction: 20 vertices around, 10 bands per cap, one band along the
        # cylinder, so both meshes share a triangulation (402 vertices, 800 faces)
        v, f = meshgeo.capsule(radius, 1.0 - 2.0 * radius, n_around=20, n_along=1, n_cap=10)
        out.append(NamedMesh(f"sphero_cyl{i}", v, f,
                             f"built-in capsule: radius {radius:.3g}, total length 1, 20 vertices "
                             "around, 10 bands per cap, one along the cylinder "
                             f"({len(v)} vertices)"))
    return out
