"""Benchmarks of the robust Laplacian and the point-cloud geodesics against their references.

``python -m validation.bench robust [--json FILE] [--quick]``

Three rows: :func:`spectral.robust_laplacian` against ``robust_laplacian.mesh_laplacian`` (the
keys at the top level, as before), :func:`spectral.point_cloud_laplacian` against
``robust_laplacian.point_cloud_laplacian`` on 100 000 points sampled on FAUST
(``"point_cloud_laplacian"``), and :class:`fmm.PointCloudMarcher` against potpourri3d's
``PointCloudHeatSolver`` on FAUST's vertices as a cloud, error against tvb-gdist's exact mesh
geodesic and time a source (``"point_cloud_geodesics"``).

On FAUST ``tr_reg_000`` (6890 vertices, 13776 faces): both are warmed up (numba compiles ours),
then called alternately ``repeats`` times in this process; the result has each one's median
wall time, the ratio of the medians, the median of the per-round ratios (ours / theirs in the
same round, which cancels most of a shared machine's drift), the one-minute load average before
and after, and the agreement of the matrices (largest entry of ``|ΔL|`` over the largest of
``|L|``, the same for ``M``).
"""

import os
import time
from pathlib import Path

import numpy as np

from fmm import IntrinsicMarcher, MeshMarcher, PointCloudMarcher
from meshgeo import read_mesh
from spectral import point_cloud_laplacian, robust_laplacian
from validation.sampling import sample_surface

DATA = Path(os.environ.get("EIKGEO_DATA", Path(__file__).resolve().parents[3] / "shared" / "data"))


def run(quick=False):
    import robust_laplacian as rl  # the reference, imported here: only this suite needs it

    v, f = read_mesh(DATA / "faust" / "tr_reg_000.off")
    repeats = 11 if quick else 51
    load_before = os.getloadavg()[0]
    ours_L, ours_M = robust_laplacian(v, f)
    ref_L, ref_M = rl.mesh_laplacian(v, f)
    ours, ref = [], []
    for _ in range(repeats):
        start = time.perf_counter()
        robust_laplacian(v, f)
        ours.append(time.perf_counter() - start)
        start = time.perf_counter()
        rl.mesh_laplacian(v, f)
        ref.append(time.perf_counter() - start)
    load_after = os.getloadavg()[0]
    ours_a, ref_a = np.array(ours), np.array(ref)
    results = {
        "mesh": "faust/tr_reg_000",
        "n_vertices": int(len(v)),
        "n_faces": int(len(f)),
        "repeats": repeats,
        "ours_median_seconds": float(np.median(ours_a)),
        "robust_laplacian_median_seconds": float(np.median(ref_a)),
        "ratio_of_medians": float(np.median(ours_a) / np.median(ref_a)),
        "median_round_ratio": float(np.median(ours_a / ref_a)),
        "load": [round(load_before, 2), round(load_after, 2)],
        "L_relative_difference": float(abs(ours_L - ref_L).max() / abs(ref_L).max()),
        "M_relative_difference": float(abs(ours_M - ref_M).max() / abs(ref_M).max()),
    }
    print(f"robust Laplacian, FAUST tr_reg_000, {repeats} alternating rounds, "
          f"load {load_before:.1f} -> {load_after:.1f}")
    print(f"  ours   median {1e3 * results['ours_median_seconds']:8.2f} ms")
    print(f"  robust-laplacian {1e3 * results['robust_laplacian_median_seconds']:6.2f} ms")
    print(f"  ratio of medians {results['ratio_of_medians']:.3f}, "
          f"median per-round ratio {results['median_round_ratio']:.3f}")
    print(f"  |dL|/|L| {results['L_relative_difference']:.1e}, "
          f"|dM|/|M| {results['M_relative_difference']:.1e}")
    results["point_cloud_laplacian"] = _point_cloud_laplacian(v, f, rl, quick)
    results["point_cloud_geodesics"] = _point_cloud_geodesics(v, f, quick)
    results["intrinsic_mesh_geodesics"] = _intrinsic_mesh_geodesics(v, f, quick)
    return results


def _alternate(ours, theirs, repeats):
    a, b = [], []
    for _ in range(repeats):
        start = time.perf_counter()
        ours()
        a.append(time.perf_counter() - start)
        start = time.perf_counter()
        theirs()
        b.append(time.perf_counter() - start)
    return np.array(a), np.array(b)


