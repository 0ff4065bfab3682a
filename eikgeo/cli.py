"""The ``eikgeo`` command: parse the arguments and hand the work to `eikgeo.runtime.run`.

``eikgeo report --out DIR [--assets DIR] [--faust DIR] [--quick] [--jobs N]`` runs every part;
``eikgeo <part> --out DIR ...`` (``eikgeo list`` names the parts) runs one and merges it into
``DIR/results.json`` and ``DIR/report.html``.

Each subcommand has the common options (:func:`add_common_options`) and exactly the options its
part module declares in ``OPTIONS`` (`eikgeo.runtime.options.Option`), so an option a part does
not use is refused; ``report`` has the common options and every part option marked
``in_report``. A part option reaches the part's ``run`` only when the user gave it, so
``run``'s defaults hold otherwise.

Caches live outside ``--out``: ``--cache-dir DIR``, else ``$EIKGEO_CACHE``, else the platform's
user cache folder (``platformdirs.user_cache_dir("eikgeo")``); ``--no-cache`` uses none.
"""

import argparse
import json
import sys
import warnings
from pathlib import Path

from eikgeo import __version__
from eikgeo.registry import BY_NAME, all_parts, report_parts
from eikgeo.report.build import missing_inputs
from eikgeo.report.submission import check_id
from eikgeo.runtime.cache import (
    CACHE_ENV,
    cache_command,
    cache_location,
    default_cache_dir,
    tag_cache,
)
from eikgeo.runtime.eta import Eta, data_kind
from eikgeo.runtime.options import output_dir, positive_int
from eikgeo.runtime.run import out_problem, remove_empty_tree, retrieve, run_parts, warn_jobs
from eikgeo.runtime.warm_up import KernelWarmer, cold_kernels, idle_cores, warm_up_order
from meshgeo import as_cache_dir, resolve_n_jobs

#: Keyword names of the common options; a part option may not reuse one.
COMMON = ("out", "quick", "jobs", "no_progress", "cache_dir", "no_cache")


# --------------------------------------------------------------------------- parser
class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (what is wrong, where to look), exit 2."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _cache_path(text):
    try:
        return as_cache_dir(Path(text).expanduser(), "--cache-dir")
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc).replace("`--cache-dir` ", "")) from None


