import argparse
import importlib
import json
import os
import platform
import sys
import time

from . import SUITES


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m validation.bench", description=__doc__)
    parser.add_argument("suite", choices=SUITES)
    parser.add_argument("--json", metavar="FILE", help="write the measured numbers to FILE")
    parser.add_argument("--quick", action="store_true", help="small sizes and few repeats")
    args = parser.parse_args(argv)
    module = importlib.import_module(f"{__package__}.{args.suite}")
    results = module.run(quick=args.quick)
    if args.json:
        payload = {
            "suite": args.suite,
            "quick": bool(args.quick),
            "when": time.strftime("%Y-%m-%dT%H:%M:%S"),
            "machine": {"cpus": os.cpu_count(), "python": platform.python_version()},
            "results": results,
        }
        tmp = args.json + ".tmp"
        with open(tmp, "w") as fh:
            json.dump(payload, fh, indent=2)
        os.replace(tmp, args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
