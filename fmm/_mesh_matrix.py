"""Many marches on one mesh: rows of a distance matrix spread over threads, interruptible; the
memory check done before a matrix is allocated (private helpers of ``fmm.MeshMarcher.distances``;
the streamed matrix is in ``fmm._matrix_journal``).
"""

from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait

import numpy as np

from meshgeo import Progress, work

#: Chunks queued per worker thread: enough to keep every thread busy, few enough that an
#: interrupt leaves little queued work behind.
_IN_FLIGHT_PER_WORKER = 2


def check_memory(shape, dtype=np.float64):
    """Raise ``ValueError`` when an array of ``shape`` and ``dtype`` cannot fit in the available
    memory (:func:`meshgeo.available_memory`; nothing is checked when that is unknown)."""
    dtype = np.dtype(dtype)
    needed = int(np.prod(shape, dtype=object)) * dtype.itemsize
    available = work.available_memory()
    if available is not None and needed > available:
        rows = max(1, available // max(1, shape[1] * dtype.itemsize))
        raise ValueError(
            f"the {shape[0]} x {shape[1]} {dtype} distance matrix needs {needed} bytes "
            f"({needed / 2**30:.3g} GiB) but only {available} bytes ({available / 2**30:.3g} GiB) "
            f"of memory are available; pass fewer `sources` (about {rows} rows fit, in batches), "
            "dtype=np.float32, or out=PATH to stream the matrix to a file"
        )


def run_rows(march_block, k, workers, *, progress=False, callback=None, desc=None, on_done=None,
             chunk=None):
    """Call ``march_block(a, b, stop)`` for consecutive row blocks ``[a, b)`` covering ``0 .. k``,
    on ``workers`` threads.

    ``march_block`` fills its rows and returns; ``stop`` is a one-element bool array that it must
    check between rows (set on an interrupt, an error or an exception of ``callback``). At most
    ``2 * workers`` blocks are queued at a time, and the calling thread waits in a loop that
    signals reach, so Ctrl-C stops the work after the marches under way (one per thread).
    Progress counts rows; ``on_done(a, b)``, if given, runs in the calling thread after each block.
    ``chunk`` fixes the rows a block (a streamed matrix's file blocks); by default it is chosen
    from ``k`` and ``workers``.
    """
    if chunk is None:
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
