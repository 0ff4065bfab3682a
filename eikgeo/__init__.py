"""Applications reproducing the course assignment, and the ``eikgeo`` command."""

from eikgeo._io import InputError

__all__ = ["InputError"]