def _point_cloud_laplacian(v, f, rl, quick):
    n = 20_000 if quick else 100_000
    p = sample_surface(v, f, n)
    repeats = 3 if quick else 7
    point_cloud_laplacian(p[:2000])  # compile
    load_before = os.getloadavg()[0]
    ours_L, ours_M = point_cloud_laplacian(p)
    ref_L, ref_M = rl.point_cloud_laplacian(p)
    ours, ref = _alternate(lambda: point_cloud_laplacian(p), lambda: rl.point_cloud_laplacian(p),
                           repeats)
    load_after = os.getloadavg()[0]
    row = {
        "cloud": f"{n} points sampled on faust/tr_reg_000 (seed 0)",
        "n_points": n,
        "repeats": repeats,
        "ours_median_seconds": float(np.median(ours)),
        "robust_laplacian_median_seconds": float(np.median(ref)),
        "ratio_of_medians": float(np.median(ours) / np.median(ref)),
        "median_round_ratio": float(np.median(ours / ref)),
        "load": [round(load_before, 2), round(load_after, 2)],
        "L_relative_difference": float(abs(ours_L - ref_L).max() / abs(ref_L).max()),
        "M_relative_difference": float(abs(ours_M - ref_M).max() / abs(ref_M).max()),
    }
    print(f"point_cloud_laplacian, {n} points, {repeats} alternating rounds, "
          f"load {load_before:.1f} -> {load_after:.1f}")
    print(f"  ours {row['ours_median_seconds']:.2f} s, robust-laplacian "
          f"{row['robust_laplacian_median_seconds']:.2f} s, ratio of medians "
          f"{row['ratio_of_medians']:.3f}, median per-round ratio {row['median_round_ratio']:.3f}")
    return row


#: Sources of the accuracy comparison on FAUST's cloud (spread over the body).
GEODESIC_SOURCES = (0, 1000, 2500, 4000, 5500, 6800)
#: Other FAUST poses whose errors the geodesic row reports too.
OTHER_POSES = ("011", "025", "047", "083")


def _relative_error(d, exact, source):
    """Mean relative error over every vertex but the source."""
    keep = np.arange(len(exact)) != source
    return float(np.mean(np.abs(d[keep] - exact[keep]) / exact[keep]))


def _point_cloud_geodesics(v, f, quick):
    import potpourri3d as pp3d

    from validation.gdist_oracle import gdist_distance

    load_before = os.getloadavg()[0]
    start = time.perf_counter()
    marcher = PointCloudMarcher(v)
    ours_setup = time.perf_counter() - start
    start = time.perf_counter()
    heat = pp3d.PointCloudHeatSolver(v)
    heat.compute_distance(0)  # potpourri3d factors on the first solve
    heat_setup = time.perf_counter() - start
    marcher.distance(0)
    ours_err, heat_err = [], []
    for s in GEODESIC_SOURCES:
        exact = gdist_distance(v, f, [s])
        for d, out in ((marcher.distance(s), ours_err), (heat.compute_distance(s), heat_err)):
            out.append(_relative_error(d, exact, s))
    sources = np.random.default_rng(1).choice(len(v), 10 if quick else 40, replace=False)
    ours_t, heat_t = [], []
    for s in sources:
        a, b = _alternate(lambda: marcher.distance(int(s)), lambda: heat.compute_distance(int(s)),
                          1)
        ours_t.append(a[0])
        heat_t.append(b[0])
    ours_t, heat_t = np.array(ours_t), np.array(heat_t)
    poses = {}
    for pose in OTHER_POSES:  # the error on other poses, so that nothing is tuned to one
        pv, pf = read_mesh(DATA / "faust" / f"tr_reg_{pose}.off")
        pm, ph = PointCloudMarcher(pv), pp3d.PointCloudHeatSolver(pv)
        errs = np.array([[_relative_error(d, exact, s) for d in (pm.distance(s),
                                                                  ph.compute_distance(s))]
                         for s in GEODESIC_SOURCES
                         for exact in [gdist_distance(pv, pf, [s])]])
        poses[pose] = {"ours": float(errs[:, 0].mean()), "potpourri3d": float(errs[:, 1].mean())}
    load_after = os.getloadavg()[0]
    row = {
        "cloud": "faust/tr_reg_000 vertices as a point cloud",
        "reference": "tvb-gdist exact geodesic on the mesh",
        "sources": list(GEODESIC_SOURCES),
        "ours_mean_relative_error": float(np.mean(ours_err)),
        "potpourri3d_mean_relative_error": float(np.mean(heat_err)),
        "error_ratio": float(np.mean(ours_err) / np.mean(heat_err)),
        "ours_errors": ours_err,
        "potpourri3d_errors": heat_err,
        "timed_sources": len(sources),
        "ours_median_seconds_a_source": float(np.median(ours_t)),
        "potpourri3d_median_seconds_a_source": float(np.median(heat_t)),
        "time_ratio_of_medians": float(np.median(ours_t) / np.median(heat_t)),
        "ours_setup_seconds": ours_setup,
        "potpourri3d_setup_seconds": heat_setup,
        "other_poses": poses,
        "load": [round(load_before, 2), round(os.getloadavg()[0], 2)],
    }
    print(f"point-cloud geodesics, FAUST's vertices, load {load_before:.1f} -> {load_after:.1f}")
    print(f"  mean relative error: ours {row['ours_mean_relative_error']:.4f}, potpourri3d "
          f"{row['potpourri3d_mean_relative_error']:.4f} (ratio {row['error_ratio']:.2f})")
    print(f"  a source: ours {1e3 * row['ours_median_seconds_a_source']:.2f} ms, potpourri3d "
          f"{1e3 * row['potpourri3d_median_seconds_a_source']:.2f} ms "
          f"(ratio {row['time_ratio_of_medians']:.2f})")
    for pose, e in poses.items():
        print(f"  tr_reg_{pose}: ours {e['ours']:.4f}, potpourri3d {e['potpourri3d']:.4f} "
              f"(ratio {e['ours'] / e['potpourri3d']:.2f})")
    return row


