"""Atomic output: write to a temporary file beside the target, rename into place on success.

A failed or interrupted run leaves no partial file and never replaces a good file with a bad one.
The file gets the permissions ``open(path, "w")`` would have given it — 0666 less the umask for a
new file, the old file's own when it replaces one — not ``tempfile.mkstemp``'s 0600, which would
keep a web server from serving tiles.

Temporary files are named ``.tinfit-<random>.part`` and are locked (``flock``) by their writer
until they are renamed: an exception or a signal that Python sees (SIGINT, SIGTERM) removes
them, and what a killed process (SIGKILL) leaves is unlocked, so that the next run into the same
folder sweeps it (``sweep``) while the live files of a concurrent run are left alone.

``together()`` defers the renames of every atomic write inside it to its end, so that files that
belong together (a mesh and its report) appear together or not at all.
"""

from __future__ import annotations

import contextlib
import contextvars
import os
import secrets
import stat

from tinfit.errors import TinfitError

try:
    import fcntl
except ImportError:  # not POSIX: no locks, so no sweeping either (a live file looks stale)
    fcntl = None

TEMP_PREFIX = ".tinfit-"
TEMP_SUFFIX = ".part"

# The staged files of the innermost ``together()`` block, renamed when it ends.
_group: contextvars.ContextVar[list | None] = contextvars.ContextVar("tinfit_atomic_group", default=None)


@contextlib.contextmanager
def atomic_write(path, mode: str = "wb"):
    with atomic_write_all([path], mode) as (f,):
        yield f


@contextlib.contextmanager
def atomic_write_all(paths, mode: str = "wb"):
    """Files that belong together (a mesh and its sidecars), each written to a temporary name
    and renamed into place only once all are written, the first path last: the mesh appears
    only with its sidecars, and a failure leaves none of them (nor replaces a good set)."""
    paths = [os.fspath(p) for p in paths]
    staged: list[_Staged] = []
    try:
        for p in paths:
            staged.append(_Staged(p, mode))
        yield [s.file for s in staged]
        for s in staged:
            s.flush()
        group = _group.get()
        if group is not None:
            group.extend(staged)  # renamed (and closed) when the group ends
            staged = []
        else:
            _commit(staged)
    finally:
        _discard(staged)


@contextlib.contextmanager
def together():
    """Every atomic write inside this block is renamed into place when it ends, all of them,
    the first written last (a mesh, then its report: the mesh appears only with its report);
    an exception discards them all."""
    outer = _group.get()
    staged: list[_Staged] = []
    token = _group.set(staged)
    try:
        yield
        _group.reset(token)
        token = None
        if outer is not None:
            outer.extend(staged)
        else:
            _commit(staged)
        staged = []
    finally:
        if token is not None:
            _group.reset(token)
        _discard(staged)


def sweep(folder: str, *, recursive: bool = False) -> int:
    """Removes the temporary files in ``folder`` (and below it) that no live process holds:
    what a killed run left. Returns how many were removed."""
    if fcntl is None:
        return 0
    removed = 0
    for root, dirs, files in os.walk(folder) if recursive else [(folder, [], _names(folder))]:
        for name in files:
            if name.startswith(TEMP_PREFIX) and name.endswith(TEMP_SUFFIX):
                removed += _remove_if_stale(os.path.join(root, name))
    return removed


def _names(folder: str) -> list[str]:
    try:
        return os.listdir(folder)
    except OSError:
        return []


def _remove_if_stale(path: str) -> bool:
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_CLOEXEC", 0))
    except OSError:
        return False  # gone already (renamed or removed by its writer)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            return False  # its writer is alive
        try:
            if os.stat(path).st_ino != os.fstat(fd).st_ino:
                return False  # the name was reused meanwhile
            os.unlink(path)
        except OSError:
            return False
        return True
    finally:
        os.close(fd)


class _Staged:
    """A temporary file beside ``path``, created and locked, to be renamed onto ``path``."""

    def __init__(self, path: str, mode: str):
        self.path = path
        fd, self.tmp = _create_beside(path)
        self.file = os.fdopen(fd, mode)
        self.renamed = False

    def flush(self) -> None:
        try:
            self.file.flush()
            os.fsync(self.file.fileno())
        except OSError as exc:
            raise TinfitError(f"{self.path}: cannot write ({exc.strerror})") from None


def _commit(staged: list[_Staged]) -> None:
    """Renames the staged files into place, the first last; closes them (which unlocks them)."""
    for s in staged[1:] + staged[:1]:
        try:
            os.replace(s.tmp, s.path)
        except OSError as exc:
            raise TinfitError(f"{s.path}: cannot write ({exc.strerror})") from None
        s.renamed = True
    for s in staged:
        s.file.close()


def _discard(staged: list[_Staged]) -> None:
    """Closes the staged files and removes those not renamed into place."""
    for s in staged:
        if not s.renamed:
            with contextlib.suppress(OSError):
                os.unlink(s.tmp)
        with contextlib.suppress(OSError):
            s.file.close()


def _create_beside(path: str) -> tuple[int, str]:
    """A new empty file in ``path``'s folder, open for writing and locked, with the permissions
    ``path`` is to have. Created with mode 0666 so that the kernel applies the umask (and any
    default ACL of the folder) exactly as for ``open``; reading the umask instead would mean
    setting it, which is process-wide and races with other threads."""
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise TinfitError(f"{path}: output directory {folder} does not exist")
    try:
        keep = stat.S_IMODE(os.stat(path).st_mode) & 0o777  # replacing a file: keep its mode
    except OSError:
        keep = None
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_BINARY", 0)
    for _ in range(100):
        tmp = os.path.join(folder, f"{TEMP_PREFIX}{secrets.token_hex(8)}{TEMP_SUFFIX}")
        try:
            fd = os.open(tmp, flags, 0o666)
        except FileExistsError:
            continue
        except OSError as exc:
            raise TinfitError(f"{path}: cannot write ({exc.strerror})") from None
        if not _lock(fd):
            os.close(fd)  # a sweeper took it between our create and our lock: it removes it
            continue
        if keep is not None:
            try:
                os.chmod(tmp, keep)
            except OSError:
                pass  # a file system without Unix modes: the file keeps what it was created with
        return fd, tmp
    raise TinfitError(f"{path}: cannot write (no free temporary name in {folder})")


def _lock(fd: int) -> bool:
    if fcntl is None:
        return True
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    except OSError:
        return True  # a file system without flock: unlocked, and `sweep`, unable to lock, spares it
    return True


@contextlib.contextmanager
def locked_folder(folder: str, what: str = "run"):
    """Holds an exclusive lock on ``folder`` for the block — ``flock`` on the directory itself,
    so that nothing is left to clean up, and a killed holder's lock dies with it. A second
    holder is refused with a one-line TinfitError."""
    if fcntl is None:
        yield
        return
    try:
        fd = os.open(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0) | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise TinfitError(f"{folder}: cannot open output directory ({exc.strerror})") from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise TinfitError(f"{folder}: another tinfit {what} is writing into this directory; wait for it or choose another") from None
        except OSError:
            pass  # a file system without flock: no exclusion there
        yield
    finally:
        os.close(fd)
