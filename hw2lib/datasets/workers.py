"""The dataset renderers' worker processes: how many, and a pool that maps in order.

Every renderer plans its scenes up front and seeds each by its own index, so the bytes do not depend
on the number of workers; a pool only makes them sooner.
"""

import contextlib
import multiprocessing
import os


def default_workers() -> int:
    """Rendering processes: HW2_WORKERS, else 2 when the machine has 2 or more cores."""
    value = os.environ.get("HW2_WORKERS", "")
    if value:
        if not value.isdigit() or int(value) < 1:
            raise ValueError(f"HW2_WORKERS={value!r}: expected a positive integer")
        return int(value)
    return min(2, os.cpu_count() or 1)


@contextlib.contextmanager
def worker_pool(workers: int | None = None):
    """A function `ordered_map(func, jobs)` (an iterator of results in job order) over `workers` spawned
    processes (default `default_workers()`; 1: in this process). The pool is ended on the way out."""
    workers = default_workers() if workers is None else workers
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers {workers!r}: expected at least 1")
    if workers == 1:
        yield map
        return
    pool = multiprocessing.get_context("spawn").Pool(workers)
    try:
        yield pool.imap
    finally:
        pool.terminate()
        pool.join()