def squeezed(v, f, n_slivers, squeeze, seed=0):
    """``v`` with ``n_slivers`` random faces made slivers: a corner moved to
    ``mid + squeeze (p - mid)``, ``mid`` the midpoint of the opposite side (aspect ~1/squeeze;
    neighbouring faces fold)."""
    rng = np.random.default_rng(seed)
    v = v.copy()
    for k in rng.choice(len(f), n_slivers, replace=False):
        p, q, r = f[k]
        mid = 0.5 * (v[q] + v[r])
        v[p] = mid + squeeze * (v[p] - mid)
    return v


def with_fins(v, f, n_fins, seed=0):
    """``(v, f)`` with ``n_fins`` fins: a new vertex near the middle of a random edge and the
    triangle on that edge and it (the edge becomes non-manifold). The input vertices come first."""
    rng = np.random.default_rng(seed)
    e = f[rng.choice(len(f), n_fins, replace=False)][:, :2]
    side = np.cross(v[e[:, 1]] - v[e[:, 0]], [0.0, 0.0, 1.0])
    tip = (0.5 * (v[e[:, 0]] + v[e[:, 1]]) + 0.01 * side / np.linalg.norm(side, axis=1)[:, None]
           + [0.0, 0.0, 0.01])
    return (np.vstack([v, tip]),
            np.vstack([f, np.column_stack([e, len(v) + np.arange(n_fins)])]))


