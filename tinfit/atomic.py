"""Atomic output: write to a temporary file beside the target, rename into place on success.

A failed or interrupted run leaves no partial file and never replaces a good file with a bad one.
The file gets the permissions ``open(path, "w")`` would have given it — 0666 less the umask for a
new file, the old file's own when it replaces one — not ``tempfile.mkstemp``'s 0600, which would
keep a web server from serving tiles.
"""

from __future__ import annotations

import contextlib
import os
import secrets
import stat

from tinfit.errors import TinfitError


@contextlib.contextmanager
def atomic_write(path, mode: str = "wb"):
    path = os.fspath(path)
    with _staged(path, mode) as (f, tmp):
        yield f
    try:
        os.replace(tmp, path)
    except BaseException as exc:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(exc, OSError):
            raise TinfitError(f"{path}: cannot write ({exc.strerror})") from None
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
    fd, tmp = _create_beside(path)
    try:
        with os.fdopen(fd, mode) as f:
            yield f, tmp
            f.flush()
            os.fsync(f.fileno())
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def _create_beside(path: str) -> tuple[int, str]:
    """A new empty file in ``path``'s folder, open for writing, with the permissions ``path``
    is to have. Created with mode 0666 so that the kernel applies the umask (and any default
    ACL of the folder) exactly as for ``open``; reading the umask instead would mean setting
    it, which is process-wide and races with other threads."""
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise TinfitError(f"{path}: output directory {folder} does not exist")
    try:
        keep = stat.S_IMODE(os.stat(path).st_mode) & 0o777  # replacing a file: keep its mode
    except OSError:
        keep = None
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_BINARY", 0)
    for _ in range(100):
        tmp = os.path.join(folder, f".tinfit-{secrets.token_hex(8)}.part")
        try:
            fd = os.open(tmp, flags, 0o666)
        except FileExistsError:
            continue
        except OSError as exc:
            raise TinfitError(f"{path}: cannot write ({exc.strerror})") from None
        if keep is not None:
            try:
                os.chmod(tmp, keep)
            except OSError:
                pass  # a file system without Unix modes: the file keeps what it was created with
        return fd, tmp
    raise TinfitError(f"{path}: cannot write (no free temporary name in {folder})")
