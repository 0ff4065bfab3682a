"""Benchmark of ``spectral.laplacian_spectrum`` on the big-mesh ladder (issue #26).

``python -m validation.bench big [--json docs/bench/big.json] [--quick]``

For each rung of :mod:`validation.ladder` (``--quick``: the 41k sphere only) and k = 10 and 200,
each solver runs in a fresh subprocess (so that its peak resident memory is its own; numba's
compiled kernels come from its on-disk cache), in the order ours, eigsh, lobpcg, ours again:

- ours: ``laplacian_spectrum(v, f, k, n_jobs=2)``; the largest relative residual
  ``‖Lφ − λMφ‖/‖Lφ‖`` over the pairs with λ > 0, ``‖ΦᵀMΦ − I‖_max``, and on the spheres the
  sizes of the eigenvalue clusters (the analytic multiplicities 2l + 1 up to the last, partial,
  cluster);
- ``scipy.sparse.linalg.eigsh(L, k, M, sigma=-0.01, OPinv=...)`` with ``splu(L + 0.01 M)`` as the
  operator, with the ``permc_spec`` that factors fastest on the 41k sphere (three timed there);
  its eigenvalues against ours (the second method of the completeness check, with lobpcg's
  where eigsh is stopped);
- ``scipy.sparse.linalg.lobpcg(L, X, B=M, M=P, largest=False, tol=1e-8, maxiter=200)``, ``X`` of
  k + max(4, k/10) random columns, ``P`` pyamg's smoothed aggregation of ``L + 0.01 M``; its
  residual is reported (it does not reach 1e-10).

The references run where :data:`REFERENCE_RUNS` says, each stopped at its time limit (then
the JSON gives that limit, a lower bound of its time); elsewhere the JSON says why not. The fill
of the factor: ours (nested dissection; nnz of the exact strict factor and of the relaxed
supernodal one, from the solver's ``info``) and SuperLU's ``MMD_AT_PLUS_A`` and ``COLAMD``
orderings applied symmetrically (``splu`` in ``SymmetricMode`` of a positive definite matrix of
the same pattern; on the 41k sphere only: MMD takes minutes from 164k). Fitted exponents: the
slope of log time against log n over each family, and between consecutive rungs.
``EIKGEO_BENCH_BIG`` (comma-separated ``eigsh``, ``lobpcg``) restricts the references run,
``EIKGEO_BENCH_BIG_K`` the values of k and ``EIKGEO_BENCH_BIG_RUNGS`` the rungs; ``--merge FILE``
writes the rows run into the JSON ``FILE`` (each row replaced whole, each with its own load) and
refits the exponents over all its rows.
"""

import json
import os
import resource
import subprocess
import sys
import time

import numpy as np

ALL_RUNGS = ("sphere-41k", "sphere-164k", "sphere-655k", "faust-110k", "faust-441k")
RUNGS = tuple(r for r in os.environ.get("EIKGEO_BENCH_BIG_RUNGS", ",".join(ALL_RUNGS)).split(",")
              if r)
KS = tuple(int(k) for k in os.environ.get("EIKGEO_BENCH_BIG_K", "10,200").split(","))
SKIP_SECONDS = 600.0
SIGMA = -0.01
PERMC_SPECS = ("MMD_AT_PLUS_A", "COLAMD", "MMD_ATA")  # NATURAL: a bandwidth-sized fill
#: The reference runs and their time limits (a run stopped at its limit gives a lower bound of
#: its time): the whole bench then takes about half an hour on this 2-core machine
REFERENCE_RUNS = {
    ("sphere-41k", "eigsh", 10): SKIP_SECONDS, ("sphere-41k", "lobpcg", 10): SKIP_SECONDS,
    ("sphere-41k", "eigsh", 200): 300.0, ("sphere-41k", "lobpcg", 200): 300.0,
    ("sphere-164k", "eigsh", 10): SKIP_SECONDS, ("sphere-164k", "lobpcg", 10): 300.0,
    ("sphere-164k", "eigsh", 200): SKIP_SECONDS, ("sphere-164k", "lobpcg", 200): 300.0,
}


