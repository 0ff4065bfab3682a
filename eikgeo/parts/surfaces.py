"""Optional section — any surface: a point cloud and a non-manifold mesh (issue #25).

Not an item of the assignment: the report files it after the Validation. One pose (FAUST
``tr_reg_000`` with ``--faust``; the built-in shape family's first body otherwise, at low
the same with ``--quick``, which computes less) is taken twice:

- **as a point cloud** (its vertices, no faces): :func:`spectral.point_cloud_spectrum` (the
  robust Laplacian of the local tangent triangulations) against robust-laplacian's
  ``point_cloud_laplacian`` solved by ``eigsh``, and against the mesh's cotangent spectrum;
  :class:`fmm.PointCloudMarcher` from a few sources against tvb-gdist's exact distances on the
  mesh, with potpourri3d's ``PointCloudHeatSolver`` on the same points beside it; the fan edges
  that bridge two parts of the surface (points far apart on the mesh) are counted;
- **as a non-manifold mesh** (:func:`with_fins`: a thin triangle stands on some edges, which then
  have three faces): the cotangent Laplacian's positive off-diagonal entries against
  :func:`spectral.robust_laplacian`'s (none), its matrices against robust-laplacian's
  ``mesh_laplacian``, its spectrum against the clean mesh's, and :class:`fmm.MeshMarcher`'s
  distances on it against tvb-gdist on the clean mesh (tvb-gdist does not take non-manifold
  meshes).

robust-laplacian and potpourri3d are test extras, reached through `validation.robust_oracle`
(each imported only inside the adapter that calls it); tvb-gdist is a dependency. When one cannot
be imported, the answers say which comparison was not run. Nothing here is cached: every number
is measured in this run (a few seconds).

Steps: :func:`surface` (the pose), :func:`measure_cloud`, :func:`measure_fins` (pure),
:func:`surface_answers` (prose from the numbers), :func:`draw_figure`; :func:`run` saves the
arrays the claims are checked on (``surfaces/surfaces.npz``).
"""

import importlib.util
import warnings
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import scipy.sparse as sp
import scipy.sparse.csgraph as csgraph
import scipy.sparse.linalg as sla
from matplotlib import cm, colors

import fmm
import meshgeo
import spectral
from eikgeo.parts.shared.datasets import faust_file, load_mesh_file
from eikgeo.parts.shared.mesh_plotting import (
    Margins,
    colorbar,
    equal_aspect,
    fit_to_panel,
    mesh_figure,
    panel_title,
    plot_mesh,
    to_plot,
    value_norm,
)
from eikgeo.parts.shared.shape_family import shape_family
from eikgeo.parts.shared.timing import best_time
from eikgeo.parts.texts import surfaces as text
from eikgeo.report.answers import answer, row
from eikgeo.runtime.io import InputError, part_result, save_figure
from eikgeo.runtime.options import FAUST
from eikgeo.runtime.print_size import print_style
from meshgeo import Progress
from validation import robust_oracle
from validation.gdist_oracle import gdist_distance
from validation.robust_oracle import (
    reference_cloud_heat_solver,
    reference_cloud_laplacian,
    reference_mesh_laplacian,
)

PART = "surfaces"
TITLE = "Any surface: a point cloud and a non-manifold mesh"
OPTIONS = (FAUST,)
#: the references: import name -> package name
REFERENCES = {"robust_laplacian": "robust-laplacian", "potpourri3d": "potpourri3d",
              "gdist": "tvb-gdist"}
#: where each reference comes from (for the answer that names a missing one)
EXTRAS = {"robust-laplacian": "test", "potpourri3d": "test", "tvb-gdist": "oracles"}
#: quick / full: eigenpairs, geodesic sources, fins, repeats of the timed Laplacian builds
SIZES = {True: {"k": 10, "sources": 1, "fins": 20, "repeats": 1},
         False: {"k": 20, "sources": 3, "fins": 60, "repeats": 2}}
#: a fin's apex stands this many edge lengths off its edge's midpoint, along the surface normal:
#: the angle opposite the edge is 2 atan(1 / (2 · 0.05)) ≈ 169°, its cotangent ≈ −5
FIN_HEIGHT = 0.05
#: neighbourhood of the cloud's Laplacian (robust-laplacian's default)
CLOUD_NEIGHBORS = 30
#: a fan edge bridges two parts of the surface when the mesh path between its ends (along the
#: mesh's edges) is longer than this many times the edge
BRIDGE_RATIO = 3.0
#: shift of the reference eigensolver (eigsh, shift-invert)
EIGSH_SIGMA = -1e-3
#: off-diagonal entries within this share of the largest are rounding (cocircular quads of a
#: regular triangulation have cotangent weights of ±1e-16: 1252 of the built-in body's 2000)
ROUNDING_RTOL = 1e-12
#: eigenfunctions drawn (φ₁ … φ₄)
N_SHOWN = 4
FILE = "surfaces.npz"


