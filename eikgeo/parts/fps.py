"""Part 5 — farthest point sampling on meshes, uniform and weighted by mean curvature.

Greedy farthest point sampling (FPS, :func:`fmm.farthest_point_sampling`) picks each point as the
vertex farthest, geodesically, from all earlier ones. It is incremental: the first ``n`` points of a
run for ``N > n`` points are the run for ``n``, so one run to the largest ``n`` gives every sampling
(and ``<mesh>_fps.txt`` holds that run, one vertex index a line).

The weighted (anisotropic) variant measures distances with the slowness
``cost = 1 + |H| / mean |H|`` (``|H|`` the unsigned mean curvature, clipped at its 95th percentile
so a few crease vertices do not dominate): travel is slower where the surface is curved, so the
samples' geodesic spacing there shrinks like ``1 / cost`` and their density grows like ``cost²``.

Inputs: ``--mesh PATH`` (repeatable; read and cleaned), ``--faust DIR`` (any subset of the
registrations: up to three of those present are sampled), or neither (three meshes of the built-in
shape family). See ``docs/fps.md``.
"""

import time
import warnings
from pathlib import Path

import numpy as np

import fmm
import meshgeo
import spectral
from eikgeo.parts.shared.datasets import FAUST_COUNT, faust_file, load_mesh_file, shape_collection
from eikgeo.parts.shared.mesh_plotting import (
    GEODESICS,
    LAPLACIANS,
    Margins,
    UserMesh,
    colorbar,
    column_titles,
    mesh_figure,
    output_file,
    plot_cloud,
    plot_mesh,
    plot_points,
    read_user_mesh,
    require_inputs,
    row_label,
    unique_names,
    unsigned_mean_curvature,
    user_laplacian,
    user_marcher,
    value_norm,
)
from eikgeo.parts.texts import fps as texts
from eikgeo.report.answers import answer, row
from eikgeo.runtime import mesh_cache as _mesh_cache
from eikgeo.runtime.io import (
    InputError,
    cache_key,
    cached_arrays,
    part_folder,
    part_result,
    save_figure,
    write_text,
)
from eikgeo.runtime.options import FAUST, Option, existing_file, int_list, non_negative_int
from eikgeo.runtime.print_size import print_style

PART = "fps"
ITEM = "1.5"
TITLE = "Farthest point sampling: uniform and curvature-weighted"
SAMPLE_COUNTS = (10, 50, 200, 1000)
QUICK_SAMPLE_COUNTS = (10, 50, 200)
#: FAUST meshes shown when present (different subjects and poses): tr_reg_000, tr_reg_037,
#: tr_reg_081.
MESH_INDICES = (0, 37, 81)
#: At most this many FAUST registrations are sampled (the first of MESH_INDICES present, then
#: others).
FAUST_SHOWN = 3
#: Percentile at which |H| is clipped before it becomes a cost.
CURVATURE_CLIP_PERCENTILE = 95.0
#: The slowness map's colour saturates at this percentile (a few finger tips would pale the rest).
SLOWNESS_COLOUR_PERCENTILE = 90.0
#: Meshes with more faces are drawn through a vertex-clustered copy of about this many faces: a
#: panel is about 360 pixels wide, and matplotlib draws (and depth-sorts) every face it is given
#: (1.31 million faces took 23 s a panel; the samples are drawn at their own vertices). The
#: clustering leaves up to about 1.5 times this many faces.
DISPLAY_FACES = 15_000
#: Memory of the part on one mesh above what its mesh already holds, measured (docs/memory.md):
#: bytes a vertex, and a fixed part (matplotlib's figures, the report).
MEMORY_PER_VERTEX = 1_400
MEMORY_BASE = 250 << 20

OPTIONS = (
    Option("mesh", "a mesh (.ply/.off/.obj; cleaned, non-manifold edges kept) or a point cloud "
           "(.xyz/.pts/.npy or a .ply of vertices only) to sample; repeatable",
           existing_file, repeat=True, metavar="PATH"),
    FAUST,
    Option("n", "sample counts, ascending (default 10,50,200,1000; each below the vertex count)",
           int_list, metavar="N1,N2,..."),
    Option("first", "first sample's vertex index (default: the topmost vertex of each mesh)",
           non_negative_int, metavar="VERTEX"),
)