def _student_id(text):
    try:
        return check_id(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def add_common_options(parser):
    """The options every subcommand has."""
    parser.add_argument("--out", required=True, type=output_dir, metavar="DIR",
                        help="output folder (figures, results.json, report.html)")
    parser.add_argument("--quick", action="store_true",
                        help="small sizes for a fast end-to-end check (numbers are less accurate)")
    parser.add_argument("--jobs", type=positive_int, metavar="N",
                        help="worker threads/processes (default: all cores)")
    parser.add_argument("--no-progress", action="store_true", help="hide progress bars and notices")
    cache = parser.add_mutually_exclusive_group()
    cache.add_argument("--cache-dir", type=_cache_path, metavar="DIR",
                       help=f"cache folder (default: ${CACHE_ENV}, else "
                            f"{default_cache_dir()})")
    cache.add_argument("--no-cache", action="store_true", help="neither read nor write a cache")


def add_part_option(parser, option, owner):
    """``option`` as a ``--flag`` whose value is set only when given (``argparse.SUPPRESS``)."""
    if option.name in COMMON:
        raise ValueError(f"{owner}: option {option.flag} clashes with the common option "
                         "of that name")
    # argparse %-formats help strings, so a literal % must be doubled
    kwargs = {"type": option.type, "help": option.help.replace("%", "%%"),
              "default": argparse.SUPPRESS,
              "dest": option.name}
    if option.switch:
        kwargs = {"action": "store_true", "help": kwargs["help"], "default": argparse.SUPPRESS,
                  "dest": option.name}
    if option.metavar is not None and not option.switch:
        kwargs["metavar"] = option.metavar
    if option.repeat:
        kwargs["action"] = "append"
    parser.add_argument(option.flag, **kwargs)


def options_of(name):
    """The options of part ``name`` (none when its module is not available)."""
    return BY_NAME[name].options


def report_options():
    """Every part option with ``in_report``, once per name, in part order."""
    seen = {}
    for part in report_parts():
        for option in part.options:
            if option.in_report:
                seen.setdefault(option.name, option)
    return tuple(seen.values())


def build_parser(commands=None):
    """The ``eikgeo`` parser.

    Parameters
    ----------
    commands : iterable of str, optional
        Subcommands whose options to add (each needs its part module imported to read its
        ``OPTIONS``); default all. The others are still listed, with their common options.
    """
    commands = None if commands is None else set(commands)
    parser = Parser(prog="eikgeo", description="eikonal-geometry applications: "
                    "every part of the assignment, and one report",
                    epilog="'eikgeo COMMAND --help' lists a command's options. Caches: --cache-dir "
                           f"DIR, else ${CACHE_ENV}, else {default_cache_dir()}.")
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.add_parser("list", help="list the parts")
    add_cache_command(sub)
    report = sub.add_parser("report", help="run every part and write the report",
                            description="Run every part and write results.json and report.html.")
    add_common_options(report)
    report.add_argument("--id", action="append", type=_student_id, dest="ids", metavar="ID",
                        help="student id (digits; twice for a pair): also write "
                             "HW3_ID_Solution.pdf and the submission HW3_ID.zip into --out")
    if commands is None or "report" in commands:
        for option in report_options():
            add_part_option(report, option, "eikgeo report")
    for part in all_parts():
        items = f" (assignment item {', '.join(part.items)})." if part.items else "."
        if not part.in_report:  # a tool of its own: what it writes
            items = "; writes DIR/retrieval.json." if part.name == "retrieve" else items
        p = sub.add_parser(part.name, help=part.help, description=part.help + items)
        add_common_options(p)
        if commands is None or part.name in commands:
            for option in part.options:
                add_part_option(p, option, part.module)
    return parser


def add_cache_command(sub):
    """``eikgeo cache --info | --clear [--cache-dir DIR]``: what the cache holds, or empty it."""
    p = sub.add_parser("cache", help="where the cache is, its size per part; or clear it",
                       description="Show where the cache folder is and what it holds per part "
                                   "(--info, the default), or remove its files (--clear).")
    what = p.add_mutually_exclusive_group()
    what.add_argument("--info", action="store_true", help="the folder and its size per part")
    what.add_argument("--clear", action="store_true",
                      help="remove the cache files (they are recomputed when needed)")
    p.add_argument("--cache-dir", type=_cache_path, metavar="DIR",
                   help=f"cache folder (default: ${CACHE_ENV}, else {default_cache_dir()})")


# --------------------------------------------------------------------------- main
def _command_of(argv):
    """The subcommand named by ``argv`` (its first word), or None."""
    return argv[0] if argv and argv[0] in {"report", "list", "cache", *BY_NAME} else None


def main(argv=None):
    """Run the ``eikgeo`` command; return its exit status (0 ok, 1 a part failed, 2 bad input,
    130 interrupted)."""
    shown = warnings.showwarning
    warnings.showwarning = _show_warning
    try:
        return _main(sys.argv[1:] if argv is None else list(argv))
    except KeyboardInterrupt:  # before the first part or after the last (run_parts says its own)
        print("eikgeo: interrupted", file=sys.stderr)
        return 130
    finally:
        warnings.showwarning = shown


def _show_warning(message, category, filename, lineno, file=None, line=None):
    """A warning as the command's other messages read (``eikgeo: MeshWarning: ...``), without
    Python's file, line number and source line, which name our code, not the user's input."""
    kind = "warning" if category is UserWarning else category.__name__
    try:
        print(f"eikgeo: {kind}: {message}", file=sys.stderr if file is None else file)
    except OSError:  # a closed stream: as warnings' own writer, say nothing
        pass


def _main(argv):
    command = _command_of(argv)
    parser = build_parser(() if command is None else (command,))
    if not argv:
        parser.print_usage(sys.stderr)
        print("eikgeo: error: a command is required (eikgeo list names the parts)", file=sys.stderr)
        return 2
    args, extra = parser.parse_known_args(argv)
    if extra:
        unknown = " ".join(extra)
        if args.command in (None, "list"):
            parser.error(f"unrecognized arguments: {unknown}")
        print(f"eikgeo {args.command}: error: eikgeo {args.command} does not take {unknown} "
              f"(see eikgeo {args.command} --help)", file=sys.stderr)
        return 2
    if len(getattr(args, "ids", None) or ()) > 2:
        parser.error("--id: give one student id, or two for a pair")
    if args.command == "retrieve":
        status = retrieve(args)
        if status != 2:  # retrieval.json written by this run
            print_retrieval_methods(Path(args.out) / "retrieval.json")
        return status
    if args.command == "cache":
        return cache_command(cache_location(args.cache_dir), clear=args.clear,
                             named=args.cache_dir is not None)
    if args.command == "list":
        for part in all_parts():
            print(f"{part.name:18s} {part.help}")
        return 0

    names = [part.name for part in report_parts()] if args.command == "report" else [args.command]
    given = {}
    for name in names:
        options = options_of(name)
        if args.command == "report":
            options = [o for o in options if o.in_report]
        given[name] = {o.name: getattr(args, o.name) for o in options if hasattr(args, o.name)}
    missing = [line for name in names for line in missing_inputs(name, given[name])]
    if missing:  # say every missing input at once, before any work
        for line in dict.fromkeys(missing):
            print(f"eikgeo: {line}", file=sys.stderr)
        return 2
    out_dir = args.out
    if out_dir.exists() and not out_dir.is_dir():
        print(f"eikgeo: error: --out {out_dir} exists and is not a directory", file=sys.stderr)
        return 2
    created = not out_dir.exists()
    problem = out_problem(out_dir, names)
    if problem:
        print(f"eikgeo: error: --out {out_dir}: {problem}", file=sys.stderr)
        if created:
            remove_empty_tree(out_dir)
        return 2
    warn_jobs(args.jobs)
    cache_dir = cache_location(args.cache_dir, no_cache=args.no_cache)
    if cache_dir is not None:
        try:
            tag_cache(cache_dir)
        except OSError as exc:
            print(f"eikgeo: error: cache folder {cache_dir} cannot be created ({exc}); "
                  f"use --cache-dir DIR or --no-cache", file=sys.stderr)
            return 2
    progress = not args.no_progress
    cold = cold_kernels()
    if cold and progress:
        print("eikgeo: compiling the numerical kernels (first run only, about a minute)",
              file=sys.stderr, flush=True)
    eta = Eta(names, {n: data_kind(args.quick, given[n]) for n in names}, cold=cold)

    # with kernels to compile, a background process compiles those the later parts need (and the
    # first part's later ones) while the first part compiles and runs: numba's on-disk cache
    # hands them over, so on 2 cores most compilation is off the path to the first results. Only
    # with a core to spare: not with --jobs 1 or a single core (the run keeps to one core), nor
    # when other work keeps the cores busy (it would only compete with the run).
    warm = cold and resolve_n_jobs(args.jobs) > 1 and idle_cores() >= 1
    warmer = KernelWarmer(warm_up_order([BY_NAME[n] for n in names]) if warm else ())
    with warmer:
        status = run_parts(args, argv, names, given, out_dir, created, cache_dir, progress, eta)
    print_methods(out_dir, [n for n in names if {"mesh", "meshes"} & set(given[n])])
    return status


def print_retrieval_methods(path):
    """The Laplacian of each file of ``eikgeo retrieve`` (from ``retrieval.json``)."""
    try:
        laplacians = json.loads(Path(path).read_text()).get("laplacians", {})
    except (OSError, ValueError):
        return
    for file, label in laplacians.items():
        print(f"retrieve: {file}: {label}")


def print_methods(out_dir, names):
    """After a run on the user's meshes or clouds: the Laplacian and geodesic method each input
    was served by, one line each, from ``results.json``."""
    from eikgeo.parts.shared.datasets import method_lines

    path = Path(out_dir) / "results.json"
    if not names or not path.is_file():
        return
    try:
        results = json.loads(path.read_text())
    except (OSError, ValueError):
        return
    for name in names:
        numbers = (results.get(name) or {}).get("numbers") or {}
        for line in method_lines(numbers):
            print(f"{name}: {line}")


if __name__ == "__main__":
    sys.exit(main())
