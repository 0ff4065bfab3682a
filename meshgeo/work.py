"""One vocabulary for long-running work: ``n_jobs``, ``progress``/``callback`` and ``cache_dir``.

Every long call of the project (geodesic matrices, spectra, sampling, per-mesh jobs) takes the same
three options and resolves them here:

- ``n_jobs``: ``None`` or ``-1`` = every core, else a positive integer;
- ``progress=True`` shows a tqdm bar, ``callback(done, total)`` receives the same counts;
- ``cache_dir``: a directory (created on first write) of checksummed array stores;

and says, before a large allocation, whether it fits (:func:`available_memory`,
:func:`check_memory`: one reading of the free memory for the whole project).
"""

import numbers
import os
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

from threadpoolctl import threadpool_limits

from ._typing import PathLike


def available_cores() -> int:
    """Cores this process may run on (its CPU affinity where the platform tells it)."""
    try:
        return len(os.sched_getaffinity(0)) or 1
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def available_memory() -> int | None:
    """Bytes of memory a new allocation can get now, or ``None`` where the platform does not say.

    Linux: ``MemAvailable`` of ``/proc/meminfo`` (free memory plus the page cache the kernel can
    drop); elsewhere the free physical pages (``sysconf``).

    Returns
    -------
    available : int or None
    """
    try:
        with open("/proc/meminfo", "rb") as meminfo:
            for line in meminfo:
                if line.startswith(b"MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, OSError, ValueError):
        return None


def format_bytes(n_bytes: int) -> str:
    """``n_bytes`` in the largest binary unit that keeps a number >= 1: ``'3.1 GiB'``."""
    value = float(n_bytes)
    for unit in ("B", "KiB", "MiB", "GiB"):
        if abs(value) < 1024.0:
            return f"{value:.3g} {unit}" if unit != "B" else f"{int(value)} B"
        value /= 1024.0
    return f"{value:.3g} TiB"


def check_memory(needed: int, what: str, *, error: type[Exception] = MemoryError) -> None:
    """Refuse, before allocating, work whose memory estimate exceeds the available memory.

    Parameters
    ----------
    needed : int
        Estimated peak bytes the work will allocate.
    what : str
        The work, named for the message: ``"fps on bunny.ply (655362 vertices)"``.
    error : exception class, optional
        Raised when it does not fit (default ``MemoryError``); the command line passes its own
        input error, so the message ends the run with exit status 2.

    Raises
    ------
    error
        One line: ``"<what> needs about 2.1 GiB of memory but 1.3 GiB are available; ..."``.
        Nothing is checked where :func:`available_memory` is ``None``.

    Examples
    --------
    >>> check_memory(1, "a tiny job")  # fits: nothing happens
    """
    available = available_memory()
    if available is not None and int(needed) > available:
        raise error(f"{what} needs about {format_bytes(int(needed))} of memory but only "
                    f"{format_bytes(available)} are available; free memory or use a smaller "
                    "mesh")


def resolve_n_jobs(n_jobs: int | None, name: str = "n_jobs", *, tasks: int | None = None) -> int:
    """Number of workers for ``n_jobs``: ``None`` or ``-1`` mean every available core.

    With ``tasks`` the number is at most ``tasks`` (and at least 1): a pool never starts a worker
    that would have nothing to do, whatever ``n_jobs`` asks for.

    Parameters
    ----------
    n_jobs : int or None
    name : str
        Argument name used in error messages.
    tasks : int, optional
        How many independent tasks the workers share; caps the result.

    Returns
    -------
    workers : int
        At least 1, at most ``tasks``.

    Raises
    ------
    TypeError
        ``n_jobs`` is not an integer or None.
    ValueError
        ``n_jobs`` is 0 or below -1.

    Examples
    --------
    >>> resolve_n_jobs(1)
    1
    >>> resolve_n_jobs(None) == available_cores()
    True
    >>> resolve_n_jobs(1000, tasks=3)
    3
    """
    cores = available_cores()
    if n_jobs is None or (n_jobs == -1 and not isinstance(n_jobs, bool)):
        workers = cores
    elif isinstance(n_jobs, bool) or not isinstance(n_jobs, numbers.Integral):
        raise TypeError(f"`{name}` must be an integer or None; got {type(n_jobs).__name__}")
    elif n_jobs < 1:
        raise ValueError(f"`{name}` must be >= 1, or -1 / None for all {cores} cores; got {n_jobs}")
    else:
        workers = int(n_jobs)
    if tasks is not None:
        workers = min(workers, max(1, int(tasks)))
    return workers


def as_cache_dir(cache_dir: PathLike | None, name: str = "cache_dir") -> Path | None:
    """Validate a cache directory argument; ``None`` (no cache) passes through.

    The directory need not exist yet (it is created on first write), but the path must not be an
    existing file.

    Parameters
    ----------
    cache_dir : str, os.PathLike or None
    name : str
        Argument name used in error messages.

    Returns
    -------
    directory : pathlib.Path or None

    Raises
    ------
    TypeError
        Not a path.
    ValueError
        The path exists and is not a directory.
    """
    if cache_dir is None:
        return None
    if not isinstance(cache_dir, (str, os.PathLike)):
        raise TypeError(f"`{name}` must be a path (str or os.PathLike); "
                        f"got {type(cache_dir).__name__}")
    directory = Path(cache_dir)
    if directory.exists() and not directory.is_dir():
        raise ValueError(f"`{name}` {directory} exists and is not a directory")
    return directory


class Progress:
    """Counts finished units of work for a tqdm bar (``progress=True``) and/or a ``callback``.

    Use as a context manager; ``advance(n)`` records ``n`` more units done and calls
    ``callback(done, total)``.

    Parameters
    ----------
    total : int
        Units of work in all.
    progress : bool
        Show a tqdm bar.
    callback : callable, optional
        ``callback(done, total)`` after each advance; an exception it raises stops the work.
    desc : str
        Label of the bar.
    """

    def __init__(self, total: int, *, progress: bool = False,
                 callback: Callable[[int, int], object] | None = None,
                 desc: str | None = None) -> None:
        if callback is not None and not callable(callback):
            raise TypeError(f"`callback` must be callable, called as callback(done, total); "
                            f"got {type(callback).__name__}")
        self.total = int(total)
        self.done = 0
        self._callback = callback
        self._bar = None
        if progress:
            from tqdm.auto import tqdm  # tqdm.auto picks the notebook widget at run time

            self._bar = tqdm(total=self.total, desc=desc, unit="it", leave=False)

    def advance(self, n: int = 1) -> None:
        self.done += n
        if self._bar is not None:
            self._bar.update(n)
        if self._callback is not None:
            self._callback(self.done, self.total)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


@contextmanager
def limited_threads(threads: int = 1) -> Iterator[None]:
    """Cap BLAS/OpenMP and numba threads in this process for the duration of the block.

    Workers of a process pool each run inside ``limited_threads(1)``, so ``n`` workers use ``n``
    cores: without the cap each worker's BLAS and numba would start a thread per core, and the
    oversubscribed threads (``n`` times as many as cores) spend their time waiting on each other.
    """
    import numba  # numba is heavy; only a worker that caps threads needs it

    previous = numba.get_num_threads()
    cores = numba.config.NUMBA_NUM_THREADS  # type: ignore[attr-defined]  # set at import
    numba.set_num_threads(max(1, min(int(threads), cores)))
    try:
        with threadpool_limits(limits=int(threads)):
            yield
    finally:
        numba.set_num_threads(previous)
