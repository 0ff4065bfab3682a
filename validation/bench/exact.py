"""Exact geodesics against tvb-gdist: time a source, alternately, in one process.

``python -m validation.bench.exact [--mesh PATH] [--sources K] [--json OUT]`` warms the JIT on a
small mesh, then for each of ``K`` sources (spread by index) times ``ExactGeodesics.distance(s)``
(what ``MeshMarcher.distance(s, method="exact")`` calls) and ``gdist.compute_gdist`` one after
the other (the order alternating), checks that they agree, and prints the medians, their ratio,
the windows created per face and the load average before and after.
"""

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

import fmm
import meshgeo

DEFAULT_MESH = Path(__file__).resolve().parents[3] / "shared" / "data" / "faust" / "tr_reg_000.off"


def run(mesh_path, n_sources=8, rung=None):
    import gdist

    v0, f0 = meshgeo.icosphere(2)
    fmm.ExactGeodesics(v0, f0).distance(0)  # compile
    if rung is not None:
        from validation.ladder import rung as ladder_rung
        v, f = ladder_rung(rung)
        mesh_path = rung
    else:
        v, f = meshgeo.read_mesh(mesh_path)
    start = time.perf_counter()
    solver = fmm.ExactGeodesics(v, f)  # what MeshMarcher(v, f).distance(method="exact") uses
    solver.distance(0)
    first = time.perf_counter() - start
    vg, fg = np.ascontiguousarray(v, np.float64), np.ascontiguousarray(f, np.int32)
    sources = np.linspace(0, len(v) - 1, n_sources).astype(int)
    ours, theirs, ours_cpu, theirs_cpu, windows, errors = [], [], [], [], [], []
    load_before = os.getloadavg()
    for i, s in enumerate(sources):
        for turn in ((0, 1) if i % 2 == 0 else (1, 0)):
            start, start_cpu = time.perf_counter(), time.thread_time()
            if turn == 0:
                d = solver.distance(int(s))
                ours.append(time.perf_counter() - start)
                ours_cpu.append(time.thread_time() - start_cpu)
                windows.append(solver.last_stats["windows_created"] / len(f))
            else:
                g = gdist.compute_gdist(vg, fg, source_indices=np.array([s], np.int32))
                theirs.append(time.perf_counter() - start)
                theirs_cpu.append(time.thread_time() - start_cpu)
        errors.append(float(np.abs(d - g).max() / g.max()))
    result = {
        "mesh": str(mesh_path), "n_vertices": len(v), "n_faces": len(f),
        "sources": sources.tolist(),
        "ours_ms_median": 1e3 * float(np.median(ours)),
        "gdist_ms_median": 1e3 * float(np.median(theirs)),
        "ratio_ours_over_gdist": float(np.median(ours) / np.median(theirs)),
        # thread CPU time: less sensitive to a loaded machine than the wall clock
        "ours_cpu_ms_median": 1e3 * float(np.median(ours_cpu)),
        "gdist_cpu_ms_median": 1e3 * float(np.median(theirs_cpu)),
        "cpu_ratio_ours_over_gdist": float(np.median(ours_cpu) / np.median(theirs_cpu)),
        "first_call_ms_with_setup": 1e3 * first,
        "windows_per_face_median": float(np.median(windows)),
        "max_relative_difference": max(errors),
        "load_average_before": load_before, "load_average_after": os.getloadavg(),
        "pseudo_sources": solver.n_pseudo,
    }
    return result


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mesh", default=str(DEFAULT_MESH))
    parser.add_argument("--rung", default=None, help="a mesh of validation.ladder instead")
    parser.add_argument("--sources", type=int, default=8)
    parser.add_argument("--json", default=None)
    args = parser.parse_args(argv)
    result = run(args.mesh, args.sources, args.rung)
    text = json.dumps(result, indent=2)
    if args.json:
        Path(args.json).write_text(text + "\n")
    sys.stdout.write(text + "\n")


if __name__ == "__main__":
    main()
