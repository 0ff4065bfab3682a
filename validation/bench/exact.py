"""Exact geodesics against tvb-gdist and libigl's exact geodesics: time a source, alternately.

``python -m validation.bench exact [--quick] [--json OUT]`` (the suite) or
``python -m validation.bench.exact [--mesh PATH | --rung NAME] [--sources K] [--igl-sources J]
[--json OUT]`` warms the JIT on a small mesh, then for each of ``K`` sources (spread by index)
times ``ExactGeodesics.distance(s)`` (what ``MeshMarcher.distance(s, method="exact")`` calls)
and ``gdist.compute_gdist`` one after the other (the order alternating), and libigl's
``exact_geodesic`` (several times slower) on the first ``J`` of them; checks that they agree;
reports the medians of the wall clock and of the thread CPU time (less sensitive to other work
on the cores), their ratios, the windows created per face and the load average before and after.
``python -m validation.bench.exact --ladder [--gdist-up-to S] [--json OUT]``: the same per rung of
FAUST split 0..3 times (how the cost grows with the mesh).
``python -m validation.bench.exact --curved [--json OUT]``: the same on two curved meshes of about
100 000 vertices (:func:`curved_meshes`), where no vertex is flat and no windows merge.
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


def _faust():
    """FAUST tr_reg_000 ``(v, f)``: beside the checkout, else under ``EIKGEO_DATA``."""
    name = Path(os.environ.get("EIKGEO_DATA", "")) / "faust" / "tr_reg_000.off"
    return meshgeo.read_mesh(DEFAULT_MESH if DEFAULT_MESH.exists() else name)


def _timed(call):
    start, start_cpu = time.perf_counter(), time.thread_time()
    result = call()
    return result, time.perf_counter() - start, time.thread_time() - start_cpu


def run(quick=False, mesh_path=None, n_sources=None, rung=None, igl_sources=None, mesh=None):
    """The suite: ``{"ours"|"tvb-gdist"|"libigl exact": medians, ..., ratios, windows}``; on
    ``mesh`` (``(name, v, f)``), a ladder ``rung`` or the mesh at ``mesh_path`` (FAUST
    tr_reg_000 by default)."""
    import gdist
    import igl

    n_sources = (3 if quick else 8) if n_sources is None else n_sources
    igl_sources = (1 if quick else 3) if igl_sources is None else igl_sources
    v0, f0 = meshgeo.icosphere(2)
    fmm.ExactGeodesics(v0, f0).distance(0)  # compile
    if mesh is not None:
        name, v, f = mesh
    elif rung is not None:
        from validation.ladder import rung as ladder_rung
        v, f = ladder_rung(rung)
        name = rung
    else:
        name = str(mesh_path or os.environ.get("EIKGEO_BENCH_MESH", DEFAULT_MESH))
        if mesh_path is None and not Path(name).exists():
            name = str(Path(os.environ.get("EIKGEO_DATA", "")) / "faust" / "tr_reg_000.off")
        v, f = meshgeo.read_mesh(name)
    start = time.perf_counter()
    solver = fmm.ExactGeodesics(v, f)  # what MeshMarcher(v, f).distance(method="exact") uses
    setup = time.perf_counter() - start
    solver.distance(0)  # a thread's first solve also makes its buffers: not timed (see ladder)
    vg, fg = np.ascontiguousarray(v, np.float64), np.ascontiguousarray(f, np.int32)
    vi, fi = np.ascontiguousarray(v, np.float64), np.ascontiguousarray(f, np.int64)
    everything, empty = np.arange(len(v), dtype=np.int64), np.empty(0, np.int64)
    sources = np.linspace(0, len(v) - 1, n_sources).astype(int)
    wall = {"ours": [], "tvb-gdist": [], "libigl exact": []}
    cpu = {key: [] for key in wall}
    windows, errors = [], {"tvb-gdist": [], "libigl exact": []}
    load_before = os.getloadavg()
    for i, s in enumerate(sources):
        calls = {
            "ours": lambda: solver.distance(int(s)),
            "tvb-gdist": lambda: gdist.compute_gdist(vg, fg,
                                                     source_indices=np.array([s], np.int32)),
            "libigl exact": lambda: igl.exact_geodesic(vi, fi, np.array([s]), empty, everything,
                                                       empty),
        }
        names = ["ours", "tvb-gdist"] + (["libigl exact"] if i < igl_sources else [])
        order = names if i % 2 == 0 else names[::-1]
        answers = {}
        for key in order:
            answers[key], seconds, seconds_cpu = _timed(calls[key])
            wall[key].append(seconds)
            cpu[key].append(seconds_cpu)
            if key == "ours":
                windows.append(solver.last_stats["windows_created"] / len(f))
        d = answers["ours"]
        for key in errors:
            if key in answers:
                ref = np.asarray(answers[key], np.float64)
                errors[key].append(float(np.abs(d - ref).max() / ref.max()))
    result = {
        "mesh": name, "n_vertices": len(v), "n_faces": len(f), "sources": sources.tolist(),
        "setup_ms": 1e3 * setup, "pseudo_sources": solver.n_pseudo,
        "windows_per_face_median": float(np.median(windows)),
        "load_average_before": load_before, "load_average_after": os.getloadavg(),
    }
    for key in wall:
        if wall[key]:
            result[f"{key} ms median"] = 1e3 * float(np.median(wall[key]))
            result[f"{key} cpu ms median"] = 1e3 * float(np.median(cpu[key]))
    for key in ("tvb-gdist", "libigl exact"):
        if wall[key]:
            # same-run ratios: ours over the reference (on the sources both ran)
            both = len(wall[key])
            result[f"ours / {key}"] = float(np.median(wall["ours"][:both])
                                            / np.median(wall[key]))
            result[f"ours / {key} (cpu)"] = float(np.median(cpu["ours"][:both])
                                                  / np.median(cpu[key]))
            result[f"max relative difference to {key}"] = max(errors[key])
    sys.stdout.write(json.dumps(result, indent=2) + "\n")
    return result


#: The subdivision ladder of ``--ladder``: FAUST split 0..3 times (``meshgeo.subdivide``; 2 and 3
#: are validation.ladder's faust-110k and faust-441k), with the sources each rung times.
LADDER = ((0, 3), (1, 3), (2, 2), (3, 1))


def ladder(steps=LADDER, gdist_up_to=2):
    """How the cost grows with the mesh: per rung of FAUST split ``times`` (``steps``: ``(times,
    sources)``), vertices, faces, windows created per face, ours and tvb-gdist per source (wall and
    thread CPU time, alternating, medians; tvb-gdist only up to ``gdist_up_to`` splits) and
    their ratio. Returns ``{"rungs": [...], load averages}``."""
    import gdist

    v0, f0 = meshgeo.icosphere(2)
    fmm.ExactGeodesics(v0, f0).distance(0)  # compile
    base = _faust()
    rungs, load_before = [], os.getloadavg()
    for times, n_sources in steps:
        v, f = meshgeo.subdivide(*base, times=times) if times else base
        start = time.perf_counter()
        solver = fmm.ExactGeodesics(v, f)
        setup = time.perf_counter() - start
        # a thread's first solve also makes its buffers (fresh pages; on FAUST 69 ms against 42):
        # timed apart, the rest is the per-source cost of a matrix's rows
        first = _timed(lambda: solver.distance(len(v) // 3))[1]
        vg, fg = np.ascontiguousarray(v, np.float64), np.ascontiguousarray(f, np.int32)
        sources = np.linspace(0, len(v) - 1, n_sources).astype(int)
        wall, cpu = {"ours": [], "tvb-gdist": []}, {"ours": [], "tvb-gdist": []}
        windows, errors = [], []
        for i, s in enumerate(sources):
            names = ["ours"] + (["tvb-gdist"] if times <= gdist_up_to else [])
            answers = {}
            for key in names if i % 2 == 0 else names[::-1]:
                source = np.array([s], np.int32)
                call = ((lambda: solver.distance(int(s))) if key == "ours" else
                        (lambda: gdist.compute_gdist(vg, fg, source_indices=source)))
                answers[key], seconds, seconds_cpu = _timed(call)
                wall[key].append(seconds)
                cpu[key].append(seconds_cpu)
                if key == "ours":
                    windows.append(solver.last_stats["windows_created"] / len(f))
            if "tvb-gdist" in answers:
                ref = np.asarray(answers["tvb-gdist"], np.float64)
                errors.append(float(np.abs(answers["ours"] - ref).max() / ref.max()))
        row = {"splits": times, "n_vertices": len(v), "n_faces": len(f),
               "sources": sources.tolist(), "setup_s": setup, "first_solve_s": first,
               "windows_per_face_median": float(np.median(windows)),
               "ours s median": float(np.median(wall["ours"])),
               "ours cpu s median": float(np.median(cpu["ours"])),
               "load_average": os.getloadavg()}
        if wall["tvb-gdist"]:
            row.update({"tvb-gdist s median": float(np.median(wall["tvb-gdist"])),
                        "tvb-gdist cpu s median": float(np.median(cpu["tvb-gdist"])),
                        "ours / tvb-gdist": float(np.median(wall["ours"])
                                                  / np.median(wall["tvb-gdist"])),
                        "ours / tvb-gdist (cpu)": float(np.median(cpu["ours"])
                                                        / np.median(cpu["tvb-gdist"])),
                        "max relative difference to tvb-gdist": max(errors)})
        rungs.append(row)
        sys.stdout.write(json.dumps(row) + "\n")
        sys.stdout.flush()
    return {"rungs": rungs, "load_average_before": load_before,
            "load_average_after": os.getloadavg()}


def curved_meshes(seed=0):
    """``{name: (v, f)}``: two meshes of about 100 000 vertices, none of them flat.

    - ``torus-100k``: ``meshgeo.torus(1, 0.35, 500, 200)``; half its vertices are saddles.
    - ``faust-110k-jittered``: FAUST tr_reg_000 split twice, each new vertex moved along its
      normal by a normal deviate of 5 % of the mean edge length (seeded), so the edge midpoints
      of ``faust-110k`` are no longer flat and windows do not merge there.
    """
    v0, f0 = _faust()
    v, f = meshgeo.subdivide(v0, f0, times=2)
    normals = meshgeo.vertex_normals(v, f)
    edge = float(np.linalg.norm(v[f[:, 0]] - v[f[:, 1]], axis=1).mean())
    new = np.arange(len(v0), len(v))  # subdivide appends the midpoints after the old vertices
    offsets = 0.05 * edge * np.random.default_rng(seed).standard_normal(len(new))
    v = v.copy()
    v[new] += offsets[:, None] * normals[new]
    return {"torus-100k": meshgeo.torus(1.0, 0.35, 500, 200), "faust-110k-jittered": (v, f)}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mesh", default=None)
    parser.add_argument("--rung", default=None, help="a mesh of validation.ladder instead")
    parser.add_argument("--sources", type=int, default=8)
    parser.add_argument("--igl-sources", type=int, default=3)
    parser.add_argument("--json", default=None)
    parser.add_argument("--ladder", action="store_true",
                        help="FAUST split 0..3 times: windows per face and time per source against "
                             "tvb-gdist per rung (tvb-gdist up to --gdist-up-to splits)")
    parser.add_argument("--gdist-up-to", type=int, default=2)
    parser.add_argument("--curved", action="store_true",
                        help="two curved meshes of about 100 000 vertices (3 sources each)")
    args = parser.parse_args(argv)
    if args.curved:
        result = {"meshes": [run(mesh=(name, *mesh), n_sources=3, igl_sources=0)
                             for name, mesh in curved_meshes().items()]}
        if args.json:
            Path(args.json).write_text(json.dumps(result, indent=2) + "\n")
        return
    if args.ladder:
        result = ladder(gdist_up_to=args.gdist_up_to)
        if args.json:
            Path(args.json).write_text(json.dumps(result, indent=2) + "\n")
        return
    result = run(mesh_path=args.mesh, n_sources=args.sources, rung=args.rung,
                 igl_sources=args.igl_sources)
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