def available():
    """{import name: importable?} for the reference packages (tvb-gdist is a dependency, but a
    broken install is said, not hidden)."""
    return {**robust_oracle.available(), "gdist": importlib.util.find_spec("gdist") is not None}


# --------------------------------------------------------------------------- the inputs
def surface(faust=None, *, quick=False):
    """``(name, v, f, description)``: FAUST ``tr_reg_000`` (with ``faust``, not ``quick``), else
    the built-in shape family's first body (2458 vertices)."""
    if faust is not None and not quick:
        path = faust_file(faust, 0)
        if path is None:
            raise InputError(f"FAUST mesh not found: tr_reg_000 (.off or .ply) missing in {faust};"
                             " the surfaces part needs it")
        v, f, _ = load_mesh_file(path, "FAUST mesh tr_reg_000")
        return path.stem, v, f, f"FAUST {path.name}"
    # normal resolution for --quick too: at low resolution (568 vertices) a limb is a few points
    # around, thinner than a neighbourhood of 30 points, and exact ties in the neighbour search
    # of the template's regular rings make robust-laplacian's cloud differ by 1e-2
    family = shape_family(1, 1, resolution="normal")
    return ("the shape-family body", family.vertices[0], np.asarray(family.faces),
            "the built-in shape family's first body")


def missing_inputs(faust=None, **_options):
    """The input the part would need and cannot find (`eikgeo.report.build`)."""
    if faust is not None and faust_file(faust, 0) is None:
        return [f"FAUST mesh not found: tr_reg_000 (.off or .ply) missing in {faust}"]
    return []


def with_fins(v, f, n_fins, *, height=FIN_HEIGHT, seed=0):
    """The mesh with a fin on ``n_fins`` of its edges: ``(v_fins, f_fins, fin_edges)``.

    A fin is the triangle ``(a, b, apex)`` on edge ``ab``, its new apex ``height`` edge lengths
    off the edge's midpoint along the mean of the two vertex normals: the edge then has three
    faces (non-manifold), and the angle at the apex is nearly flat (≈ 169° at 0.05), so the
    cotangent weight of the edge turns negative. The original vertices keep their numbers; the
    apexes are appended.
    """
    v = np.asarray(v, dtype=np.float64)
    f = np.asarray(f, dtype=np.int64)
    rng = np.random.default_rng(seed)
    edges = meshgeo.edges(f)
    pick = edges[np.sort(rng.choice(len(edges), size=min(n_fins, len(edges)), replace=False))]
    normals = meshgeo.vertex_normals(v, f)
    a, b = pick[:, 0], pick[:, 1]
    up = normals[a] + normals[b]
    up /= np.linalg.norm(up, axis=1)[:, None]
    length = np.linalg.norm(v[b] - v[a], axis=1)
    apex = 0.5 * (v[a] + v[b]) + height * length[:, None] * up
    apex_index = len(v) + np.arange(len(pick))
    return (np.vstack([v, apex]), np.vstack([f, np.column_stack([a, b, apex_index])]), pick)


# --------------------------------------------------------------------------- measures
def relative_errors(ours, reference):
    """``|ours − reference| / reference`` where the reference is positive (sources excluded),
    and NaN elsewhere."""
    ours, reference = np.asarray(ours, float), np.asarray(reference, float)
    out = np.full(len(reference), np.nan)
    ok = np.isfinite(reference) & (reference > 0)
    out[ok] = np.abs(ours[ok] - reference[ok]) / reference[ok]
    return out


def positive_off_diagonals(L, rtol=ROUNDING_RTOL):
    """``(count, largest)`` of the off-diagonal entries of sparse ``L``: how many are positive
    beyond rounding (above ``rtol`` times the largest magnitude; a failed maximum principle) and
    the largest."""
    coo = sp.coo_matrix(L)
    off = coo.data[coo.row != coo.col]
    if not off.size:
        return 0, 0.0
    return int((off > rtol * np.abs(off).max()).sum()), float(off.max())


def eigenvalue_differences(ours, reference):
    """``|ours − reference| / reference`` for λ₁ … λₖ₋₁ (λ₀ = 0 left out)."""
    ours, reference = np.sort(np.asarray(ours)), np.sort(np.asarray(reference))
    return np.abs(ours[1:] - reference[1:]) / np.abs(reference[1:])