# --------------------------------------------------------------------------- numerics
def curvature_cost(v, f):
    """Slowness ``1 + |H| / mean |H|`` with ``|H|`` clipped at its 95th percentile, ``(n,)``.

    A flat mesh (``mean |H|`` below ``1e-9`` over the bounding-box diagonal, or a clipped ``|H|``
    of 0, as on a plane with a few bent vertices) has no curvature to weight by: its cost is 1
    everywhere, and weighted sampling is the uniform one (``cost_range`` says ``[1, 1]``).
    """
    magnitude = np.abs(spectral.mean_curvature(v, f))
    magnitude = np.minimum(magnitude, np.percentile(magnitude, CURVATURE_CLIP_PERCENTILE))
    scale = float(np.linalg.norm(np.ptp(v, axis=0)))
    mean = float(magnitude.mean())
    if not mean > 1e-9 / max(scale, 1e-300):
        return np.ones(len(v))
    return 1.0 + magnitude / mean


def hexagonal_covering_radius(area, n):
    """Covering radius of ``n`` points in a regular hexagonal arrangement over ``area``.

    Kershner: the thinnest covering of the plane by equal discs is hexagonal; each disc of radius
    ``r`` then covers a hexagon of area ``3√3 r² / 2``, so ``r = sqrt(2 A / (3√3 n))``.
    """
    return float(np.sqrt(2.0 * area / (3.0 * np.sqrt(3.0) * n)))


def sample(v, f, n, *, first, cost=None):
    """``(points (n + 1,), radius (n + 1,))``: FPS with one extra point, whose radius is the
    covering radius of the first ``n``."""
    return fmm.farthest_point_sampling(v, f, n + 1, first=first, cost=cost, return_radius=True)


def top_vertex(v, up):
    """Index of the topmost vertex along the ``up`` axis."""
    return int(np.argmax(v[:, {"y": 1, "z": 2}[up]]))


#: How a non-manifold mesh is served, said in the warning.
NON_MANIFOLD_SERVED = ("sampled as it is (fmm.MeshMarcher marches any triangle soup); curvature "
                       "weights from the robust Laplacian (tufted intrinsic Delaunay cover)")


def user_cost(m):
    """:func:`curvature_cost` of a manifold mesh; on a point cloud or a non-manifold mesh the
    same slowness from ``|H| = ½ |M⁻¹ L V|`` with its own (robust) Laplacian."""
    if not (m.is_cloud or m.non_manifold):
        return curvature_cost(m.v, m.f)
    magnitude = unsigned_mean_curvature(m)
    magnitude = np.minimum(magnitude, np.percentile(magnitude, CURVATURE_CLIP_PERCENTILE))
    scale = float(np.linalg.norm(np.ptp(m.v, axis=0)))
    mean = float(magnitude.mean())
    if not mean > 1e-9 / max(scale, 1e-300):
        return np.ones(len(m.v))
    return 1.0 + magnitude / mean


def user_marchers(m, *, progress=False):
    """``(uniform, weighted)`` marchers of ``m``: one :class:`fmm.MeshMarcher` for a mesh; for
    a cloud :class:`fmm.PointCloudMarcher` and, for the weighted run (its ``farthest_points``
    takes no cost), a MeshMarcher on the PointCloudMarcher's own triangles (compact stencil, as
    it marches them); ``progress`` shows a mesh marcher's construction."""
    marcher = user_marcher(m, progress=progress)
    if not m.is_cloud:
        return marcher, marcher
    with warnings.catch_warnings():  # degenerate fan triangles: PointCloudMarcher ignores them
        warnings.simplefilter("ignore", meshgeo.MeshWarning)
        return marcher, fmm.MeshMarcher(m.v, marcher.faces, stencil="compact")


