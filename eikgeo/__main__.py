"""``python -m eikgeo``: the ``eikgeo`` command."""

import sys

from eikgeo.cli import main

sys.exit(main())
