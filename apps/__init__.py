"""Applications reproducing the course assignment, and the ``eikgeo`` command."""