def eigsh_spectrum(L, M, k):
    """The first ``k`` eigenvalues of ``L φ = λ M φ`` by scipy's ``eigsh`` (shift-invert)."""
    return np.sort(sla.eigsh(sp.csc_matrix(L), k, sp.csc_matrix(M), sigma=EIGSH_SIGMA)[0])


def bridge_count(v, f, fan_faces, ratio=BRIDGE_RATIO):
    """``(bridges, fan edges)``: how many distinct edges of the triangles ``fan_faces`` join
    points whose shortest path along the mesh's edges is more than ``ratio`` times the edge.

    Dijkstra on the mesh's edge graph from each edge's first end, stopped at ``ratio`` times the
    longest edge there (rows grouped by that limit, 512 at a time: a path beyond it is a bridge,
    one within it is measured exactly).
    """
    fan = meshgeo.edges(np.asarray(fan_faces))
    length = np.linalg.norm(v[fan[:, 1]] - v[fan[:, 0]], axis=1)
    mesh_edges = meshgeo.edges(f)
    weights = np.linalg.norm(v[mesh_edges[:, 1]] - v[mesh_edges[:, 0]], axis=1)
    n = len(v)
    graph = sp.csr_matrix((weights, (mesh_edges[:, 0], mesh_edges[:, 1])), shape=(n, n))
    reach = np.zeros(n)
    np.maximum.at(reach, fan[:, 0], ratio * length)
    rows = np.flatnonzero(reach > 0)
    rows = rows[np.argsort(reach[rows], kind="stable")]
    position = np.full(n, -1)
    bridges = 0
    for start in range(0, len(rows), 512):
        chunk = rows[start:start + 512]
        position[chunk] = np.arange(len(chunk))
        d = csgraph.dijkstra(graph, directed=False, indices=chunk, limit=float(reach[chunk].max()))
        here = position[fan[:, 0]] >= 0
        along = d[position[fan[here, 0]], fan[here, 1]]
        bridges += int((along > ratio * length[here]).sum())
        position[chunk] = -1
    return bridges, int(len(fan))


def _warm_cloud():
    """200 points on the unit sphere (a Fibonacci spiral): a first call outside the clock."""
    i = np.arange(200) + 0.5
    z, phi = 1.0 - 2.0 * i / 200, np.pi * (1.0 + 5.0 ** 0.5) * i
    r = np.sqrt(1.0 - z * z)
    return np.column_stack([r * np.cos(phi), r * np.sin(phi), z])


def with_percent(numbers, keys):
    """``numbers`` with ``<key>_pct`` = 100 × ``numbers[key]`` beside each of ``keys`` present
    (the tables print errors in percent, as the answers do)."""
    for key in keys:
        if key in numbers:
            numbers[f"{key}_pct"] = 100 * numbers[key]
    return numbers