def compute_samplings(m, n_max, first, *, progress=False):
    """Uniform and weighted FPS runs of ``n_max`` points (and one more, for the radius), on one
    marcher (its precomputation is most of a run on a big mesh: built once for both)."""
    cost = user_cost(m)
    t0 = time.perf_counter()
    marcher, weighted = user_marchers(m, progress=progress)
    if m.is_cloud:
        p_u, r_u = marcher.farthest_points(n_max + 1, first=first, return_radius=True)
    else:
        p_u, r_u = marcher.farthest_points(n_max + 1, first=first, return_radius=True,
                                           progress=progress)
    t1 = time.perf_counter()
    p_w, r_w = weighted.farthest_points(n_max + 1, first=first, cost=cost, return_radius=True,
                                        progress=progress)
    t2 = time.perf_counter()
    # the uniform run's seconds include the precomputation
    return {"uniform": p_u, "uniform_radius": r_u, "weighted": p_w, "weighted_radius": r_w,
            "cost": cost, "seconds": np.array([t1 - t0, t2 - t1])}


def cached_samplings(mesh, n_max, first, cache_dir, *, progress=False):
    """:func:`compute_samplings`, cached on the mesh's content and the parameters."""
    key = cache_key(mesh=_mesh_cache.mesh_digest(mesh.v, mesh.f), n=n_max, first=first,
                    clip=CURVATURE_CLIP_PERCENTILE,
                    **({"kind": mesh.kind, "non_manifold": mesh.non_manifold}
                       if mesh.is_cloud or mesh.non_manifold else {}))
    directory = None if cache_dir is None else Path(cache_dir) / "fps"
    return cached_arrays(directory, "fps", key,
                         lambda: compute_samplings(mesh, n_max, first, progress=progress))


def memory_needed(n_vertices):
    """Estimated peak bytes of the part on a mesh of ``n_vertices`` (see docs/memory.md)."""
    return MEMORY_BASE + MEMORY_PER_VERTEX * int(n_vertices)


def check_memory(meshes):
    """Refuse (`InputError`, one line) a mesh whose estimated need exceeds the free memory."""
    for m in meshes:
        meshgeo.check_memory(memory_needed(len(m.v)),
                             f"fps on {m.name} ({len(m.v)} vertices, {len(m.f)} faces)",
                             error=InputError)


class DisplayMesh:
    """The display copy of a mesh (:func:`display_copy`), made once and reused for every field
    drawn on it: ``v``, ``f`` and :meth:`values`."""

    def __init__(self, v, f, label=None, count=None):
        self.v, self.f, self._label, self._count = v, f, label, count

    def values(self, values):
        """Per-vertex ``values`` of the mesh carried to the copy (averaged over each cluster);
        ``None`` stays ``None``."""
        if values is None or self._label is None:
            return values
        return np.bincount(self._label, weights=np.asarray(values, float)) / self._count


def display_copy(v, f, max_faces=DISPLAY_FACES):
    """A :class:`DisplayMesh` that looks like ``(v, f)`` in a figure, with at most about
    ``max_faces`` faces.

    Meshes with at most ``max_faces`` faces are kept unchanged. Larger ones are simplified by
    vertex clustering (Rossignac and Borrel): the vertices are snapped to a grid of cubes of side
    ``h = sqrt(2 A / max_faces)`` (``A`` the area), each cube's vertices merged at their mean,
    and faces that collapse dropped, so about ``A / h**2`` clusters and twice as many faces
    remain; per-vertex values are averaged over each cluster.
    """
    if len(f) <= max_faces:
        return DisplayMesh(v, f)
    area = float(meshgeo.face_areas(v, f).sum())
    h = np.sqrt(2.0 * area / max_faces) if area > 0 else float(np.ptp(v, axis=0).max()) / 100
    cells = np.floor((v - v.min(axis=0)) / h).astype(np.int64)
    size = cells.max(axis=0) + 1
    key = (cells[:, 0] * size[1] + cells[:, 1]) * size[2] + cells[:, 2]
    _, label = np.unique(key, return_inverse=True)
    label = label.ravel()
    count = np.bincount(label)
    centre = np.stack([np.bincount(label, weights=v[:, k]) for k in range(3)], axis=1)
    centre /= count[:, None]
    g = label[f]
    kept = (g[:, 0] != g[:, 1]) & (g[:, 1] != g[:, 2]) & (g[:, 0] != g[:, 2])
    return DisplayMesh(centre, g[kept], label, count)


