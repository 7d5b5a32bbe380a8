"""Ridge lines (and, on the negated surface, valley lines) as polylines of grid samples.

1. Ridge edges: edges of the (breached) steepest-ascent forest where climbing paths have merged
   (accumulation at least ``min_accumulation``) on ground standing above its surroundings
   (ridge-ness at least the threshold, at both ends).
2. Their samples are thinned to one-sample-wide curves (``skeleton.thin``): the forest is one
   sample wide, but beside a rounded or diagonal crest, and at the foot of a cliff, several
   climbing paths run side by side, and thinning merges them into the middle line.
3. The curves are cut into chains at junctions and summits (``skeleton.trace``); spurs and
   pieces shorter than ``min_length`` are pruned, shortest first, a junction left with two
   chains joining them (``prune``).
4. Douglas–Peucker within ``segment_tol`` samples keeps a subset of each chain's samples.
"""

from __future__ import annotations

import heapq
import math

import numpy as np

from . import skeleton


def network(parent, eligible, ridge, acc, *, threshold: float, min_accumulation: float):
    """Children whose edge to their parent is a ridge edge (flat indices)."""
    el = eligible.ravel()
    t = ridge.ravel()
    child = np.flatnonzero(el & (parent != np.arange(parent.size)))
    up = parent[child]
    ok = el[up] & (t[child] >= threshold) & (t[up] >= threshold) & (t[child] > 0) & (t[up] > 0)
    ok &= acc[child] >= min_accumulation
    return child[ok]