def measure_cloud(name, v, f, sizes, have):
    """The cloud's spectrum and geodesics against the references: ``(numbers, arrays)``."""
    k, repeats = sizes["k"], sizes["repeats"]
    numbers = {"mesh": name, "points": int(len(v)), "faces": int(len(f)), "k": int(k),
               "neighbors": CLOUD_NEIGHBORS}
    arrays = {"points": v, "faces": f}
    # the spectrum of the cloud (the kernels loaded from numba's cache outside the clock)
    spectral.point_cloud_laplacian(_warm_cloud(), n_neighbors=8)
    (L, M), numbers["laplacian_s"] = best_time(
        lambda: spectral.point_cloud_laplacian(v, n_neighbors=CLOUD_NEIGHBORS), repeats)
    evals, evecs = spectral.point_cloud_spectrum(v, k, n_neighbors=CLOUD_NEIGHBORS)
    cotan, _ = spectral.laplacian_spectrum(v, f, k)
    arrays.update(cloud_evals=evals, cloud_evecs=evecs[:, :N_SHOWN + 1], mesh_evals=cotan)
    numbers["cloud_area"] = float(M.sum())
    numbers["mesh_area"] = float(meshgeo.face_areas(v, f).sum())
    vs_mesh = eigenvalue_differences(evals, cotan)
    worst = int(np.argmax(vs_mesh))
    numbers.update(vs_mesh_median=float(np.median(vs_mesh)), vs_mesh_max=float(vs_mesh[worst]),
                   vs_mesh_max_index=worst + 1,
                   vs_mesh_max_sign="above" if evals[worst + 1] > cotan[worst + 1] else "below",
                   cloud_lambda1=float(evals[1]), mesh_lambda1=float(cotan[1]))
    if have["robust_laplacian"]:
        reference_cloud_laplacian(_warm_cloud(), n_neighbors=8)
        (L_ref, M_ref), numbers["rl_laplacian_s"] = best_time(
            lambda: reference_cloud_laplacian(v, n_neighbors=CLOUD_NEIGHBORS), repeats)
        reference = eigsh_spectrum(L_ref, M_ref, k)
        arrays["rl_cloud_evals"] = reference
        numbers["vs_rl_max"] = float(eigenvalue_differences(evals, reference).max())
        numbers["laplacian_time_ratio"] = numbers["laplacian_s"] / numbers["rl_laplacian_s"]
    # bridges: fan edges across a gap, in the Laplacian's fans and in the marcher's
    marcher = fmm.PointCloudMarcher(v)
    numbers["bridges_laplacian"], numbers["fan_edges_laplacian"] = bridge_count(
        v, f, meshgeo.point_cloud_faces(v, CLOUD_NEIGHBORS))
    numbers["bridges_marcher"], numbers["fan_edges_marcher"] = bridge_count(v, f, marcher.faces)
    numbers["marcher_neighbors"] = int(marcher.n_neighbors)
    numbers["bridge_ratio"] = BRIDGE_RATIO
    # geodesics from a few sources
    rng = np.random.default_rng(0)
    sources = np.sort(rng.choice(len(v), size=sizes["sources"], replace=False))
    numbers["sources"] = [int(s) for s in sources]
    mesh_marcher = fmm.MeshMarcher(v, f)
    heat = None
    if have["potpourri3d"]:
        heat = reference_cloud_heat_solver(v)
        heat.compute_distance(int(sources[0]))  # warm outside the clock
    marcher.distance(int(sources[0]))
    mesh_marcher.distance(int(sources[0]))
    if have["gdist"]:
        numbers["reference"] = "tvb-gdist"
    else:
        numbers["reference"] = "fmm.MeshMarcher"
    cloud_d, heat_d, reference_d, times = [], [], [], {"cloud": [], "heat": [], "reference": []}
    errors = {"cloud": [], "heat": [], "mesh": []}
    for s in sources:
        d, t = best_time(lambda: marcher.distance(int(s)), 1)
        times["cloud"].append(t)
        mesh_d = mesh_marcher.distance(int(s))
        if have["gdist"]:
            ref, t_ref = best_time(lambda: gdist_distance(v, f, [int(s)]), 1)
            times["reference"].append(t_ref)
        else:
            ref = mesh_d
        cloud_d.append(d)
        reference_d.append(ref)
        errors["cloud"].append(np.nanmean(relative_errors(d, ref)))
        errors["mesh"].append(np.nanmean(relative_errors(mesh_d, ref)))
        if heat is not None:
            h, t_h = best_time(lambda: heat.compute_distance(int(s)), 1)
            times["heat"].append(t_h)
            heat_d.append(h)
            errors["heat"].append(np.nanmean(relative_errors(h, ref)))
    arrays.update(sources=sources, cloud_distance=np.array(cloud_d),
                  reference_distance=np.array(reference_d))
    numbers["cloud_error_per_source"] = [float(e) for e in errors["cloud"]]
    numbers["cloud_error"] = float(np.mean(errors["cloud"]))
    numbers["cloud_unreached"] = int(sum(int((~np.isfinite(d)).sum()) for d in cloud_d))
    numbers["cloud_ms"] = 1e3 * float(np.median(times["cloud"]))
    if have["gdist"]:
        numbers["mesh_error"] = float(np.mean(errors["mesh"]))
        numbers["gdist_ms"] = 1e3 * float(np.median(times["reference"]))
    if heat is not None:
        arrays["heat_distance"] = np.array(heat_d)
        numbers["heat_error_per_source"] = [float(e) for e in errors["heat"]]
        numbers["heat_error"] = float(np.mean(errors["heat"]))
        numbers["heat_ms"] = 1e3 * float(np.median(times["heat"]))
        numbers["error_ratio"] = numbers["cloud_error"] / numbers["heat_error"]
    return with_percent(numbers, ("cloud_error", "mesh_error", "heat_error", "vs_mesh_median",
                                  "vs_mesh_max")), arrays


