"""The ``eikgeo`` command."""

import argparse
import sys

PARTS = ("maze", "pool", "segment", "mds", "fps", "spectral", "classify", "scale-invariance")


def main(argv=None):
    parser = argparse.ArgumentParser(prog="eikgeo", description="eikonal-geometry applications")
    sub = parser.add_subparsers(dest="command")
    sub.add_parser("list", help="list the available parts")
    args = parser.parse_args(argv)
    if args.command in (None, "list"):
        print("parts:", ", ".join(PARTS))
        return 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