def display_mesh(v, f, values=None, max_faces=DISPLAY_FACES):
    """``(v, f, values)`` of :func:`display_copy` of ``(v, f)`` (``values`` None when not
    given)."""
    copy = display_copy(v, f, max_faces)
    return copy.v, copy.f, copy.values(values)


def curved_quarter(v, f, cost, *, mass=None):
    """Vertices of the most curved (highest-cost) quarter of the area, as a boolean mask
    (``mass``: the area of each vertex, default the mesh's barycentric areas)."""
    mass = meshgeo.barycentric_vertex_areas(v, f) if mass is None else mass
    order = np.argsort(-cost)
    curved = np.zeros(len(cost), dtype=bool)
    curved[order[: np.searchsorted(np.cumsum(mass[order]), 0.25 * mass.sum()) + 1]] = True
    return curved


def mesh_numbers(mesh, s, counts, first):
    """The numbers of one mesh's samplings: covering radii per n, where weighted samples go."""
    v, f = mesh.v, mesh.f
    if mesh.is_cloud or mesh.non_manifold:
        mass = user_laplacian(mesh)[1]
        area = float(mass.sum())
    else:
        mass = meshgeo.barycentric_vertex_areas(v, f)
        area = float(meshgeo.face_areas(v, f).sum())
    x = {"vertices": int(len(v)), "faces": int(len(f)), "area": area, "first_point": int(first),
         "cleaning": dict(mesh.cleaning), "kind": mesh.kind,
         "non_manifold_edges_kept": int(mesh.non_manifold),
         "laplacian": LAPLACIANS[mesh.laplacian], "geodesics": GEODESICS[mesh.geodesics],
         "fps_seconds_uniform": float(s["seconds"][0]),
         "fps_seconds_weighted": float(s["seconds"][1]),
         "covering_radius": {}, "covering_over_hexagonal": {}, "weighted_covering_radius": {}}
    for n in counts:
        r = float(s["uniform_radius"][n])
        x["covering_radius"][str(n)] = r
        x["covering_over_hexagonal"][str(n)] = r / hexagonal_covering_radius(area, n)
        x["weighted_covering_radius"][str(n)] = float(s["weighted_radius"][n])
    cost = s["cost"]
    curved = curved_quarter(v, f, cost, mass=mass)
    n_ref = counts[-1]
    x["curved_quarter_share_uniform"] = float(curved[s["uniform"][:n_ref]].mean())
    x["curved_quarter_share_weighted"] = float(curved[s["weighted"][:n_ref]].mean())
    x["share_reference_n"] = int(n_ref)
    x["cost_range"] = [float(cost.min()), float(cost.max())]
    return x


# --------------------------------------------------------------------------- inputs
def faust_present(faust_dir):
    """Indices of the FAUST registrations present in ``faust_dir`` (stat calls only)."""
    return [i for i in range(FAUST_COUNT) if faust_file(faust_dir, i) is not None]


