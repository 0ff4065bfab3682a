"""The ``n_jobs`` option of the spectral solvers, with ``workers`` as its deprecated alias."""

import warnings

from meshgeo import resolve_n_jobs

# the default of the deprecated `workers` keyword: "not given"
UNSET = object()


def resolve_jobs(n_jobs, workers=UNSET, *, stacklevel=3):
    """Threads for ``n_jobs`` (``None`` or ``-1``: every core); ``workers``, if given, is the old
    name of the same option (a DeprecationWarning, removed in the next release).

    Raises
    ------
    TypeError
        Both ``n_jobs`` and ``workers`` given, or a non-integer value.
    ValueError
        A value that is 0 or below -1.
    """
    if workers is UNSET:
        return resolve_n_jobs(n_jobs)
    warnings.warn("`workers` is deprecated and will be removed in the next release; use `n_jobs` "
                  "(None or -1 = all cores)", DeprecationWarning, stacklevel=stacklevel)
    if n_jobs is not None:
        raise TypeError("give `n_jobs` only (`workers` is its deprecated alias), not both")
    return resolve_n_jobs(workers, name="workers")