def measure_fins(v, f, sizes, have, sources, reference):
    """The mesh with fins against the clean mesh and robust-laplacian: ``(numbers, arrays)``;
    geodesics from ``sources``, whose exact distances on the clean mesh are ``reference`` (None
    without tvb-gdist)."""
    k = sizes["k"]
    vf, ff, pick = with_fins(v, f, sizes["fins"])
    numbers = {"fins": int(len(pick)), "fin_height": FIN_HEIGHT,
               "non_manifold_edges": int(len(meshgeo.non_manifold_edges(ff))),
               "fin_vertices": int(len(vf)), "fin_faces": int(len(ff)),
               "fin_area_pct": 100.0 * float(meshgeo.face_areas(vf, ff[len(f):]).sum()
                                             / meshgeo.face_areas(v, f).sum())}
    arrays = {"fin_vertices": vf, "fin_faces": ff}
    numbers["cotan_positive_clean"], numbers["cotan_largest_clean"] = positive_off_diagonals(
        spectral.laplacian(v, f, "half_cotangent"))
    numbers["cotan_positive_fins"], numbers["cotan_largest_fins"] = positive_off_diagonals(
        spectral.laplacian(vf, ff, "half_cotangent"))
    L, M = spectral.robust_laplacian(vf, ff)
    numbers["robust_positive_fins"], largest = positive_off_diagonals(L)
    numbers["robust_largest_fins"] = largest + 0.0  # a stored zero: 0, not -0
    fin_evals, _ = spectral.laplacian_spectrum(vf, ff, k, "robust")
    clean_robust, _ = spectral.laplacian_spectrum(v, f, k, "robust")
    clean_cotan, _ = spectral.laplacian_spectrum(v, f, k)
    arrays.update(fin_evals=fin_evals, clean_robust_evals=clean_robust)
    numbers["fins_vs_clean_robust_max"] = float(
        eigenvalue_differences(fin_evals, clean_robust).max())
    numbers["fins_vs_clean_cotan_max"] = float(
        eigenvalue_differences(fin_evals, clean_cotan).max())
    if have["robust_laplacian"]:
        L_ref, M_ref = reference_mesh_laplacian(vf, ff)
        numbers["rl_L_diff"] = float(abs(L - L_ref).max() / abs(L_ref).max())
        numbers["rl_M_diff"] = float(abs(M - M_ref).max() / abs(M_ref).max())
        numbers["rl_eigen_max"] = float(
            eigenvalue_differences(fin_evals, eigsh_spectrum(L_ref, M_ref, k)).max())
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", meshgeo.MeshWarning)
        fin_marcher = fmm.MeshMarcher(vf, ff)
    clean_marcher = fmm.MeshMarcher(v, f)
    fin_d = [fin_marcher.distance(int(s))[:len(v)] for s in sources]
    clean_d = [clean_marcher.distance(int(s)) for s in sources]
    arrays["fin_distance"] = np.array(fin_d)
    numbers["fins_vs_clean_march_max"] = float(max(np.nanmax(relative_errors(a, b))
                                                   for a, b in zip(fin_d, clean_d)))
    if reference is not None:
        numbers["fins_march_error"] = float(np.mean([np.nanmean(relative_errors(a, r))
                                                     for a, r in zip(fin_d, reference)]))
        numbers["clean_march_error"] = float(np.mean([np.nanmean(relative_errors(a, r))
                                                      for a, r in zip(clean_d, reference)]))
    return with_percent(numbers, ("fins_march_error",)), arrays


# --------------------------------------------------------------------------- rows and answers
G_CLOUD, G_GEO, G_FINS = ("The pose as a point cloud: spectrum", "The pose as a point cloud: "
                          "geodesics", "The pose with fins (a non-manifold mesh)")


