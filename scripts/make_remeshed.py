"""Remeshed FAUST queries for the retrieval study: other triangulations, other vertex counts.

For each chosen registration ``tr_reg_XYZ`` this writes, in one folder per resolution,

- ``OUT/h<factor>/tr_reg_XYZ.ply``: the registration isotropically remeshed (Botsch & Kobbelt
  2004, ``gpytoolbox.remesh_botsch``) to a target edge length of ``factor`` times its mean edge
  length: new vertices everywhere, near-equilateral triangles (coarse targets round off fingers);
- ``OUT/q<faces>/tr_reg_XYZ.ply``: the registration subdivided once (midpoints, which keeps the
  surface) then decimated by quadric edge collapse (``igl.qslim``) to ``faces`` triangles:
  irregular, feature-adaptive triangles.

Files keep the registration's name, so FAUST labels (subject ``XYZ // 10``) still apply. Each
output is cleaned (`meshgeo.clean_mesh`) and checked to be a closed manifold; ``OUT/manifest.csv``
lists file, source, method, parameter, vertex and face counts.

The data are written where the user says, never into the repository::

    python scripts/make_remeshed.py /work/shared/data/faust /tmp/remeshed            # defaults
    python scripts/make_remeshed.py FAUST_DIR OUT --factors 1.6,0.9 --qslim 9000 --poses diagonal

``--poses diagonal`` (default) takes pose ``s`` of subject ``s`` (registrations 0, 11, 22, ..., 99),
one pose of each subject in ten different poses; ``--poses all`` takes all 100. Needs
``gpytoolbox`` and ``libigl`` (``pip install gpytoolbox libigl``).
"""

import argparse
import csv
import sys
from pathlib import Path

import numpy as np

import meshgeo


def remesh(vertices, faces, factor, *, iterations=10):
    """Isotropic remesh to edge length ``factor × mean edge length``; cleaned ``(v, f)``."""
    import gpytoolbox  # optional (pip install gpytoolbox): imported where it is called

    lengths = meshgeo.edge_lengths(vertices, faces)
    target = float(factor) * float(np.mean(lengths))
    v, f = gpytoolbox.remesh_botsch(np.asarray(vertices, np.float64), np.asarray(faces, np.int32),
                                    i=int(iterations), h=target, project=True)
    v, f, _ = meshgeo.clean_mesh(v, np.asarray(f, np.int64), drop_zero_area=True)
    return v, f


def decimate(vertices, faces, n_faces):
    """Midpoint subdivision then quadric decimation to ``n_faces`` triangles; cleaned ``(v, f)``."""
    import igl  # optional (pip install libigl): imported where it is called

    v, f = igl.upsample(np.asarray(vertices, np.float64), np.asarray(faces, np.int64))
    out = igl.qslim(v, np.asfortranarray(f, dtype=np.int32), int(n_faces))
    v, f, _ = meshgeo.clean_mesh(np.asarray(out[0]), np.asarray(out[1], np.int64))
    return v, f


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("faust", type=Path, help="folder of tr_reg_000 ... tr_reg_099 (.off/.ply)")
    parser.add_argument("out", type=Path, help="output folder (created; not inside the repository)")
    parser.add_argument("--factors", default="1.6,0.9",
                        help="target edge lengths as multiples of the mean edge length "
                             "(default 1.6,0.9)")
    parser.add_argument("--qslim", default="9000",
                        help="face counts for subdivision + quadric decimation "
                             "(default 9000; '' for none)")
    parser.add_argument("--poses", choices=("diagonal", "all"), default="diagonal")
    parser.add_argument("--iterations", type=int, default=10)
    args = parser.parse_args(argv)
    repo = Path(__file__).resolve().parents[1]
    out = args.out.expanduser().resolve()
    if out == repo or repo in out.parents:
        parser.error(f"{out} is inside the repository {repo}; write the data elsewhere (e.g. /tmp)")
    try:
        factors = [float(x) for x in args.factors.split(",") if x.strip()]
    except ValueError:
        parser.error(f"--factors must be comma-separated numbers; got {args.factors!r}")
    if not factors or min(factors) <= 0:
        parser.error(f"--factors must be positive numbers; got {args.factors!r}")
    try:
        face_counts = [int(x) for x in args.qslim.split(",") if x.strip()]
    except ValueError:
        parser.error(f"--qslim must be comma-separated integers; got {args.qslim!r}")
    jobs = [("botsch", factor, f"h{factor:g}") for factor in factors]
    jobs += [("qslim", count, f"q{count}") for count in face_counts]
    indices = [11 * s for s in range(10)] if args.poses == "diagonal" else list(range(100))

    rows = []
    for index in indices:
        source = next((args.faust / f"tr_reg_{index:03d}{ext}" for ext in (".off", ".ply")
                       if (args.faust / f"tr_reg_{index:03d}{ext}").is_file()), None)
        if source is None:
            parser.error(f"{args.faust}/tr_reg_{index:03d}.off (or .ply) does not exist")
        v0, f0 = meshgeo.read_mesh(source)
        for method, parameter, folder in jobs:
            if method == "botsch":
                v, f = remesh(v0, f0, parameter, iterations=args.iterations)
            else:
                v, f = decimate(v0, f0, parameter)
            if not (meshgeo.is_manifold(f) and meshgeo.is_watertight(f)):
                print(f"warning: {source.name} by {method} {parameter} is not a closed manifold",
                      file=sys.stderr)
            target = out / folder / f"tr_reg_{index:03d}.ply"
            meshgeo.write_mesh(target, v, f)
            rows.append({"file": str(target.relative_to(out)), "source": source.name,
                         "method": method, "parameter": parameter, "vertices": len(v),
                         "faces": len(f)})
            print(f"{target}: {len(v)} vertices, {len(f)} faces", flush=True)
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "manifest.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