def curved_grid(squeeze, n=71, seed=3):
    """A 5041-vertex curved jittered grid (a scan-like surface) with one sliver of ``squeeze``
    (``tests/spectral/meshes.py``'s ``sliver_surface``)."""
    from meshgeo import grid_mesh

    v, f = grid_mesh(n, n, jitter=0.2, seed=seed)
    x, y = v[:, 0], v[:, 1]
    v = np.column_stack([x, y, 0.15 * np.sin(3 * x) * np.cos(2 * y) + 0.1 * x * y])
    p, q, r = f[len(f) // 2 + 7]
    mid = 0.5 * (v[q] + v[r])
    v[p] = mid + squeeze * (v[p] - mid)
    return v, f


def bumpy_icosphere(level=4):
    """An icosphere pushed radially by a smooth bump (no flip in its cover)."""
    from meshgeo import icosphere

    v, f = icosphere(level)
    v = np.asarray(v, float)
    return v * (1 + 0.08 * np.sin(3 * v[:, :1]) * np.cos(2 * v[:, 1:2])), np.asarray(f)


def _intrinsic_mesh_geodesics(v, f, quick):
    """:class:`fmm.IntrinsicMarcher` and :class:`fmm.MeshMarcher` against tvb-gdist (mean relative
    error over the vertices where tvb-gdist returns a finite distance, 6 sources, those of them
    that are vertices), their time a source (``repeats`` alternated rounds a source, median) and
    their construction time (first call: the kernels are compiled or loaded before)."""
    import warnings

    from meshgeo import MeshWarning
    from validation.gdist_oracle import gdist_distance

    sources = GEODESIC_SOURCES[:2] if quick else GEODESIC_SOURCES
    repeats = 1 if quick else 10
    cases = [("faust/tr_reg_000", v, f, v, f)]
    for s in (1e-3, 1e-6):
        vs = squeezed(v, f, 200, s)
        cases.append((f"tr_reg_000, 200 slivers of squeeze {s:g}", vs, f, vs, f))
    fv, ff = with_fins(v, f, 300)
    cases.append(("tr_reg_000 + 300 fins (error on the manifold part)", fv, ff, v, f))
    for s in (1e-3, 1e-6):
        gv, gf = curved_grid(s)
        cases.append((f"curved 71 x 71 jittered grid, one sliver of squeeze {s:g}", gv, gf, gv, gf))
    bv, bf = bumpy_icosphere()
    cases.append(("bumpy icosphere(4)", bv, bf, bv, bf))
    bfv, bff = with_fins(bv, bf, len(bf) // 50)
    cases.append((f"bumpy icosphere(4) + {len(bf) // 50} fins (error on the manifold part)",
                  bfv, bff, bv, bf))
    bsv = squeezed(bv, bf, len(bf) // 70, 1e-6)
    cases.append((f"bumpy icosphere(4), {len(bf) // 70} slivers of squeeze 1e-06", bsv, bf, bsv,
                  bf))
    rows = []
    load_before = os.getloadavg()[0]
    for name, mv, mf, rv, rf in cases:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", MeshWarning)
            start = time.perf_counter()
            raw = MeshMarcher(mv, mf)
            raw_setup = time.perf_counter() - start
            start = time.perf_counter()
            intrinsic = IntrinsicMarcher(mv, mf)
            intrinsic_setup = time.perf_counter() - start
        raw.distance(0)
        intrinsic.distance(0)
        err_raw, err_int, t_raw, t_int, n_inf = [], [], [], [], 0
        used = [s for s in sources if s < len(rv)]
        for s in used:
            exact = gdist_distance(rv, rf, [s])
            keep = np.isfinite(exact) & (np.arange(len(exact)) != s)
            n_inf += int((~np.isfinite(exact)).sum())
            # which one runs first alternates from source to source (the second in a round
            # finds the caches as the first left them)
            if len(t_raw) // repeats % 2 == 0:
                a, b = _alternate(lambda s=s: raw.distance(s),
                                  lambda s=s: intrinsic.distance(s), repeats)
            else:
                b, a = _alternate(lambda s=s: intrinsic.distance(s),
                                  lambda s=s: raw.distance(s), repeats)
            t_raw.extend(a)
            t_int.extend(b)
            for m, out in ((raw, err_raw), (intrinsic, err_int)):
                d = m.distance(s)[: len(exact)]
                out.append(float(np.mean(np.abs(d[keep] - exact[keep]) / exact[keep])))
        row = {"mesh": name, "n_vertices": int(len(mv)), "n_faces": int(len(mf)),
               "sources": used,
               "mesh_marcher_error": float(np.mean(err_raw)),
               "intrinsic_error": float(np.mean(err_int)),
               "error_ratio": float(np.mean(err_int) / np.mean(err_raw)),
               "mesh_marcher_errors": err_raw,
               "intrinsic_errors": err_int,
               "mesh_marcher_median_seconds": float(np.median(t_raw)),
               "intrinsic_median_seconds": float(np.median(t_int)),
               "time_ratio_of_medians": float(np.median(t_int) / np.median(t_raw)),
               "median_round_ratio": float(np.median(np.array(t_int) / np.array(t_raw))),
               "mesh_marcher_setup_seconds": raw_setup,
               "intrinsic_setup_seconds": intrinsic_setup,
               "intrinsic_flips": int(intrinsic.n_flips),
               "intrinsic_vertex_copies": int(intrinsic.n_copies),
               "gdist_unreached": n_inf}
        rows.append(row)
        print(f"  {name}: MeshMarcher {100 * row['mesh_marcher_error']:.4f} %, intrinsic "
              f"{100 * row['intrinsic_error']:.4f} % (ratio {row['error_ratio']:.3f}; tvb-gdist "
              f"inf at {n_inf}); a source {1e3 * row['mesh_marcher_median_seconds']:.2f} / "
              f"{1e3 * row['intrinsic_median_seconds']:.2f} ms (median round ratio "
              f"{row['median_round_ratio']:.2f}); setup {raw_setup:.3f} / "
              f"{intrinsic_setup:.3f} s")
    return {"reference": "tvb-gdist exact geodesic", "sources": list(sources),
            "repeats": repeats, "rows": rows,
            "load": [round(load_before, 2), round(os.getloadavg()[0], 2)]}
