"""The exceptions of tinfit: every error is a `TinfitError`, itself a `ValueError`.

``TinfitError`` and ``InternalError`` (a bug of tinfit's) are created by the extension module
under the public name ``tinfit`` so that they pickle across processes (a Dask worker's error
reaches the client intact). ``TinfitFileError`` is a file that cannot be read at all — missing,
not a regular file, refused by the system — and is also an ``OSError``, so that
``except OSError`` catches it as it catches any other unreadable file; ``path`` names the file.
A file that opens but holds damaged or unsupported data is a plain ``TinfitError``.
"""

from __future__ import annotations

from tinfit._core import InternalError, TinfitError

__all__ = ["TinfitError", "InternalError", "TinfitFileError"]


class TinfitFileError(TinfitError, OSError):
    """A file that cannot be read: missing, a directory or a FIFO, or refused by the system."""

    def __init__(self, message: str, path: str | None = None) -> None:
        super().__init__(message)
        self.path = path
