"""Atomic output: write to a temporary file beside the target, rename into place on success.

A failed or interrupted run leaves no partial file and never replaces a good file with a bad one.
"""

from __future__ import annotations

import contextlib
import os
import tempfile

from tinfit.errors import TinfitError


@contextlib.contextmanager
def atomic_write(path, mode: str = "wb"):
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise TinfitError(f"{path}: output directory {folder} does not exist")
    try:
        fd, tmp = tempfile.mkstemp(prefix=".tinfit-", suffix=".part", dir=folder)
    except OSError as exc:
        raise TinfitError(f"{path}: cannot write ({exc.strerror})") from None
    try:
        with os.fdopen(fd, mode) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


@contextlib.contextmanager
def atomic_write_all(paths, mode: str = "wb"):
    """Files that belong together (a mesh and its sidecars), each written to a temporary name
    and renamed into place only once all are written, the first path last: the mesh appears
    only with its sidecars, and a failure leaves none of them (nor replaces a good set)."""
    paths = [os.fspath(p) for p in paths]
    with contextlib.ExitStack() as stack:
        files = [stack.enter_context(_staged(p, mode)) for p in paths]
        yield [f for f, _ in files]
        staged = [(tmp, path) for (_, tmp), path in zip(files, paths)]
    try:
        for tmp, path in staged[1:] + staged[:1]:
            os.replace(tmp, path)
    except BaseException:
        for tmp, _ in staged:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
        raise


@contextlib.contextmanager
def _staged(path: str, mode: str):
    """A temporary file beside ``path``, flushed and closed on success, removed on failure
    (the caller renames it)."""
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise TinfitError(f"{path}: output directory {folder} does not exist")
    try:
        fd, tmp = tempfile.mkstemp(prefix=".tinfit-", suffix=".part", dir=folder)
    except OSError as exc:
        raise TinfitError(f"{path}: cannot write ({exc.strerror})") from None
    try:
        with os.fdopen(fd, mode) as f:
            yield f, tmp
            f.flush()
            os.fsync(f.fileno())
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
