"""Many marches on one mesh: rows of a distance matrix spread over threads, interruptible; the
memory check done before a matrix is allocated; a matrix streamed to a file, resumable (private
helpers of ``fmm.MeshMarcher.distances``).
"""

import os
import shutil
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait
from pathlib import Path

import numpy as np

from meshgeo import Progress, load_arrays, save_arrays

#: Chunks queued per worker thread: enough to keep every thread busy, few enough that an
#: interrupt leaves little queued work behind.
_IN_FLIGHT_PER_WORKER = 2


def available_memory():
    """Bytes of memory available to a new allocation (``MemAvailable`` of ``/proc/meminfo``), or
    ``None`` where the platform does not tell."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def check_memory(shape, dtype=np.float64):
    """Raise ``ValueError`` when an array of ``shape`` and ``dtype`` cannot fit in the available
    memory (:func:`available_memory`; nothing is checked when that is unknown)."""
    dtype = np.dtype(dtype)
    needed = int(np.prod(shape, dtype=object)) * dtype.itemsize
    available = available_memory()
    if available is not None and needed > available:
        rows = max(1, available // max(1, shape[1] * dtype.itemsize))
        raise ValueError(
            f"the {shape[0]} x {shape[1]} {dtype} distance matrix needs {needed} bytes "
            f"({needed / 2**30:.3g} GiB) but only {available} bytes ({available / 2**30:.3g} GiB) "
            f"of memory are available; pass fewer `sources` (about {rows} rows fit, in batches), "
            "dtype=np.float32, or out=PATH to stream the matrix to a file"
        )


def run_rows(march_block, k, workers, *, progress=False, callback=None, desc=None, on_done=None):
    """Call ``march_block(a, b, stop)`` for consecutive row blocks ``[a, b)`` covering ``0 .. k``,
    on ``workers`` threads.

    ``march_block`` fills its rows and returns; ``stop`` is a one-element bool array that it must
    check between rows (set on an interrupt, an error or an exception of ``callback``). At most
    ``2 * workers`` blocks are queued at a time, and the calling thread waits in a loop that
    signals reach, so Ctrl-C stops the work after the marches under way (one per thread).
    Progress counts rows; ``on_done(a, b)``, if given, runs in the calling thread after each block.
    """
    # Enough blocks for load balance and a lively progress bar, few enough to keep overhead low.
    chunk = int(max(1, min(64, -(-k // (8 * workers)))))
    starts = iter(range(0, k, chunk))
    stop = np.zeros(1, np.bool_)
    with Progress(k, progress=progress, callback=callback, desc=desc) as bar, \
            ThreadPoolExecutor(max_workers=workers) as pool:
        pending = {}

        def submit():
            a = next(starts, None)
            if a is not None:
                b = min(a + chunk, k)
                pending[pool.submit(march_block, a, b, stop)] = (a, b)

        try:
            for _ in range(_IN_FLIGHT_PER_WORKER * workers):
                submit()
            while pending:
                done, _ = wait(pending, timeout=0.2, return_when=FIRST_COMPLETED)
                for future in done:
                    a, b = pending.pop(future)
                    future.result()
                    if on_done is not None:
                        on_done(a, b)
                    bar.advance(b - a)
                    submit()
        except BaseException:
            stop[0] = True  # the running marches return after their current row
            for future in pending:
                future.cancel()
            raise


class MatrixFile:
    """A distance matrix streamed to a ``.npy`` file, with the rows done kept beside it.

    ``PATH.progress.npz`` (a checksummed :func:`meshgeo.save_arrays` store) holds the content key
    of the computation, one flag a row, and whether the matrix is complete. A file that exists
    without a matching record is not ours and is refused; a record of this computation resumes.
    """

    _STORE_KEY = "fmm-geodesic-matrix-progress"

    def __init__(self, path, shape, dtype, inputs_key):
        if not isinstance(path, (str, os.PathLike)):
            raise TypeError(f"`out` must be a path (str or os.PathLike); got {type(path).__name__}")
        path = Path(path)
        if path.suffix != ".npy":
            raise ValueError(f"`out` must name a .npy file; got {str(path)!r}")
        if path.exists() and not path.is_file():
            raise ValueError(f"`out` {path} exists and is not a file")
        self.path, self.shape, self.dtype, self.key = path, tuple(shape), np.dtype(dtype), inputs_key
        self.record = path.with_name(path.name + ".progress.npz")
        state = load_arrays(self.record, self._STORE_KEY) if self.record.exists() else None
        mine = state is not None and str(state["inputs"]) == inputs_key
        if path.exists():
            if not mine:
                raise ValueError(f"`out` {path} exists and is not a result of this computation "
                                 f"(no matching {self.record.name}); remove it or choose another path")
            self.matrix = np.lib.format.open_memmap(path, mode="r+")
            if self.matrix.shape != self.shape or self.matrix.dtype != self.dtype:
                raise ValueError(f"`out` {path} holds a {self.matrix.dtype} array of shape "
                                 f"{self.matrix.shape}, not {self.dtype} {self.shape}; remove it")
            self.done = np.array(state["done"], np.bool_)
            self.complete = bool(state["complete"])
        else:
            needed = int(np.prod(self.shape, dtype=object)) * self.dtype.itemsize
            path.parent.mkdir(parents=True, exist_ok=True)
            free = shutil.disk_usage(path.parent).free
            if needed > free:
                raise ValueError(f"`out`: the {self.shape[0]} x {self.shape[1]} {self.dtype} matrix needs "
                                 f"{needed} bytes but {path.parent} has {free} bytes free")
            # Rows are written whole by the marches: no need to fill the file first.
            self.matrix = np.lib.format.open_memmap(path, mode="w+", dtype=self.dtype, shape=self.shape)
            self.done = np.zeros(self.shape[0], np.bool_)
            self.complete = False
            self._save()

    def _save(self):
        save_arrays(self.record, self._STORE_KEY, inputs=np.array(self.key), done=self.done,
                    complete=np.array(self.complete))

    def mark_done(self, rows):
        """Record ``rows`` as written (after flushing them to the file)."""
        self.matrix.flush()
        self.done[rows] = True
        self._save()

    def finish(self):
        """Flush, record the matrix complete, and return it opened read-only."""
        self.matrix.flush()
        self.complete = True
        self._save()
        del self.matrix
        return np.load(self.path, mmap_mode="r")
