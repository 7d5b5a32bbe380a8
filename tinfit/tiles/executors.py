"""Where batch tasks run: a local process pool by default, a Dask cluster on request.

Both expose ``map_unordered(fn, items)``, yielding each result as it completes (as often as a
run needs: a two-phase run maps twice), and ``close()`` (or use them as context managers). Results do not
depend on the executor: every task is deterministic, so tiles are byte-identical whatever the
worker count or cluster.

Stopping: SIGTERM (and SIGHUP) raise ``Terminated`` — a ``KeyboardInterrupt`` — in the main
thread as Ctrl-C raises ``KeyboardInterrupt`` (``raise_on_termination``), so that the same
clean-up runs (temporary files removed, the manifest as the last finished task left it). The
local pool's workers ignore Ctrl-C: the parent decides. When the parent stops — by an exception,
Ctrl-C, or being killed outright — its workers get SIGTERM (from the parent's ``close``, or from
the kernel: ``PR_SET_PDEATHSIG`` on Linux, a watchdog thread elsewhere), abandon their task
(a running fit is cancelled within a step), remove their temporary files and exit.
"""

from __future__ import annotations

import os
import signal
import sys
import threading

from tinfit.errors import InternalError, TinfitError
from tinfit.validate import positive_int

# Seconds a stopping worker gets to clean up before it is killed.
STOP_GRACE = 5.0


class Terminated(KeyboardInterrupt):
    """SIGTERM or SIGHUP arrived: stop as for Ctrl-C (exit status 128 + the signal)."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def _raise_terminated(signum, frame):
    raise Terminated(signum)


def raise_on_termination() -> None:
    """Makes SIGTERM and SIGHUP raise ``Terminated`` in the main thread (a no-op elsewhere)."""
    if threading.current_thread() is not threading.main_thread():
        return
    for name in ("SIGTERM", "SIGHUP"):
        if hasattr(signal, name):
            signal.signal(getattr(signal, name), _raise_terminated)


# --- the local pool's workers ------------------------------------------------------------

_busy = False  # a worker is running a task (else a SIGTERM just ends it)


def _worker_started(parent_pid: int) -> None:
    """Initializer of every pool worker: dies with its parent, stops cleanly on SIGTERM."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C reaches the whole process group: the parent decides
    signal.signal(signal.SIGTERM, _worker_terminated)
    if not _parent_death_signal(signal.SIGTERM):
        threading.Thread(target=_watch_parent, args=(parent_pid,), name="tinfit-watchdog", daemon=True).start()
    if os.getppid() != parent_pid:  # the parent died before we could ask to follow it
        os._exit(128 + signal.SIGTERM)


def _parent_death_signal(signum: int) -> bool:
    """Asks the Linux kernel to send ``signum`` when the parent dies; False where it cannot."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        PR_SET_PDEATHSIG = 1
        return libc.prctl(PR_SET_PDEATHSIG, signum, 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def _watch_parent(parent_pid: int) -> None:
    import time

    while os.getppid() == parent_pid:
        time.sleep(0.5)
    os.kill(os.getpid(), signal.SIGTERM)


def _worker_terminated(signum, frame):
    if not _busy:
        os._exit(128 + signum)  # idle: nothing to clean up
    # Running a task: unwind it (its temporary files go), then exit (see _run_task); a task
    # that does not unwind in time is cut short.
    timer = threading.Timer(STOP_GRACE, os._exit, (128 + signum,))
    timer.daemon = True
    timer.start()
    raise Terminated(signum)


def _run_task(fn, item):
    """Runs one task in a pool worker; a worker told to stop exits once the task has unwound."""
    global _busy
    _busy = True
    try:
        return fn(item)
    except Terminated as stop:
        os._exit(128 + stop.signum)
    finally:
        _busy = False


class LocalExecutor:
    def __init__(self, workers: int | None = None):
        if workers is not None:
            positive_int("workers", workers)
        self.workers = workers or os.cpu_count() or 1
        self._pool = None

    def map_unordered(self, fn, items):
        items = list(items)
        if self.workers == 1 or len(items) <= 1:
            for it in items:
                yield fn(it)
            return
        from concurrent.futures import as_completed
        from concurrent.futures.process import BrokenProcessPool

        pool = self._get_pool(len(items))
        futures = [pool.submit(_run_task, fn, it) for it in items]
        for f in as_completed(futures):
            try:
                result = f.result()
            except BrokenProcessPool:
                raise InternalError("a worker process died (killed from outside, or out of memory)") from None
            yield result

    def _get_pool(self, tasks: int):
        """One pool for every map of a run (a two-phase run maps twice), of no more workers
        than the first map has tasks."""
        if self._pool is None:
            import multiprocessing
            from concurrent.futures import ProcessPoolExecutor

            # spawn: workers start clean (no inherited threads or locks from the parent).
            self._pool = ProcessPoolExecutor(
                max_workers=min(self.workers, tasks),
                mp_context=multiprocessing.get_context("spawn"),
                initializer=_worker_started,
                initargs=(os.getpid(),),
            )
        return self._pool

    def close(self, abort: bool = False) -> None:
        """Waits for the workers to finish; with ``abort`` (the run stopped early) tells them
        to stop now, and gives them STOP_GRACE seconds to clean up."""
        pool, self._pool = self._pool, None
        if pool is None:
            return
        if not abort:
            pool.shutdown(cancel_futures=True)
            return
        workers = list((getattr(pool, "_processes", None) or {}).values())
        for p in workers:
            if p.is_alive():
                p.terminate()
        pool.shutdown(wait=False, cancel_futures=True)
        for p in workers:
            p.join(STOP_GRACE)
            if p.is_alive():
                p.kill()
                p.join()

    def __enter__(self):
        return self

    def __exit__(self, exc_type, *exc):
        self.close(abort=exc_type is not None)


class DaskExecutor:
    """Runs tasks on an existing Dask distributed scheduler (``tcp://HOST:PORT``)."""

    def __init__(self, address: str, timeout: float = 5.0):
        try:
            from distributed import Client
        except ImportError:
            raise TinfitError("scheduler: a Dask cluster needs Dask: pip install 'dask[distributed]'") from None
        try:
            self.client = Client(address, timeout=timeout)
        except (OSError, TimeoutError, ValueError, TypeError) as exc:
            raise TinfitError(f"scheduler: cannot reach {address} within {timeout:g} s ({type(exc).__name__})") from None

    def map_unordered(self, fn, items):
        from distributed import as_completed

        futures = self.client.map(fn, list(items), pure=False)
        for f in as_completed(futures):
            yield f.result()

    def close(self, abort: bool = False) -> None:
        # Closing the client releases its futures: the scheduler drops the tasks not yet run.
        self.client.close()

    def __enter__(self):
        return self

    def __exit__(self, exc_type, *exc):
        self.close(abort=exc_type is not None)


def make_executor(workers=None, scheduler=None):
    return DaskExecutor(scheduler) if scheduler else LocalExecutor(workers)