def surface_rows(x):
    """The section's table rows (only those whose numbers were measured)."""
    c, n = ["cloud"], ["fins"]
    specs = [
        (G_CLOUD, "points (the mesh's vertices, no faces)", c + ["points"], "", 5),
        (G_CLOUD, "λ₁ … λₖ₋₁ against robust-laplacian (eigsh): largest relative difference",
         c + ["vs_rl_max"], "", 2),
        (G_CLOUD, "against the mesh's cotangent spectrum: median relative difference",
         c + ["vs_mesh_median_pct"], "%", 2),
        (G_CLOUD, "against the mesh's cotangent spectrum: largest relative difference",
         c + ["vs_mesh_max_pct"], "%", 3),
        (G_CLOUD, "Laplacian of the cloud, ours", c + ["laplacian_s"], "s", 2),
        (G_CLOUD, "Laplacian of the cloud, robust-laplacian", c + ["rl_laplacian_s"], "s", 2),
        (G_CLOUD, "fan edges bridging a gap (Laplacian's fans, 30 neighbours)",
         c + ["bridges_laplacian"], "", 4),
        (G_GEO, "mean relative error, PointCloudMarcher on the cloud", c + ["cloud_error_pct"],
         "%", 3),
        (G_GEO, "mean relative error, potpourri3d heat method on the cloud", c + ["heat_error_pct"],
         "%", 3),
        (G_GEO, "mean relative error, MeshMarcher on the mesh", c + ["mesh_error_pct"], "%", 2),
        (G_GEO, "time per source, PointCloudMarcher", c + ["cloud_ms"], "ms", 2),
        (G_GEO, "time per source, potpourri3d heat method", c + ["heat_ms"], "ms", 2),
        (G_GEO, "time per source, tvb-gdist (exact, on the mesh)", c + ["gdist_ms"], "ms", 2),
        (G_GEO, "fan edges bridging a gap (marcher's fans, cut)", c + ["bridges_marcher"], "",
         4),
        (G_FINS, "Non-manifold edges", n + ["non_manifold_edges"], "", 4),
        (G_FINS, "positive off-diagonals, cotangent Laplacian, clean mesh",
         n + ["cotan_positive_clean"], "", 5),
        (G_FINS, "positive off-diagonals, cotangent Laplacian, with fins",
         n + ["cotan_positive_fins"], "", 5),
        (G_FINS, "positive off-diagonals, robust Laplacian, with fins",
         n + ["robust_positive_fins"], "", 5),
        (G_FINS, "L against robust-laplacian: max |ΔL| / max |L|", n + ["rl_L_diff"], "", 2),
        (G_FINS, "λ₁ … λₖ₋₁ against robust-laplacian: largest relative difference",
         n + ["rl_eigen_max"], "", 2),
        (G_FINS, "λ₁ … λₖ₋₁ against the clean mesh's robust spectrum: largest",
         n + ["fins_vs_clean_robust_max"], "", 2),
        (G_FINS, "mean relative error of MeshMarcher with fins, against tvb-gdist (clean)",
         n + ["fins_march_error_pct"], "%", 2),
    ]
    out = []
    for group, label, path, unit, digits in specs:
        if path[-1] in x[path[0]]:
            out.append(row(group, label, path, unit=unit, digits=digits))
    return out


def _not_run(x, packages, what):
    """The sentence saying that the comparisons with ``packages`` (missing) were not run."""
    names = " and ".join(packages)
    extras = sorted({EXTRAS[p] for p in packages})
    return text.NOT_RUN.format(names=names, verb="is" if len(packages) == 1 else "are",
                               extra=" / ".join(f"[{e}]" for e in extras), what=what)


