"""The ``eikgeo`` command: parse options, run the parts, write ``results.json`` and ``report.html``.

``eikgeo report --out DIR [--assets DIR] [--faust DIR] [--quick] [--jobs N]`` runs every part;
``eikgeo maze|pool|segment|mds|fps|spectral|classify|scale-invariance --out DIR ...`` runs one and
merges it into ``DIR/results.json`` and ``DIR/report.html``. Caches live in ``DIR/cache``.
"""

import argparse
import os
import sys
import time
from pathlib import Path

PARTS = ("maze", "pool", "segment", "mds", "fps", "spectral", "classify", "scale-invariance")
HELP = {
    "maze": "maze distances by FMM, gradient-descent paths, Dijkstra on pixel graphs",
    "pool": "optical path length in the pool, Snell's law",
    "segment": "four-pronged geodesic active contour segmentation",
    "mds": "canonical forms: classical and spherical MDS of geodesic distances",
    "fps": "farthest point sampling on FAUST meshes",
    "spectral": "Laplacian eigenfunctions, mean curvature, band-limited approximations",
    "classify": "ShapeDNA / GPS / HKS / curvature descriptors and nearest-neighbour accuracy",
    "scale-invariance": "regular vs scale-invariant Laplacian on the sphero-cylinders",
}


def _directory(text):
    path = Path(text).expanduser()
    if not path.exists():
        raise argparse.ArgumentTypeError(f"{path} does not exist")
    if not path.is_dir():
        raise argparse.ArgumentTypeError(f"{path} is not a directory")
    return path


def _jobs(text):
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a positive integer; got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be a positive integer; got {value}")
    return value


def _sigma(text):
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number > 0; got {text!r}") from None
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0; got {value}")
    return value


def _box(text):
    from eikgeo.segmentation import parse_box

    try:
        return parse_box(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc).replace("--box ", "")) from None


def _common(parser):
    parser.add_argument("--out", required=True, type=Path, metavar="DIR",
                        help="output folder (figures, results.json, report.html, cache/)")
    parser.add_argument("--assets", type=_directory, metavar="DIR",
                        help="the assignment's files (maze.png, pool.mat, man1.ply, ...); "
                             "without it, built-in procedural data are used")
    parser.add_argument("--faust", type=_directory, metavar="DIR",
                        help="FAUST registrations tr_reg_000 ... tr_reg_099 (.ply or .off); "
                             "without it, a synthetic labelled shape family is used")
    parser.add_argument("--quick", action="store_true",
                        help="small sizes for a fast end-to-end check (numbers are less accurate)")
    parser.add_argument("--jobs", type=_jobs, metavar="N",
                        help="worker threads/processes (default: all cores)")
    parser.add_argument("--no-progress", action="store_true", help="hide progress bars")
    parser.add_argument("--no-cache", action="store_true", help="neither read nor write DIR/cache")


def build_parser():
    parser = argparse.ArgumentParser(prog="eikgeo", description="eikonal-geometry applications: "
                                     "every part of the assignment, and one report")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.add_parser("list", help="list the parts")
    _common(sub.add_parser("report", help="run every part and write the report"))
    for part in PARTS:
        p = sub.add_parser(part, help=HELP[part])
        _common(p)
        if part == "segment":
            p.add_argument("--image", type=Path, metavar="PATH",
                           help="segment this image instead of the built-in set")
            p.add_argument("--box", type=_box, metavar="X0,Y0,X1,Y1",
                           help="bounding box around the object, in pixels (x = column)")
            p.add_argument("--sigma", type=_sigma, metavar="S",
                           help="Gaussian smoothing σ in pixels for the edge weight")
    return parser


def main(argv=None):
    from eikgeo._io import InputError
    from eikgeo.report import PART_OPTIONS, missing_result, run_part, write_report

    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command in (None, "list"):
        for part in PARTS:
            print(f"{part:18s} {HELP[part]}")
        return 0
    parts = PARTS if args.command == "report" else (args.command,)
    out_dir = args.out
    if out_dir.exists() and not out_dir.is_dir():
        print(f"eikgeo: error: --out {out_dir} exists and is not a directory", file=sys.stderr)
        return 2
    out_dir.mkdir(parents=True, exist_ok=True)
    cache_dir = None if args.no_cache else out_dir / "cache"
    if cache_dir is not None:
        cache_dir.mkdir(exist_ok=True)
    common = {"assets": args.assets, "faust": args.faust, "jobs": args.jobs or os.cpu_count()}
    if args.command == "segment":
        if args.box is not None and args.image is None:
            parser.error("--box needs --image (the built-in images have their own boxes)")
    progress = not args.no_progress

    results, failed = {}, []
    clock = time.perf_counter()
    for k, part in enumerate(parts, 1):
        if len(parts) > 1 and progress:
            print(f"[{k}/{len(parts)}] {part}", file=sys.stderr, flush=True)
        inputs = dict(common)
        for option in PART_OPTIONS.get(part, ()):
            value = getattr(args, option, None)
            if value is not None:
                inputs[option] = value
        try:
            entry = run_part(part, out_dir, quick=args.quick, cache_dir=cache_dir,
                             progress=progress, **inputs)
        except InputError as exc:
            print(f"eikgeo: {exc}", file=sys.stderr)
            return 2
        except KeyboardInterrupt:
            print("eikgeo: interrupted; results.json and report.html left unchanged", file=sys.stderr)
            return 130
        if entry["status"] == "failed":
            failed.append(part)
            if entry.get("note"):
                print(f"eikgeo: {part} failed: {entry['note']}", file=sys.stderr)
        if entry["status"] == "missing" and len(parts) == 1:
            print(f"eikgeo: {part}: {entry['note']}", file=sys.stderr)
            return 2
        results[part] = entry
    total = time.perf_counter() - clock
    meta = {"command": " ".join(["eikgeo", *(argv if argv is not None else sys.argv[1:])]),
            "wall time": f"{total:.1f} s", "generated": time.strftime("%Y-%m-%d %H:%M:%S")}
    write_report(out_dir, results, merge=True, meta=meta)
    for part, entry in results.items():
        seconds = entry.get("seconds")
        print(f"{part:18s} {entry['status']:8s} {seconds if seconds is not None else '-':>8}")
    print(f"wrote {out_dir / 'report.html'} and {out_dir / 'results.json'} in {total:.1f} s")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