def _lengths(chains: list[list[int]], w: int) -> list[float]:
    """Euclidean length of each chain, in samples."""
    if not chains:
        return []
    flat = np.fromiter((v for c in chains for v in c), dtype=np.int64)
    sizes = np.fromiter((len(c) for c in chains), dtype=np.int64, count=len(chains))
    step = np.r_[np.hypot(np.diff(flat % w), np.diff(flat // w)), 0.0]
    ends = np.cumsum(sizes) - 1
    step[ends] = 0.0  # no step from one chain's last sample to the next one's first
    return np.add.reduceat(step, ends - sizes + 1).tolist()


def prune(chains: list[list[int]], w: int, min_length: float, keep_ends: set[int]) -> list[list[int]]:
    """Removes chains shorter than ``min_length`` that have a free end (spurs, short pieces,
    short loops), shortest first; a node left with exactly two chains (and not in ``keep_ends``)
    joins them into one, which may then be long enough to stay."""
    alive: dict[int, list[int]] = {}
    at: dict[int, set[int]] = {}  # node -> chains ending there
    length: list[float] = []
    heap: list[tuple[float, int]] = []

    def add(c, ln):
        i = len(length)
        alive[i] = c
        length.append(ln)
        for v in (c[0], c[-1]):
            at.setdefault(v, set()).add(i)
        return i

    def remove(i):
        c = alive.pop(i)
        for v in (c[0], c[-1]):
            at[v].discard(i)
        return c

    def join(v):
        if len(at.get(v, ())) != 2 or v in keep_ends:
            return
        j, k = sorted(at[v])
        if alive[j][0] == alive[j][-1] or alive[k][0] == alive[k][-1]:
            return  # a loop stays as it is
        a, b = remove(j), remove(k)
        a = a if a[-1] == v else a[::-1]
        b = b if b[0] == v else b[::-1]
        i = add(a + b[1:], length[j] + length[k])
        heapq.heappush(heap, (length[i], i))

    def free(i):
        c = alive[i]
        return c[0] == c[-1] or len(at[c[0]]) == 1 or len(at[c[-1]]) == 1

    for c, ln in zip(chains, _lengths(chains, w)):
        heap.append((ln, add(c, ln)))
    heapq.heapify(heap)
    for v in sorted(at):
        join(v)
    while heap:
        ln, i = heapq.heappop(heap)
        if ln >= min_length:
            break
        if i not in alive or not free(i):
            continue  # a bridge between junctions is looked at again if it becomes free
        c = remove(i)
        for v in sorted({c[0], c[-1]}):
            join(v)
            for j in sorted(at[v]):  # chains there may now have a free end
                heapq.heappush(heap, (length[j], j))
    return [alive[i] for i in sorted(alive)]


def douglas_peucker(xy: np.ndarray, starts: np.ndarray, tol: float) -> np.ndarray:
    """Mask of the vertices kept by Douglas–Peucker within ``tol``, for all polylines at once:
    ``xy`` holds them end to end, polyline k from ``starts[k]`` to ``starts[k+1]`` (exclusive).
    Each round splits every open span at its farthest vertex (the first of equals)."""
    p = xy.astype(np.float64)
    keep = np.zeros(len(p), bool)
    keep[starts[:-1]] = True
    keep[starts[1:] - 1] = True
    i, j = starts[:-1], starts[1:] - 1
    while True:
        open_ = j - i >= 2
        i, j = i[open_], j[open_]
        if i.size == 0:
            return keep
        inner = j - i - 1
        first = np.cumsum(inner) - inner
        span = np.repeat(np.arange(i.size), inner)
        at = np.arange(inner.sum()) - np.repeat(first, inner) + i[span] + 1
        a, b = p[i[span]], p[j[span]]
        d, q = b - a, p[at] - a
        norm = np.hypot(d[:, 0], d[:, 1])
        cross = np.abs(d[:, 0] * q[:, 1] - d[:, 1] * q[:, 0])
        # A closed span (a == b) measures the distance to its end point.
        dist = np.where(norm > 0, cross / np.where(norm > 0, norm, 1.0), np.hypot(q[:, 0], q[:, 1]))
        worst = np.maximum.reduceat(dist, first)
        hit = np.flatnonzero(dist == worst[span])
        hit = hit[np.r_[True, span[hit[1:]] != span[hit[:-1]]]]
        split = worst > tol
        m = at[hit[split]]
        keep[m] = True
        i, j = np.r_[i[split], m], np.r_[m, j[split]]


def polylines(parent, child, height, eligible, *, min_length: float, segment_tol: float) -> list[np.ndarray]:
    """Simplified (K, 2) int64 (column, row) polylines of the ridge edges, in a fixed order.
    ``height``: the (filtered) surface; a junction is met at its highest sample. ``eligible``:
    where a line may run."""
    h, w = height.shape
    mask = np.zeros(h * w, bool)
    mask[child] = True
    mask[parent[child]] = True
    # Gaps between paths running side by side are holes to thinning (it would keep each as a
    # loop): fill the small ones first, over eligible samples only.
    mask = skeleton.fill_holes(mask.reshape(h, w), max_area=min_length * min_length / 4) & (eligible | mask.reshape(h, w))
    # A piece of fewer than min_length/√2 + 1 samples cannot hold a chain of min_length.
    skel = skeleton.drop_small(skeleton.thin(mask), int(min_length / math.sqrt(2.0)) + 1)
    # Summits (forest roots) end chains: two crests meeting at a summit are two ridges.
    tops = np.unique(parent[child])
    summits = tops[parent[tops] == tops].tolist()
    chains = skeleton.trace(skel, breaks=summits, rank=height)
    chains = prune(chains, w, min_length, set(summits))
    if not chains:
        return []
    flat = np.fromiter((v for c in chains for v in c), dtype=np.int64)
    starts = np.r_[0, np.cumsum([len(c) for c in chains])]
    xy = np.column_stack([flat % w, flat // w])
    keep = douglas_peucker(xy, starts, segment_tol)
    out = [np.ascontiguousarray(xy[s:e][keep[s:e]]) for s, e in zip(starts[:-1], starts[1:])]
    out.sort(key=lambda a: (int(a[0, 1]), int(a[0, 0]), int(a[-1, 1]), int(a[-1, 0]), len(a)))
    return out
