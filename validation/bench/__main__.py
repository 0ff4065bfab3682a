"""``python -m validation.bench SUITE [--quick] [--json FILE]``: run one benchmark suite.

Each suite times ours and its reference alternately in this process after a warm-up (see
:mod:`validation.bench`); ``--json`` writes the results with the date, the core count and the
Python version and the one-minute load average at the start and the end (other work on the
cores slows the references too, but not equally), atomically, for :mod:`validation.bench.tables`.
"""

import argparse
import importlib
import json
import os
import platform
import sys
import time
from pathlib import Path

from meshgeo import atomic_write

from . import SUITES


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m validation.bench", description=__doc__)
    parser.add_argument("suite", choices=SUITES)
    parser.add_argument("--json", metavar="FILE", help="write the measured numbers to FILE")
    parser.add_argument("--quick", action="store_true", help="small sizes and few repeats")
    args = parser.parse_args(argv)
    module = importlib.import_module(f"{__package__}.{args.suite}")
    load_before = os.getloadavg()[0]
    results = module.run(quick=args.quick)
    load_after = os.getloadavg()[0]
    if args.json:
        payload = {
            "suite": args.suite,
            "quick": bool(args.quick),
            "when": time.strftime("%Y-%m-%dT%H:%M:%S"),
            "machine": {"cpus": os.cpu_count(), "python": platform.python_version(),
                        "load": [round(load_before, 2), round(load_after, 2)]},
            "results": results,
        }
        atomic_write(Path(args.json), lambda tmp: tmp.write_text(json.dumps(payload, indent=2),
                                                                 encoding="utf-8"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
