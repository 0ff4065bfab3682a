"""Benchmarks of our solvers against the reference packages: ``python -m validation.bench SUITE``.

Each suite module exposes ``run(quick=False) -> dict``: it warms up the JIT, times ours and the
references alternately in one process, prints a table of medians and ratios, and returns the
numbers, which ``--json FILE`` writes out.
"""

SUITES = ("big", "big_march", "exact", "grid", "mesh", "robust", "spectral", "volume")
