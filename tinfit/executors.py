"""Where batch tasks run: a local process pool by default, a Dask cluster on request.

Both expose ``map_unordered(fn, items)``, yielding each result as it completes (as often as a
run needs: a two-phase run maps twice), and ``close()`` (or use them as context managers). Results do not
depend on the executor: every task is deterministic, so tiles are byte-identical whatever the
worker count or cluster.
"""

from __future__ import annotations

import os

from tinfit.errors import TinfitError


class LocalExecutor:
    def __init__(self, workers: int | None = None):
        if workers is not None and (not isinstance(workers, int) or workers < 1):
            raise TinfitError(f"--workers: expected a positive integer, got {workers!r}")
        self.workers = workers or os.cpu_count() or 1
        self._pool = None

    def map_unordered(self, fn, items):
        items = list(items)
        if self.workers == 1 or len(items) <= 1:
            for it in items:
                yield fn(it)
            return
        from concurrent.futures import as_completed

        futures = [self._get_pool().submit(fn, it) for it in items]
        for f in as_completed(futures):
            yield f.result()

    def _get_pool(self):
        """One pool for every map of a run (a two-phase run maps twice)."""
        if self._pool is None:
            import multiprocessing
            from concurrent.futures import ProcessPoolExecutor

            # spawn: workers start clean (no inherited threads or locks from the parent).
            self._pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=multiprocessing.get_context("spawn"))
        return self._pool

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(cancel_futures=True)
            self._pool = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class DaskExecutor:
    """Runs tasks on an existing Dask distributed scheduler (``tcp://HOST:PORT``)."""

    def __init__(self, address: str, timeout: float = 5.0):
        try:
            from distributed import Client
        except ImportError:
            raise TinfitError("--scheduler needs Dask: pip install 'dask[distributed]'") from None
        try:
            self.client = Client(address, timeout=timeout)
        except (OSError, TimeoutError, ValueError) as exc:
            raise TinfitError(f"--scheduler: cannot reach {address} within {timeout:g} s ({type(exc).__name__})") from None

    def map_unordered(self, fn, items):
        from distributed import as_completed

        futures = self.client.map(fn, list(items), pure=False)
        for f in as_completed(futures):
            yield f.result()

    def close(self) -> None:
        self.client.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def make_executor(workers=None, scheduler=None):
    return DaskExecutor(scheduler) if scheduler else LocalExecutor(workers)
