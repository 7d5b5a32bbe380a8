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
