"""Applications reproducing the course assignment, and the ``eikgeo`` command."""

from apps._io import InputError

__all__ = ["InputError"]