# ---------------------------------------------------------------- workers (one per subprocess)
def _matrices(v, f):
    from spectral import barycenter_vertex_mass_matrix, laplacian

    return laplacian(v, f).tocsr(), barycenter_vertex_mass_matrix(v, f).tocsr()


def _quality(L, M, evals, evecs):
    stiff = L @ evecs
    residual = np.linalg.norm(stiff - (M @ evecs) * evals, axis=0)
    positive = evals > 1e-8 * max(abs(evals).max(), 1e-300)
    relative = residual[positive] / np.linalg.norm(stiff[:, positive], axis=0)
    gram = evecs.T @ (M @ evecs)
    return {"max_relative_residual": float(relative.max()) if relative.size else 0.0,
            "orthonormality_error": float(np.abs(gram - np.eye(len(evals))).max())}


def _clusters(evals, rtol):
    """Sizes of the runs of equal eigenvalues (to ``rtol``), in order."""
    sizes = [1]
    for a, b in zip(evals[:-1], evals[1:]):
        if abs(b - a) <= rtol * max(abs(b), 1.0):
            sizes[-1] += 1
        else:
            sizes.append(1)
    return sizes


def _worker(method, name, k, extra):
    from threadpoolctl import threadpool_limits

    from validation.ladder import rung

    v, f = rung(name)
    L, M = _matrices(v, f)
    out = {"n_vertices": int(len(v))}
    if method == "ours":
        from meshgeo import torus
        from spectral import laplacian_spectrum

        # the kernels from numba's cache, on another pattern (24 000 vertices: the supernodal
        # path) so that the timed call pays its own ordering
        laplacian_spectrum(*torus(1.0, 0.3, 240, 100), 10)
        start, cpu = time.perf_counter(), time.process_time()
        evals, evecs, info = laplacian_spectrum(v, f, k, n_jobs=2, return_info=True)
        out["seconds"] = time.perf_counter() - start
        out["cpu_seconds"] = time.process_time() - cpu  # both threads; less load-dependent
        out.update(_quality(L, M, evals, evecs))
        for key in ("factorizations", "ordering", "factor_nnz", "factor_nnz_exact",
                    "analysis_seconds", "factorization_seconds"):
            out[key] = info.get(key)
        out["slices"] = info.get("slices")
        out["krylov"] = info.get("krylov")
        out["evals"] = evals.tolist()
        if name.startswith("sphere"):
            # 2l + 1 within 1 % (l(l + 1) against (l + 1)(l + 2)); exactly, the icosahedral
            # symmetry splits l = 3 into 3 + 4 and so on
            out["cluster_sizes"] = _clusters(evals, 1e-2)
            out["exact_cluster_sizes"] = _clusters(evals, 1e-9)
    elif method == "eigsh":
        import scipy.sparse.linalg as sla

        with threadpool_limits(2):
            start = time.perf_counter()
            lu = sla.splu((L - SIGMA * M).tocsc(), permc_spec=extra)
            op = sla.LinearOperator(L.shape, matvec=lu.solve, dtype=np.float64)
            evals, evecs = sla.eigsh(L, k, M, sigma=SIGMA, OPinv=op,
                                     v0=np.random.default_rng(0).standard_normal(len(v)))
            out["seconds"] = time.perf_counter() - start
        order = np.argsort(evals)
        evals, evecs = evals[order], evecs[:, order]
        out["permc_spec"] = extra
        out.update(_quality(L, M, evals, evecs))
        out["evals"] = evals.tolist()
    elif method == "lobpcg":
        import pyamg
        import scipy.sparse.linalg as sla

        with threadpool_limits(2):
            start = time.perf_counter()
            solver = pyamg.smoothed_aggregation_solver((L - SIGMA * M).tocsr(),
                                                       symmetry="symmetric")
            block = k + max(4, k // 10)
            x = np.random.default_rng(0).standard_normal((len(v), block))
            evals, evecs = sla.lobpcg(L, x, B=M, M=solver.aspreconditioner(), largest=False,
                                      tol=1e-8, maxiter=200)
            out["seconds"] = time.perf_counter() - start
        order = np.argsort(evals)[:k]
        evals, evecs = evals[order], evecs[:, order]
        out.update(_quality(L, M, evals, evecs))
        out["evals"] = evals.tolist()
    elif method == "permc":  # SuperLU's factorization time for each permc_spec
        import scipy.sparse.linalg as sla

        shifted = (L - SIGMA * M).tocsc()
        for spec in PERMC_SPECS:
            start = time.perf_counter()
            lu = sla.splu(shifted, permc_spec=spec)
            out[spec] = {"seconds": time.perf_counter() - start,
                         "nnz_L_plus_U": int(lu.L.nnz + lu.U.nnz)}
    elif method == "fill":  # SuperLU's orderings applied symmetrically (nnz of strict L)
        import scipy.sparse as sp
        import scipy.sparse.linalg as sla

        n = len(v)
        spd = (L + 10.0 * M + sp.identity(n)).tocsc()
        for spec in ("MMD_AT_PLUS_A", "COLAMD"):
            start = time.perf_counter()
            lu = sla.splu(spd, permc_spec=spec, diag_pivot_thresh=0.0,
                          options={"SymmetricMode": True})
            out[spec] = {"nnz_L": int(lu.L.nnz - n), "splu_seconds": time.perf_counter() - start}
    out["peak_rss_bytes"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    return out


def _run_worker(method, name, k=0, extra="", timeout=SKIP_SECONDS):
    command = [sys.executable, "-m", "validation.bench.big", "--worker", method, name, str(k),
               extra]
    started = time.perf_counter()
    load = os.getloadavg()[0]
    try:
        done = subprocess.run(command, capture_output=True, text=True, check=False,
                              timeout=timeout)
    except subprocess.TimeoutExpired:
        return {"stopped_after_seconds": timeout, "load": round(load, 2)}
    if done.returncode != 0:
        return {"error": done.stderr.strip().splitlines()[-1:] or ["failed"],
                "wall_seconds": time.perf_counter() - started}
    result = json.loads(done.stdout.strip().splitlines()[-1])
    result["load"] = round(load, 2)
    return result


# ---------------------------------------------------------------- the suite
def _fit(ns, seconds):
    """Slope of log(seconds) against log(n) (least squares) and between consecutive rungs."""
    ns, seconds = np.log(np.array(ns, float)), np.log(np.array(seconds, float))
    slope = float(np.polyfit(ns, seconds, 1)[0]) if len(ns) >= 2 else None
    steps = [float((seconds[i + 1] - seconds[i]) / (ns[i + 1] - ns[i]))
             for i in range(len(ns) - 1)]
    # the slope n log n itself would have over the same rungs: the bound
    n_log_n = float(np.polyfit(ns, ns + np.log(ns), 1)[0]) if len(ns) >= 2 else None
    return {"exponent": slope, "consecutive": steps, "n_log_n": n_log_n}


def run(quick=False, permc_spec=None):
    """The suite; ``permc_spec`` given (a merge into an earlier run): eigsh uses it, untimed."""
    rungs = RUNGS[:1] if quick else RUNGS
    chosen = os.environ.get("EIKGEO_BENCH_BIG", "eigsh,lobpcg")
    references = tuple(r for r in chosen.split(",") if r)
    results = {"rungs": {}, "skip_seconds": SKIP_SECONDS, "sigma": SIGMA}
    best = permc_spec or "COLAMD"
    if "eigsh" in references and permc_spec is None:
        permc = _run_worker("permc", "sphere-41k")
        if "error" not in permc:
            best = min(PERMC_SPECS, key=lambda s: permc[s]["seconds"])
        results["permc_spec_41k"] = permc
    results["permc_spec"] = best
    for name in rungs:
        entry = results["rungs"][name] = {}
        if name == "sphere-41k":
            entry["fill_scipy"] = _run_worker("fill", name)
            print(name, "fill", entry["fill_scipy"], flush=True)
        for k in KS:
            row = entry[f"k={k}"] = {}
            for method in ("ours", *references, "ours"):
                if method != "ours" and (name, method, k) not in REFERENCE_RUNS:
                    row[method] = {"skipped": "not run at this rung (time budget of the bench)"}
                    continue
                result = _run_worker(method, name, k, best if method == "eigsh" else "",
                                     timeout=REFERENCE_RUNS.get((name, method, k), SKIP_SECONDS))
                row["ours_again" if method == "ours" and "ours" in row else method] = result
                print(name, k, method, {a: b for a, b in result.items() if a != "evals"},
                      flush=True)
            for ref in ("eigsh", "lobpcg"):
                if "stopped_after_seconds" in row.get(ref, {}):
                    row[ref]["seconds_at_least"] = row[ref]["stopped_after_seconds"]
            ours = [row[m]["seconds"] for m in ("ours", "ours_again")
                    if "seconds" in row.get(m, {})]
            if ours:
                row["ours_best_seconds"] = min(ours)
            for ref in ("eigsh", "lobpcg"):
                if ours and "seconds" in row.get(ref, {}):
                    row[f"ratio_to_{ref}"] = min(ours) / row[ref]["seconds"]
                elif ours and "seconds_at_least" in row.get(ref, {}):
                    row[f"ratio_to_{ref}_at_most"] = min(ours) / row[ref]["seconds_at_least"]
            for ref in ("eigsh", "lobpcg"):  # the second method of the completeness check
                if "evals" in row.get(ref, {}) and "evals" in row.get("ours", {}):
                    a, b = np.array(row["ours"]["evals"]), np.array(row[ref]["evals"])
                    row[f"ours_vs_{ref}_max_relative"] = float(
                        np.max(np.abs(a - b)[1:] / np.abs(b)[1:]))
            for method in ("ours", "ours_again", "eigsh", "lobpcg"):
                row.get(method, {}).pop("evals", None) if k == 200 else None
    results["fitted_exponents"] = _fits(results)
    return results


def _fits(results):
    """Fitted exponents of ours over each family and k, from the rows in ``results``."""
    fits = {}
    rows = results["rungs"]
    for family in ("sphere", "faust"):
        for k in (10, 200):
            names = [r for r in ALL_RUNGS if r.startswith(family) and r in rows
                     and "ours_best_seconds" in rows[r].get(f"k={k}", {})]
            if len(names) >= 2:
                fits[f"{family} k={k}"] = _fit(
                    [rows[r][f"k={k}"]["ours"]["n_vertices"] for r in names],
                    [rows[r][f"k={k}"]["ours_best_seconds"] for r in names])
    return fits


def merge(path, new):
    """``new``'s rows written into the bench JSON at ``path`` (as ``python -m validation.bench
    big --json`` wrote it; rows replaced whole, the merge recorded under ``merged``), exponents
    refitted; returns the merged payload."""
    with open(path) as fh:
        payload = json.load(fh)
    results = payload["results"]
    for name, entry in new["rungs"].items():
        for key, row in entry.items():
            results["rungs"].setdefault(name, {})[key] = row
    for key in ("permc_spec_41k", "permc_spec"):
        if key in new and "permc_spec_41k" in new:
            results[key] = new[key]
    results["fitted_exponents"] = _fits(results)
    payload.setdefault("merged", []).append(
        {"when": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
         "rows": sorted(f"{r} {k}" for r, e in new["rungs"].items() for k in e)})
    return payload


if __name__ == "__main__":
    if sys.argv[1:2] == ["--worker"]:
        method, name, k = sys.argv[2], sys.argv[3], int(sys.argv[4])
        extra = sys.argv[5] if len(sys.argv) > 5 else ""
        print(json.dumps(_worker(method, name, k, extra)))
    elif "--merge" in sys.argv:
        target = sys.argv[sys.argv.index("--merge") + 1]
        with open(target) as fh:
            earlier = json.load(fh)["results"].get("permc_spec")
        merged = merge(target, run(permc_spec=earlier))
        with open(target, "w") as fh:
            json.dump(merged, fh, indent=2)
            fh.write("\n")
    else:
        print(json.dumps(run(quick="--quick" in sys.argv), indent=2))
