"""A window of a raster: the one way tinfit names a rectangle of samples.

``Window(row0, row1, col0, col1)`` holds rows row0 … row1 − 1 and columns col0 … col1 − 1 —
half-open, like Python's slices, so ``z[window.slices]`` is its samples and ``window.shape``
their (H, W). Every window holds at least one sample; anything else (empty, negative, not
whole numbers) is a one-line ``TinfitError`` naming ``window``.

``tinfit.read(path, window=...)`` takes a Window or a plain half-open 4-tuple
``(row0, row1, col0, col1)`` (``Window.of``). Tiles, textures, seams, previews and the Cesium
pyramid pass Windows between them. The other spellings are for files and people: the tiles
manifest records a window's first and last row and column (``first_last``, read back with
``Window.from_first_last``), and messages say "rows 48–96, columns 0–48" (``describe``).

Neighbouring tiles share a row or column of samples (DESIGN §5): tile (i, j) of size S is
``Window(i·S, min((i+1)·S, H−1) + 1, …)``, so one tile's ``row1 − 1`` is the next one's
``row0``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from tinfit.errors import TinfitError


def _whole(name: str, v: object) -> int:
    """A whole number of samples (an integer, or a float without a fraction; never a bool)."""
    if isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_)):
        return int(v)
    if isinstance(v, (float, np.floating)) and float(v).is_integer():
        return int(v)
    raise TinfitError(f"window: {name} is a whole number of samples, got {v!r}")


@dataclass(frozen=True, repr=False)
class Window:
    """Rows ``row0`` … ``row1`` − 1 and columns ``col0`` … ``col1`` − 1 of a raster (half-open)."""

    row0: int
    row1: int
    col0: int
    col1: int

    def __post_init__(self) -> None:
        for name in ("row0", "row1", "col0", "col1"):
            object.__setattr__(self, name, _whole(name, getattr(self, name)))
        if self.row0 < 0 or self.col0 < 0:
            raise TinfitError(f"window: starts before the raster's first sample ({self._text()})")
        if self.row1 <= self.row0 or self.col1 <= self.col0:
            raise TinfitError(f"window: holds no samples ({self._text()}; row1 > row0 and col1 > col0, half-open)")

    # --- making one ------------------------------------------------------------------------

    @staticmethod
    def of(value: Window | Sequence[int]) -> Window:
        """A Window, or a half-open ``(row0, row1, col0, col1)`` sequence of whole numbers."""
        if isinstance(value, Window):
            return value
        if isinstance(value, (str, bytes)) or not isinstance(value, (Sequence, np.ndarray)) or len(value) != 4:
            raise TinfitError(f"window: expected a Window or (row0, row1, col0, col1), half-open, got {value!r}")
        return Window(*value)

    @staticmethod
    def whole(shape: Sequence[int]) -> Window:
        """Every sample of an (H, W) raster."""
        h, w = shape
        return Window(0, h, 0, w)

    @staticmethod
    def at(offset: Sequence[int], shape: Sequence[int]) -> Window:
        """The (H, W) samples whose top-left one is at ``offset`` (row0, col0)."""
        (r, c), (h, w) = offset, shape
        return Window(r, r + h, c, c + w)

    @staticmethod
    def from_first_last(first_last: Sequence[int]) -> Window:
        """The window whose first and last rows and columns are these (``first_last``)."""
        if isinstance(first_last, (str, bytes)) or len(first_last) != 4:
            raise TinfitError(f"window: expected [first row, last row, first column, last column], got {first_last!r}")
        r0, r1, c0, c1 = (_whole(n, v) for n, v in zip(("first row", "last row", "first column", "last column"), first_last))
        return Window(r0, r1 + 1, c0, c1 + 1)

    # --- what it is ------------------------------------------------------------------------

    @property
    def shape(self) -> tuple[int, int]:
        """(H, W): its rows and columns."""
        return (self.row1 - self.row0, self.col1 - self.col0)

    @property
    def offset(self) -> tuple[int, int]:
        """(row0, col0): where its top-left sample lies in the raster."""
        return (self.row0, self.col0)

    @property
    def slices(self) -> tuple[slice, slice]:
        """Its samples of a raster array: ``z[window.slices]``."""
        return (slice(self.row0, self.row1), slice(self.col0, self.col1))

    @property
    def span(self) -> tuple[float, float, float, float]:
        """The rectangle of grid coordinates its samples cover, [row0, row1 − 1] × [col0, col1 − 1],
        as (top, bottom, left, right) floats: what ``Tin.with_uv`` maps onto [0, 1]²."""
        return (float(self.row0), float(self.row1 - 1), float(self.col0), float(self.col1 - 1))

    def first_last(self) -> list[int]:
        """[first row, last row, first column, last column], both ends included: how the tiles
        manifest records a tile's window (and ``tinfit preview`` reports one)."""
        return [self.row0, self.row1 - 1, self.col0, self.col1 - 1]

    def contains(self, other: Window | Sequence[int]) -> bool:
        """Whether ``other`` — a Window, or a sample (row, column) — lies inside this one."""
        if isinstance(other, Window):
            return self.row0 <= other.row0 and other.row1 <= self.row1 and self.col0 <= other.col0 and other.col1 <= self.col1
        if isinstance(other, (str, bytes)) or len(other) != 2:
            raise TinfitError(f"window: contains takes a Window or a sample (row, column), got {other!r}")
        r, c = other
        return self.row0 <= r < self.row1 and self.col0 <= c < self.col1

    def fits(self, shape: Sequence[int]) -> bool:
        """Whether it lies inside an (H, W) raster."""
        return Window.whole(shape).contains(self)

    # --- other windows from it -------------------------------------------------------------

    def grow(self, top: int, bottom: int | None = None, left: int | None = None, right: int | None = None, *, within: Sequence[int] | None = None) -> Window:
        """This window with a halo: ``top`` more rows above, ``bottom`` below, ``left`` and
        ``right`` more columns (one number: as many on every side); ``within`` an (H, W): no
        further than that raster's samples."""
        sides = (top, top, top, top) if bottom is None and left is None and right is None else (top, bottom, left, right)
        if any(s is None for s in sides):
            raise TinfitError("window: grow takes one number, or four (top, bottom, left, right)")
        t, b, lft, rgt = (_whole(n, v) for n, v in zip(("top", "bottom", "left", "right"), sides))
        r0, r1, c0, c1 = self.row0 - t, self.row1 + b, self.col0 - lft, self.col1 + rgt
        if within is not None:
            h, w = within
            r0, r1, c0, c1 = max(r0, 0), min(r1, h), max(c0, 0), min(c1, w)
        return Window(r0, r1, c0, c1)

    def margins(self, inner: Window) -> tuple[int, int, int, int]:
        """The rows and columns this window has around ``inner`` (top, bottom, left, right): the
        halo ``grow`` gave it."""
        if not self.contains(inner):
            raise TinfitError(f"window: {inner._text()} does not lie inside {self._text()}")
        return (inner.row0 - self.row0, self.row1 - inner.row1, inner.col0 - self.col0, self.col1 - inner.col1)

    def relative_to(self, outer: Window) -> Window:
        """This window in the samples of ``outer`` (which holds it): indices into what
        ``outer`` read."""
        outer.margins(self)
        return Window(self.row0 - outer.row0, self.row1 - outer.row0, self.col0 - outer.col0, self.col1 - outer.col0)

    # --- how it shows ----------------------------------------------------------------------

    def _text(self) -> str:
        return f"rows {self.row0}:{self.row1}, cols {self.col0}:{self.col1}"

    def __repr__(self) -> str:
        h, w = self.shape
        return f"<Window rows {self.row0}:{self.row1}, cols {self.col0}:{self.col1} ({h}×{w} samples)>"

    def describe(self) -> str:
        """For people: "rows 48–96, columns 0–48", both ends included."""
        return f"rows {self.row0}–{self.row1 - 1}, columns {self.col0}–{self.col1 - 1}"