def surface_answers(x, have):
    """The section's answers, filled from the numbers ``x`` (words chosen here go into ``x``)."""
    c, n = ["cloud"], ["fins"]
    missing = [REFERENCES[name] for name, ok in have.items() if not ok]
    x["missing"] = ", ".join(missing)
    out = []
    x["cloud"]["km1"] = x["cloud"]["k"] - 1
    x["cloud"]["bridge_note"] = text.BRIDGES if x["cloud"]["bridges_laplacian"] else ""
    # the spectrum of the cloud
    template = text.A_SPECTRUM
    fields = dict(name=c + ["mesh"], n=c + ["points"], k=c + ["k"], nb=c + ["neighbors"],
                  med=c + ["vs_mesh_median"], max=c + ["vs_mesh_max"],
                  i=c + ["vs_mesh_max_index"], sign=c + ["vs_mesh_max_sign"],
                  area=c + ["cloud_area"], mesh_area=c + ["mesh_area"],
                  b=c + ["bridges_laplacian"], e=c + ["fan_edges_laplacian"],
                  ratio=c + ["bridge_ratio"], km1=c + ["km1"], note=c + ["bridge_note"])
    if have["robust_laplacian"]:
        template = text.A_SPECTRUM_RL + template
        fields.update(rl=c + ["vs_rl_max"], t=c + ["laplacian_s"], tr=c + ["rl_laplacian_s"])
    else:
        x["rl_not_run"] = _not_run(x, ["robust-laplacian"], text.WHAT_RL_CLOUD)
        template = "{rl_not_run} " + template
        fields["rl_not_run"] = ["rl_not_run"]
    out.append(answer("", text.Q_SPECTRUM, template, x, **fields))
    # the geodesics of the cloud
    fields = dict(ns=c + ["n_sources"], e=c + ["cloud_error"], t=c + ["cloud_ms"],
                  nb=c + ["marcher_neighbors"], b=c + ["bridges_marcher"],
                  fe=c + ["fan_edges_marcher"], ref=c + ["reference"],
                  mnote=c + ["marcher_bridge_note"])
    x["cloud"]["marcher_bridge_note"] = (text.MARCHER_BRIDGES if x["cloud"]["bridges_marcher"]
                                         else "")
    if have["gdist"]:
        template = text.A_GEODESIC
        fields.update(m=c + ["mesh_error"], tg=c + ["gdist_ms"])
    else:
        template = text.A_GEODESIC_NO_GDIST
        x["gdist_not_run"] = _not_run(x, ["tvb-gdist"], text.WHAT_GDIST)
        fields["gdist_not_run"] = ["gdist_not_run"]
    if have["potpourri3d"]:
        x["cloud"]["error_word"] = (text.LOWER if x["cloud"]["cloud_error"]
                                    < x["cloud"]["heat_error"] else text.NOT_LOWER)
        template += text.A_GEODESIC_HEAT
        fields.update(h=c + ["heat_error"], th=c + ["heat_ms"], r=c + ["error_ratio"],
                      word=c + ["error_word"])
    else:
        x["heat_not_run"] = _not_run(x, ["potpourri3d"], text.WHAT_HEAT)
        template += " {heat_not_run}"
        fields["heat_not_run"] = ["heat_not_run"]
    sources = x["cloud"]["sources"]
    x["sources_text"] = (f"1 source (point {sources[0]})" if len(sources) == 1 else
                         f"{len(sources)} sources (points {', '.join(str(s) for s in sources)})")
    fields["src"] = ["sources_text"]
    del fields["ns"]
    out.append(answer("", text.Q_GEODESIC, template, x, **fields))
    # the mesh with fins
    fields = dict(fins=n + ["fins"], h=n + ["fin_height"], nm=n + ["non_manifold_edges"],
                  pc=n + ["cotan_positive_clean"], pf=n + ["cotan_positive_fins"],
                  cl=n + ["cotan_largest_fins"], pr=n + ["robust_positive_fins"],
                  rl_max=n + ["robust_largest_fins"], d=n + ["fins_vs_clean_robust_max"],
                  dc=n + ["fins_vs_clean_cotan_max"], area=n + ["fin_area_pct"],
                  k=c + ["k"], dm=n + ["fins_vs_clean_march_max"])
    template = text.A_FINS
    if have["robust_laplacian"]:
        template += text.A_FINS_RL
        fields.update(dl=n + ["rl_L_diff"], dmm=n + ["rl_M_diff"], de=n + ["rl_eigen_max"])
    else:
        x["fins_rl_not_run"] = _not_run(x, ["robust-laplacian"], text.WHAT_RL_MESH)
        template += " {fins_rl_not_run}"
        fields["fins_rl_not_run"] = ["fins_rl_not_run"]
    if have["gdist"]:
        template += text.A_FINS_GDIST
        fields.update(ef=n + ["fins_march_error"], ec=n + ["clean_march_error"])
    out.append(answer("", text.Q_FINS, template, x, **fields))
    return out


# --------------------------------------------------------------------------- the figure
def draw_figure(part_dir, x, arrays):
    """The cloud's first eigenfunctions (top) and the geodesic distance on the cloud beside the
    mesh's, with the errors (bottom), drawn at the full text width."""
    with print_style():
        return _draw_figure(Path(part_dir), x, arrays)


def _scatter(ax, points, values, norm, cmap, size):
    """The points coloured by ``values``, seen from the front (y up), filling the panel."""
    p = to_plot(points, "y")
    finite = np.isfinite(values)
    ax.scatter(p[finite, 0], p[finite, 1], p[finite, 2], c=values[finite], cmap=cmap, norm=norm,
               s=size, linewidths=0, depthshade=False, clip_on=False)
    equal_aspect(ax, p)
    ax.view_init(elev=8.0, azim=-90.0)
    fit_to_panel(ax, p)
    ax.set_axis_off()
    ax.computed_zorder = False  # what is drawn later (the source) stays on top


