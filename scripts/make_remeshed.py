"""Remeshed FAUST queries for the retrieval study: other triangulations, other vertex counts.

For each chosen registration ``tr_reg_XYZ`` this writes ``OUT/h<factor>/tr_reg_XYZ.ply``, the
registration isotropically remeshed (Botsch & Kobbelt 2004, ``gpytoolbox.remesh_botsch``) to a
target edge length of ``factor`` times the registration's mean edge length, for each factor. The
file keeps the registration's name, so FAUST labels (subject ``XYZ // 10``) still apply, and the
triangulation shares nothing with the 6890-vertex registrations (new vertices, new connectivity).
Each output is cleaned (`meshgeo.clean_mesh`) and must be a closed manifold; a ``manifest.csv`` in
``OUT`` lists file, source, factor, vertex and face counts.

The data are written where the user says, never into the repository::

    python scripts/make_remeshed.py /work/shared/data/faust /tmp/remeshed            # defaults
    python scripts/make_remeshed.py FAUST_DIR OUT --factors 1.6,0.9 --poses diagonal

``--poses diagonal`` (default) takes pose ``s`` of subject ``s`` (registrations 0, 11, 22, ..., 99),
one pose of each subject in ten different poses; ``--poses all`` takes all 100. Needs
``gpytoolbox`` (``pip install gpytoolbox``). Deterministic: the same input gives the same files.
"""

import argparse
import csv
import sys
from pathlib import Path

import numpy as np


def remesh(vertices, faces, factor, *, iterations=10):
    """Isotropic remesh to edge length ``factor × mean edge length``; cleaned ``(v, f)``."""
    import gpytoolbox

    import meshgeo

    lengths = meshgeo.edge_lengths(vertices, faces)
    target = float(factor) * float(np.mean(lengths))
    v, f = gpytoolbox.remesh_botsch(np.asarray(vertices, np.float64), np.asarray(faces, np.int32),
                                    i=int(iterations), h=target, project=True)
    v, f, _ = meshgeo.clean_mesh(v, np.asarray(f, np.int64), drop_zero_area=True)
    return v, f


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("faust", type=Path, help="folder of tr_reg_000 ... tr_reg_099 (.off/.ply)")
    parser.add_argument("out", type=Path, help="output folder (created; not inside the repository)")
    parser.add_argument("--factors", default="1.6,0.9",
                        help="target edge lengths as multiples of the mean edge length (default 1.6,0.9)")
    parser.add_argument("--poses", choices=("diagonal", "all"), default="diagonal")
    parser.add_argument("--iterations", type=int, default=10)
    args = parser.parse_args(argv)

    import meshgeo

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
    indices = [11 * s for s in range(10)] if args.poses == "diagonal" else list(range(100))

    rows = []
    for index in indices:
        source = next((args.faust / f"tr_reg_{index:03d}{ext}" for ext in (".off", ".ply")
                       if (args.faust / f"tr_reg_{index:03d}{ext}").is_file()), None)
        if source is None:
            parser.error(f"{args.faust}/tr_reg_{index:03d}.off (or .ply) does not exist")
        v0, f0 = meshgeo.read_mesh(source)
        for factor in factors:
            v, f = remesh(v0, f0, factor, iterations=args.iterations)
            if not (meshgeo.is_manifold(f) and meshgeo.is_watertight(f)):
                print(f"warning: {source.name} at factor {factor} is not a closed manifold",
                      file=sys.stderr)
            folder = out / f"h{factor:g}"
            target = folder / f"tr_reg_{index:03d}.ply"
            meshgeo.write_mesh(target, v, f)
            rows.append({"file": str(target.relative_to(out)), "source": source.name,
                         "factor": factor, "vertices": len(v), "faces": len(f)})
            print(f"{target}: {len(v)} vertices, {len(f)} faces", flush=True)
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "manifest.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
