"""Mesh writers, one module per format, merged into one registry keyed by file suffix.

Every writer takes a ``Tin`` and a binary file object. ``export`` picks the writer by suffix and
writes atomically (temporary file, then rename), so a failed run leaves nothing behind.
"""

from __future__ import annotations

import os

from tinfit.atomic import atomic_write
from tinfit.errors import TinfitError
from tinfit.exchange import glb, obj, ply, stl

WRITERS = {**obj.WRITERS, **ply.WRITERS, **stl.WRITERS, **glb.WRITERS}


def writer_for(path) -> callable:
    suffix = os.path.splitext(os.fspath(path))[1].lower()
    try:
        return WRITERS[suffix]
    except KeyError:
        known = ", ".join(sorted(WRITERS))
        raise TinfitError(f"{path}: unknown output format {suffix or '(no suffix)'!r}; expected one of {known}") from None


def export(tin, path) -> None:
    write = writer_for(path)
    with atomic_write(path, "wb") as f:
        write(tin, f)
