"""Running the command's work: the parts in order with the progress line between them
(:func:`run_parts`), the checks of the output folder before any work (:func:`out_problem`), the
notice for ``--jobs`` beyond the cores, and ``eikgeo retrieve``. `eikgeo.cli` parses the
arguments and calls these."""

import os
import sys
import tempfile
import time
from pathlib import Path

from eikgeo.registry import BY_NAME
from eikgeo.report.build import run_part, write_report
from eikgeo.report.submission import write_submission
from eikgeo.runtime import engine
from eikgeo.runtime.cache import cache_location
from eikgeo.runtime.eta import RECORD_ENV, format_duration, overall_notices
from eikgeo.runtime.io import InputError
from eikgeo.runtime.warm_up import cold_kernels
from meshgeo import available_cores


def remove_empty_tree(root):
    """Remove ``root`` and the folders under it if they hold no file (a run that wrote nothing)."""
    root = Path(root)
    if not root.is_dir():
        return
    for folder in sorted((p for p in root.rglob("*") if p.is_dir()), key=lambda p: -len(p.parts)):
        try:
            folder.rmdir()
        except OSError:
            return
    try:
        root.rmdir()
    except OSError:
        pass


def out_problem(out_dir, names):
    """Why ``out_dir`` cannot take the outputs of the parts ``names`` (None if it can).

    It is created, then written (a probe file, removed at once), so a read-only folder is refused
    before any work; a part's folder that is a symbolic link would be written through, out of
    ``--out``, and is refused too.
    """
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".eikgeo-probe-", dir=out_dir)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        return f"cannot be written ({exc.strerror or exc})"
    root = out_dir.resolve()
    for name in names:
        folder = out_dir / name
        if folder.is_symlink():
            return (f"{folder} is a symbolic link (to {os.readlink(folder)}); outputs are never "
                    "written through a link out of --out: remove it")
        if folder.exists() and folder.resolve().parent != root:
            return f"{folder} leads outside --out (to {folder.resolve()})"
    return None


def warn_jobs(jobs):
    """One notice when ``--jobs`` asks for more workers than there are cores."""
    cores = available_cores()
    if jobs is not None and jobs > cores:
        print(f"eikgeo: warning: --jobs {jobs} is more than the {cores} cores of this machine; "
              "workers beyond them share the cores and make the run slower, not faster (each pool "
              "starts at most one worker per task)", file=sys.stderr)


def retrieve(args):
    """``eikgeo retrieve``: `eikgeo.parts.retrieve.run` with the given options; failures named."""
    retrieval = BY_NAME["retrieve"].load()
    given = {o.name: getattr(args, o.name) for o in retrieval.OPTIONS if hasattr(args, o.name)}
    if args.quick:
        print("eikgeo retrieve: error: eikgeo retrieve does not take --quick", file=sys.stderr)
        return 2
    if "gallery" not in given:
        print("eikgeo retrieve: error: --gallery DIR is required", file=sys.stderr)
        return 2
    cache_dir = cache_location(args.cache_dir, no_cache=args.no_cache)
    try:
        summary = retrieval.run(args.out, cache_dir=cache_dir, progress=not args.no_progress,
                                n_jobs=args.jobs, **given)
    except (InputError, ValueError, ConnectionError, ImportError) as exc:
        print(f"eikgeo: {exc}", file=sys.stderr)
        return 2
    for failure in summary.get("failures", []):
        print(f"eikgeo retrieve: {failure}", file=sys.stderr)
    print(f"wrote {Path(args.out) / 'retrieval.json'}")
    return 1 if summary.get("failures") else 0


def _notice(line):
    """A line on stderr above the progress bars (tqdm.write keeps them whole)."""
    from tqdm.auto import tqdm

    tqdm.write(line, file=sys.stderr)


def run_parts(args, argv, names, given, out_dir, created, cache_dir, progress, eta):
    """Run the parts ``names`` in order and write the report; the exit status."""
    results, failed = {}, []
    clock = time.perf_counter()
    for k, name in enumerate(names, 1):
        if eta.cold and k > 1:  # the background warm-up may have compiled this part's kernels
            eta.warmed(name, cold_kernels())
        if len(names) > 1 and progress:
            left = eta.remaining()
            tail = "" if left is None else f", about {format_duration(left)} left"
            print(f"[{k}/{len(names)}] {name} ({format_duration(time.perf_counter() - clock)} "
                  f"elapsed{tail})", file=sys.stderr, flush=True)
        started = time.perf_counter()
        notices = overall_notices(eta, name, started, _notice if progress and len(names) > 1
                                  else lambda line: None)
        try:
            with engine.listen(notices):
                entry = run_part(name, out_dir, quick=args.quick, cache_dir=cache_dir,
                                 progress=progress, n_jobs=args.jobs, **given[name])
        except InputError as exc:
            print(f"eikgeo: {exc}", file=sys.stderr)
            if created and not results:
                remove_empty_tree(out_dir)
            return 2
        except KeyboardInterrupt:
            print("eikgeo: interrupted; results.json and report.html left unchanged",
                  file=sys.stderr)
            return 130
        eta.finished(name, time.perf_counter() - started)
        if entry["status"] == "failed":
            failed.append(name)
            if entry.get("note"):
                print(f"eikgeo: {name} failed: {entry['note']}", file=sys.stderr)
        if entry["status"] == "missing" and len(names) == 1:
            print(f"eikgeo: {name}: {entry['note']}", file=sys.stderr)
            return 2
        results[name] = entry
    total = time.perf_counter() - clock
    if os.environ.get(RECORD_ENV):
        eta.record(os.environ[RECORD_ENV], command=" ".join(["eikgeo", *argv]),
                   load_average=list(os.getloadavg()))
    meta = {"command": " ".join(["eikgeo", *argv]), "wall time": f"{total:.1f} s",
            "generated": time.strftime("%Y-%m-%d %H:%M:%S"),
            "cache": str(cache_dir) if cache_dir is not None else "none"}
    if getattr(args, "ids", None):
        meta["ids"] = list(args.ids)
    write_report(out_dir, results, merge=True, meta=meta)
    for name, entry in results.items():
        seconds = entry.get("seconds")
        print(f"{name:18s} {entry['status']:8s} {seconds if seconds is not None else '-':>8}")
    written = [out_dir / name for name in ("report.pdf", "report.html", "results.json")
               if (out_dir / name).is_file()]
    if getattr(args, "ids", None):
        try:
            written.extend(write_submission(out_dir, args.ids))
        except OSError as exc:
            print(f"eikgeo: the submission was not written: {exc}", file=sys.stderr)
            failed.append("submission")
    print(f"wrote {', '.join(str(path) for path in written)} in {total:.1f} s")
    return 1 if failed else 0