def faust_choice(present):
    """Up to :data:`FAUST_SHOWN` of the present registrations: MESH_INDICES first, then spread."""
    chosen = [i for i in MESH_INDICES if i in present]
    rest = [i for i in present if i not in chosen]
    while len(chosen) < FAUST_SHOWN and rest:
        chosen.append(rest.pop(len(rest) // 2 if chosen else 0))
    return sorted(chosen)


def select_meshes(mesh=None, faust=None, *, quick=False):
    """The meshes to sample, as ``UserMesh``: user files, FAUST files present, or built-ins.

    Missing files are named before any mesh is read.
    """
    paths = [Path(p) for p in (mesh or [])]
    require_inputs(paths, "--mesh")
    faust_paths = []
    if faust is not None:
        present = faust_present(faust)
        if not present:
            raise InputError("--faust: no FAUST registration tr_reg_000 … "
                             f"tr_reg_{FAUST_COUNT - 1:03d} (.off or .ply) found in {faust}")
        faust_paths = [faust_file(faust, i) for i in faust_choice(present)]
    meshes = [read_user_mesh(p, "--mesh", non_manifold=NON_MANIFOLD_SERVED, clouds=True)
              for p in paths]
    for p in faust_paths:
        v, f, _ = load_mesh_file(p, "FAUST mesh")  # registrations are clean: no cleaning
        meshes.append(UserMesh(p.stem, v, f, f"{p} ({len(v)} vertices)", "y",
                               meshgeo.CleanReport().counts()))
    if not meshes:
        collection = shape_collection(None, quick=quick)
        n = len(collection)
        for i in sorted({0, n // 3 + 1, (2 * n) // 3 + 2} & set(range(n))):
            v, f = collection.load(i)
            meshes.append(UserMesh(collection.names[i], v, f,
                                   f"built-in shape family mesh {collection.names[i]} "
                                   f"({len(v)} vertices)", collection.up, {}))
    unique_names(meshes)
    return meshes


def check_parameters(meshes, counts, first, explicit_n):
    """Counts usable on every mesh (an explicit ``--n`` must fit all), and a valid ``--first``."""
    smallest = min(len(m.v) for m in meshes)
    too_big = [n for n in counts if n >= smallest]
    if too_big and explicit_n:
        small = min(meshes, key=lambda m: len(m.v))
        raise InputError(f"--n {too_big[0]} needs meshes with more than {too_big[0]} vertices; "
                         f"{small.name} has {len(small.v)}")
    counts = [n for n in counts if n < smallest]
    if not counts:
        raise InputError(f"--n: every sample count is at least the smallest mesh's {smallest} "
                         "vertices")
    if first is not None:
        for m in meshes:
            if first >= len(m.v):
                raise InputError(f"--first {first} is not a vertex of {m.name} "
                                 f"({len(m.v)} vertices, 0..{len(m.v) - 1})")
    return counts


# --------------------------------------------------------------------------- outputs
def write_indices(part_dir, name, points, suffix="_fps.txt"):
    """``<name>_fps.txt``: the vertex indices of one greedy run, in order, one a line."""
    path = output_file(part_dir, name, suffix)
    write_text(path, "".join(f"{int(i)}\n" for i in points))
    return path


# --------------------------------------------------------------------------- the part
def run(out_dir, *, quick=False, cache_dir=None, progress=True, n_jobs=None, mesh=None, faust=None,
        n=None, first=None):
    """Uniform and curvature-weighted FPS on each mesh; figures, index files and numbers.

    ``n_jobs`` is accepted for the common interface; FPS is sequential (each point depends on
    the previous ones) and runs on one thread.
    """
    part_dir = part_folder(out_dir, PART, create=False)
    meshes = select_meshes(mesh, faust, quick=quick)
    counts = check_parameters(meshes, list(n or (QUICK_SAMPLE_COUNTS if quick else SAMPLE_COUNTS)),
                              first, n is not None)
    check_memory(meshes)
    n_max = counts[-1]
    part_dir.mkdir(parents=True, exist_ok=True)
    numbers = {"sample_counts": counts, "meshes": [m.name for m in meshes],
               "curvature_clip_percentile": CURVATURE_CLIP_PERCENTILE, "timings_s": {}}
    shown, outputs = [], []
    with meshgeo.Progress(len(meshes), progress=progress, desc="fps") as bar:
        for m in meshes:
            start = top_vertex(m.v, m.up) if first is None else int(first)
            clock = time.perf_counter()
            s = cached_samplings(m, n_max, start, cache_dir,
                                 progress=progress and len(m.v) > 100_000)
            numbers["timings_s"][m.name] = round(time.perf_counter() - clock, 3)
            numbers[m.name] = mesh_numbers(m, s, counts, start)
            outputs.append(write_indices(part_dir, m.name, s["uniform"][:n_max]))
            outputs.append(write_indices(part_dir, m.name, s["weighted"][:n_max],
                                         "_fps_weighted.txt"))
            shown.append((m, s))
            bar.advance()
    numbers["outputs"] = [p.name for p in outputs]
    numbers["words"] = words(numbers)
    clock = time.perf_counter()
    source = "; ".join(m.source for m in meshes)
    key = _mesh_cache.figures_key(PART, numbers, source, __name__, texts.__name__)
    figures = _mesh_cache.cached_figures(cache_dir, part_dir, key,
                                         lambda: _figures(part_dir, shown, counts))
    numbers["timings_s"]["figures"] = round(time.perf_counter() - clock, 3)
    return part_result(PART, TITLE, figures, numbers, answers(numbers), source,
                       item=ITEM, rows=rows(numbers))


# --------------------------------------------------------------------------- answers
def words(x):
    """The run-dependent words of the answers, computed from the numbers."""
    names, counts = x["meshes"], x["sample_counts"]
    per_mesh, ratios, decreasing = [], [], True
    for name in names:
        y = x[name]
        radii = [y["covering_radius"][str(n)] for n in counts]
        decreasing &= all(a > b for a, b in zip(radii, radii[1:]))
        ratios += [y["covering_over_hexagonal"][str(n)] for n in counts]
        per_mesh.append(f"{name}: covering radius " + ", ".join(
            f"n={n}: {r:.3g}" for n, r in zip(counts, radii)))
    y = x[names[0]]
    more = y["curved_quarter_share_weighted"] > y["curved_quarter_share_uniform"]
    direction, consequence = texts.MORE_CURVED if more else texts.NOT_MORE_CURVED
    return {"per_mesh": "; ".join(per_mesh),
            "trend": "falls at every step" if decreasing else "does not fall at every step",
            "ratio_min": float(min(ratios)), "ratio_max": float(max(ratios)),
            "direction": direction, "consequence": consequence}


def answers(x):
    """The answers of item 1.5, filled from the numbers."""
    first = x["meshes"][0]
    return [
        answer(ITEM, texts.Q_COVERING, texts.A_COVERING, x, per_mesh=["words", "per_mesh"],
               trend=["words", "trend"], ratio_min=["words", "ratio_min"],
               ratio_max=["words", "ratio_max"]),
        answer(ITEM, texts.Q_WEIGHTED, texts.A_WEIGHTED, x, clip=["curvature_clip_percentile"],
               cost_lo=[first, "cost_range", 0], cost_hi=[first, "cost_range", 1],
               mesh=["meshes", 0], share_w=[first, "curved_quarter_share_weighted"],
               share_u=[first, "curved_quarter_share_uniform"], n_ref=[first, "share_reference_n"],
               direction=["words", "direction"], consequence=["words", "consequence"]),
    ]


def rows(x):
    """Table rows: the covering radius of each n on each mesh."""
    out = []
    for name in x["meshes"]:
        for n in x["sample_counts"]:
            out.append(row(ITEM, f"{name}: covering radius, n = {n}",
                           [name, "covering_radius", str(n)], unit="mesh units", digits=3))
        out.append(row(ITEM, f"{name}: weighted samples on the most curved quarter",
                       [name, "curved_quarter_share_weighted"], digits=2))
    return out


# --------------------------------------------------------------------------- figures
def _figures(part_dir, shown, counts):
    # per mesh once, for both figures: the vertex normals (which samples face the camera) and the
    # display mesh with the slowness averaged on it (1 s and 0.8 s each at 655k vertices)
    drawn = []
    for m, s in shown:
        if m.is_cloud:  # drawn as points: no normals to hide the far side by
            drawn.append((m, s, None, m.v, m.f, s["cost"]))
            continue
        v, f, cost = display_mesh(m.v, m.f, s["cost"])
        drawn.append((m, s, meshgeo.vertex_normals(m.v, m.f), v, f, cost))
    with print_style():
        return [_uniform_figure(part_dir, drawn, counts), _weighted_figure(part_dir, drawn, counts)]


def _point_size(n):
    """Marker area (pt²) of one sample among ``n`` in a panel about 1.2 in wide."""
    return max(2.5, 40.0 / np.sqrt(n))


def _uniform_figure(part_dir, shown, counts):
    """One row per mesh, one column per n, full width."""
    fig, axes = mesh_figure(len(shown), len(counts), aspect=1.35,
                            margins=Margins(left=0.22, top=0.2, row_gap=0.05))
    column_titles(axes[0], [f"n = {n}" for n in counts])
    for r, (m, s, normals, v, f, _) in enumerate(shown):
        for c, n in enumerate(counts):
            picked = s["uniform"][:n]
            _background(axes[r, c], m, v, f)
            plot_points(axes[r, c], m.v[picked], up=m.up, size=_point_size(n),
                        normals=None if normals is None else normals[picked])
        row_label(fig, axes[r], _row_name(m))
    firsts = ", ".join(str(int(drawn[1]["uniform"][0])) for drawn in shown)
    return (save_figure(fig, part_dir / "fps_uniform.png", bbox_inches=None).name,
            texts.CAPTION_UNIFORM.format(first=firsts))


def _weighted_figure(part_dir, shown, counts):
    """One row per mesh: uniform and weighted samples for two n, then the slowness (right, by
    its colour bar), full width."""
    n_show = [c for c in counts if c >= 50][:2] or list(counts[-1:])
    n_cols = 2 * len(n_show) + 1
    fig, axes = mesh_figure(len(shown), n_cols, aspect=1.5,
                            margins=Margins(left=0.22, right=0.72, top=0.34, row_gap=0.05))
    column_titles(axes[0], [f"{kind}\nn = {n}" for n in n_show for kind in ("uniform", "weighted")]
                  + ["slowness"])
    for r, (m, s, normals, v, f, shown_cost) in enumerate(shown):
        cost = s["cost"]
        for j, n in enumerate(n_show):
            for k, kind in enumerate(("uniform", "weighted")):
                ax = axes[r, 2 * j + k]
                _background(ax, m, v, f)
                picked = s[kind][:n]
                plot_points(ax, m.v[picked], up=m.up, size=_point_size(n),
                            color="#d62728" if kind == "uniform" else "#1f77b4",
                            normals=None if normals is None else normals[picked])
        # a light-to-dark sequential map starting at 1 (no curvature): the shading of the mesh
        # darkens every colour, so a map whose low end is black left the panel almost black
        top = max(float(np.percentile(cost, SLOWNESS_COLOUR_PERCENTILE)), 1.0 + 1e-9)
        mappable = _field(axes[r, -1], m, v, f, shown_cost, cmap="YlOrRd",
                          norm=value_norm(cost, vmin=1.0, vmax=top))
        colorbar(fig, mappable, axes[r, -1], label="1 + |H| / mean|H|", shrink=0.7)
        row_label(fig, axes[r], _row_name(m))
    return (save_figure(fig, part_dir / "fps_weighted.png", bbox_inches=None).name,
            texts.CAPTION_WEIGHTED.format(clip=CURVATURE_CLIP_PERCENTILE,
                                          colour=SLOWNESS_COLOUR_PERCENTILE))


def _row_name(m):
    """A row's label: the mesh's name, and for a cloud or a non-manifold mesh what served it."""
    if m.is_cloud:
        return f"{m.name} (point cloud)"
    return f"{m.name} (non-manifold)" if m.non_manifold else m.name


def _background(ax, m, v, f):
    """The surface under the samples: the mesh, or a point cloud's points in light grey."""
    if m.is_cloud:
        plot_cloud(ax, v, up=m.up, color="#c8c8c8")
    else:
        plot_mesh(ax, v, f, up=m.up)


def _field(ax, m, v, f, values, **style):
    """A per-vertex field on the mesh, or on a point cloud's points."""
    if m.is_cloud:
        return plot_cloud(ax, v, values, up=m.up, **style)
    return plot_mesh(ax, v, f, values, up=m.up, **style)