def _draw_figure(part_dir, x, arrays):
    cloud = x["cloud"]
    points, faces = arrays["points"], arrays["faces"]
    size = float(np.clip(2.0 * 6890 / len(points), 1.0, 12.0))
    fig, axes = mesh_figure(2, N_SHOWN, aspect=1.35, max_panel_height=2.2,
                            margins=Margins(top=0.22, row_gap=0.3, bottom=0.5, col_gap=0.05))
    evecs = arrays["cloud_evecs"]
    for j in range(N_SHOWN):
        phi = evecs[:, j + 1]
        _scatter(axes[0, j], points, phi, value_norm(phi, symmetric=True), "coolwarm", size)
        panel_title(axes[0, j], f"φ{j + 1}  (λ{j + 1} = {arrays['cloud_evals'][j + 1]:.2f})")
    reference = arrays["reference_distance"][0]
    d_cloud = arrays["cloud_distance"][0]
    distance_norm = value_norm(reference, vmin=0.0)
    _scatter(axes[1, 0], points, d_cloud, distance_norm, "viridis", size)
    panel_title(axes[1, 0], "distance on the cloud")
    plot_mesh(axes[1, 1], points, faces, reference, norm=distance_norm, up="y",
              title=f"{cloud['reference']} on the mesh")
    source = to_plot(points[cloud["sources"][0]], "y")
    for ax in axes[1, :2]:  # the source, on top
        ax.scatter(*source, s=28, c="white", edgecolors="black", linewidths=0.8, marker="o",
                   depthshade=False, zorder=10, clip_on=False)
    errors = {"PointCloudMarcher": relative_errors(d_cloud, reference)}
    if "heat_distance" in arrays:
        errors["potpourri3d heat"] = relative_errors(arrays["heat_distance"][0], reference)
    top = max(float(np.nanpercentile(e, 98)) for e in errors.values())
    error_norm = value_norm(np.zeros(1), vmin=0.0, vmax=100.0 * top)
    # inferno without its palest end, so that points of no error show on white paper
    error_cmap = colors.LinearSegmentedColormap.from_list(
        "errors", plt.get_cmap("inferno_r")(np.linspace(0.12, 1.0, 256)))
    for ax, (who, e) in zip(axes[1, 2:], errors.items()):
        _scatter(ax, points, 100.0 * e, error_norm, error_cmap, size)
        panel_title(ax, f"error, {who}")
    if len(errors) < 2:
        axes[1, 3].set_axis_off()
        axes[1, 3].text2D(0.5, 0.5, "potpourri3d not\ninstalled: not run", ha="center",
                          va="center", transform=axes[1, 3].transAxes)
    colorbar(fig, cm.ScalarMappable(distance_norm, "viridis"), axes[1, :2], side="bottom",
             label=f"geodesic distance from point {cloud['sources'][0]} (white dot)", pad=0.08)
    colorbar(fig, cm.ScalarMappable(error_norm, error_cmap), axes[1, 2:], side="bottom",
             label=f"relative error against {cloud['reference']} (%)", pad=0.08,
             extend="max")
    name = "surfaces_cloud.png"
    save_figure(fig, part_dir / name)
    caption = text.CAPTION.format(name=cloud["mesh"], n=cloud["points"], nb=cloud["neighbors"],
                                  src=cloud["sources"][0], ref=cloud["reference"])
    return [(name, caption)]


# --------------------------------------------------------------------------- the part
def _save_arrays(path, arrays):
    def save(tmp):
        with open(tmp, "wb") as fh:
            np.savez(fh, **arrays)

    meshgeo.atomic_write(path, save)


def run(out_dir, *, quick=False, cache_dir=None, progress=True, n_jobs=None, faust=None):
    """Measure the robust Laplacian and the point-cloud geodesics against the references.

    Parameters
    ----------
    out_dir : path
        Output folder; this part writes into ``out_dir/surfaces`` (the figure and
        ``surfaces.npz``: the cloud, its spectrum and distances, the mesh with fins).
    quick : bool
        The built-in body, 10 eigenpairs, one source, 20 fins.
    cache_dir, n_jobs
        Unused: every number is measured in this run, on one core (accepted for the report's
        common signature).
    faust : path, optional
        FAUST folder: ``tr_reg_000`` is the pose (not with ``quick``).

    Returns
    -------
    dict
        The part result (see `eikgeo.report.build`).
    """
    have = available()
    sizes = SIZES[bool(quick)]
    name, v, f, description = surface(faust, quick=quick)
    part_dir = Path(out_dir) / PART
    part_dir.mkdir(parents=True, exist_ok=True)
    x = {"references_installed": {REFERENCES[k]: ok for k, ok in have.items()},
         "quick": bool(quick)}
    with Progress(3, progress=progress, desc=PART) as bar:
        x["cloud"], arrays = measure_cloud(name, v, f, sizes, have)
        bar.advance()
        x["fins"], fin_arrays = measure_fins(
            v, f, sizes, have, arrays["sources"],
            arrays["reference_distance"] if have["gdist"] else None)
        arrays.update(fin_arrays)
        bar.advance()
        _save_arrays(part_dir / FILE, arrays)
        figures = draw_figure(part_dir, x, arrays)
        bar.advance()
    answers = surface_answers(x, have)
    source = (f"{description}: {len(v)} vertices taken as a point cloud, and the mesh with "
              f"{x['fins']['fins']} fins")
    return part_result(PART, TITLE, figures, x, answers, source, rows=surface_rows(x))
