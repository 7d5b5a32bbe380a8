"""The steepest-ascent forest of a surface: every sample points to its steepest higher neighbour.

It is D8 flow on the inverted surface: paths climb, merge on crests and end at local maxima
(the roots). On −f it is the ordinary drainage tree, whose roots are the pits. From it:

- ``trees``: the steepest-ascent and steepest-descent forests, in one pass over the 8 offsets;
- ``roots``: the local maximum every sample climbs to (its ascending basin), by pointer jumping;
- ``accumulation``: how many samples climb through each sample (contributing area) — crests
  collect both flanks, so it grows along them;
- ``summits``: each root's topographic prominence, exactly, on the 8-connected grid, and the key
  saddles where the roots merge; ``breach`` reroutes the minor roots over them.

"Higher" is a strict total order, (height, −flat index), so plateaus have no ties: a plateau
drains to one of its samples and any extra maxima on it have prominence 0. The work over the
raster is vectorised; Python loops run over depths, basin merges and breached paths only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# The 8 neighbours; a tie in slope goes to the first in this order.
OFFSETS = ((-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1))


def trees(f: np.ndarray, valid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The steepest-ascent forest of ``f`` and that of ``−f`` (steepest descent): flat index of
    each sample's steepest higher (lower) valid neighbour, itself for roots and nodata."""
    h, w = f.shape
    fp = np.pad(np.where(valid, f, np.nan), 1, constant_values=np.nan)
    best_up = np.full((h, w), -1.0)
    best_down = np.full((h, w), -1.0)
    k_up = np.full((h, w), -1, dtype=np.int8)
    k_down = np.full((h, w), -1, dtype=np.int8)
    for k, (dr, dc) in enumerate(OFFSETS):
        nb = fp[1 + dr : 1 + dr + h, 1 + dc : 1 + dc + w]
        slope = (nb - f) * (1.0 / np.hypot(dr, dc))
        # Ties of height: a neighbour earlier in flat order counts as higher (on f and on −f);
        # ties of slope: the first offset. NaN compares False, so nodata is never a parent.
        before = (dr, dc) < (0, 0)
        take = ((nb >= f) if before else (nb > f)) & (slope > best_up)
        best_up[take] = slope[take]
        k_up[take] = k
        np.negative(slope, out=slope)
        take = ((nb <= f) if before else (nb < f)) & (slope > best_down)
        best_down[take] = slope[take]
        k_down[take] = k
    steps = np.array([dr * w + dc for dr, dc in OFFSETS] + [0], dtype=np.int64)  # k = −1: itself
    idx = np.arange(h * w, dtype=np.int64)
    out = []
    for kk in (k_up, k_down):
        kk = np.where(valid, kk, -1).ravel()
        out.append(idx + steps[kk])
    return out[0], out[1]


def roots(parent: np.ndarray) -> np.ndarray:
    """The root each sample's path ends in."""
    r = parent
    while True:
        nxt = r[r]
        if np.array_equal(nxt, r):
            return r
        r = nxt


def depths(parent: np.ndarray) -> np.ndarray:
    """Number of steps from each sample to its root."""
    p = parent
    d = (p != np.arange(p.size)).astype(np.int64)
    while True:
        nxt = p[p]
        if np.array_equal(nxt, p):
            return d
        d = d + d[p]
        p = nxt


def accumulation(parent: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Valid samples whose path passes through each sample (itself included), depth by depth."""
    d = depths(parent)
    # Deepest first; a 16-bit key sorts by radix.
    key = d.max() - d
    order = np.argsort(key.astype(np.uint16) if key.max() < 1 << 16 else key, kind="stable")
    ds = d[order]
    acc = valid.ravel().astype(np.float64)
    cuts = np.flatnonzero(np.diff(ds)) + 1
    for s, e in zip(np.r_[0, cuts], np.r_[cuts, ds.size]):
        if ds[s] == 0:
            break
        nodes = order[s:e]
        np.add.at(acc, parent[nodes], acc[nodes])
    return acc


def _basin_saddles(f: np.ndarray, valid: np.ndarray, root: np.ndarray):
    """Per pair of touching basins (root a < root b): the saddle — the highest min(f) over the
    8-neighbour sample pairs that straddle their boundary — and that pair (sample in a, in b)."""
    h, w = f.shape
    fl = f.ravel()
    rg = root.reshape(h, w)
    ra, rb, sa, sb = [], [], [], []
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
        c0, c1 = max(0, -dc), w - max(0, dc)
        here, there = (slice(0, h - dr), slice(c0, c1)), (slice(dr, h), slice(c0 + dc, c1 + dc))
        cross = (rg[here] != rg[there]) & valid[here] & valid[there]
        r, c = np.nonzero(cross)
        a = r * w + (c + c0)
        b = a + (dr * w + dc)
        swap = root[a] > root[b]
        a, b = np.where(swap, b, a), np.where(swap, a, b)
        ra.append(root[a])
        rb.append(root[b])
        sa.append(a)
        sb.append(b)
    ra, rb, sa, sb = (np.concatenate(v) for v in (ra, rb, sa, sb))
    sad = np.minimum(fl[sa], fl[sb])
    if ra.size == 0:
        return ra, rb, sad, sa, sb
    # Group by basin pair (one stable sort), then the highest saddle of each group (its first).
    key = ra * np.int64(root.size) + rb
    order = np.argsort(key, kind="stable")
    key, sad = key[order], sad[order]
    start = np.flatnonzero(np.r_[True, key[1:] != key[:-1]])
    group = np.repeat(np.arange(start.size), np.diff(np.r_[start, key.size]))
    best = np.maximum.reduceat(sad, start)
    hit = np.flatnonzero(sad == best[group])
    first = hit[np.r_[True, group[hit[1:]] != group[hit[:-1]]]]
    pick = order[first]
    return ra[pick], rb[pick], sad[first], sa[pick], sb[pick]


@dataclass(frozen=True)
class Summits:
    """The roots of a forest, their prominence, and how they merge.

    ``merges``: (lower root, sample on its side, sample on the other side) per key saddle, from
    the highest saddle down — the lower root's prominence is its height above that saddle."""

    roots: np.ndarray
    prominence: np.ndarray
    merges: list


def summits(f: np.ndarray, valid: np.ndarray, parent: np.ndarray, root: np.ndarray) -> Summits:
    """Every valid root and its exact topographic prominence: its height above the highest saddle
    through which a higher root is reached (the highest root of a connected region of valid
    samples: its height above the region's lowest sample)."""
    from scipy import ndimage, sparse
    from scipy.sparse import csgraph

    fl = f.ravel()
    vl = valid.ravel()
    peaks = np.flatnonzero((parent == np.arange(parent.size)) & vl)
    prom = np.zeros(peaks.size)
    merges: list = []
    if peaks.size == 0:
        return Summits(peaks, prom, merges)
    ra, rb, sad, sa, sb = _basin_saddles(f, valid, root)
    node = np.full(parent.size, -1, dtype=np.int64)
    node[peaks] = np.arange(peaks.size)
    # Saddles come only from the maximum spanning forest of the basin graph: every forest that
    # maximises the lowest saddle on each path has the same bottlenecks. Weights are ranks
    # (exact, and > 0: a spanning-tree weight of 0 would mean "no edge").
    if sad.size:
        by_height = np.argsort(-sad, kind="stable")
        rank = np.empty(sad.size)
        rank[by_height] = np.arange(1, sad.size + 1)
        g = sparse.coo_matrix((rank, (node[ra], node[rb])), shape=(peaks.size, peaks.size)).tocsr()
        kept = np.sort(csgraph.minimum_spanning_tree(g).tocoo().data.astype(np.int64)) - 1
        pairs = by_height[kept]  # the forest's edges, highest saddle first
    else:
        pairs = np.zeros(0, dtype=np.int64)
    # Kruskal from the highest saddle down: where two regions meet, the lower top ends.
    height = fl[peaks]
    top = list(range(peaks.size))  # union-find; the representative of a set is its highest root
    merged = np.zeros(peaks.size, bool)

    def find(i):
        while top[i] != i:
            top[i] = top[top[i]]
            i = top[i]
        return i

    def higher(i, j):  # the strict order: height, then the smaller flat index
        return height[i] > height[j] or (height[i] == height[j] and peaks[i] < peaks[j])

    for k in pairs.tolist():
        i, j = find(int(node[ra[k]])), find(int(node[rb[k]]))
        lo_side, hi_side = int(sb[k]), int(sa[k])  # j's basin holds sb
        if higher(j, i):
            i, j = j, i
            lo_side, hi_side = hi_side, lo_side
        prom[j] = height[j] - sad[k]
        top[j] = i
        merged[j] = True
        merges.append((int(peaks[j]), lo_side, hi_side))
    # The top of each connected region of valid samples: its height above the region's bottom.
    tops = np.flatnonzero(~merged)
    if tops.size == 1:  # one region of valid samples
        prom[tops] = height[tops] - float(np.min(fl[vl]))
    else:
        labels, n = ndimage.label(valid, structure=np.ones((3, 3), bool))
        lowest = np.asarray(ndimage.minimum(np.where(valid, f, np.inf), labels, np.arange(1, n + 1)))
        prom[tops] = height[tops] - lowest[labels.ravel()[peaks[tops]] - 1]
    return Summits(peaks, prom, merges)


def breach(parent: np.ndarray, s: Summits, threshold: float) -> np.ndarray:
    """The forest with every root of prominence below ``threshold`` rerouted over its key saddle:
    the path from the saddle sample up to the root is reversed and the saddle sample points
    across to the higher side. A crest then runs on over minor bumps to the summit it belongs to
    (on the negated surface: the drainage flows through minor pits, as depression breaching does).
    Merges come highest saddle first, so a lower root's own minor roots were rerouted into it."""
    minor = set(s.roots[(s.prominence < threshold) | (s.prominence <= 0)].tolist())
    todo = [m for m in s.merges if m[0] in minor]
    # The walks are scalar work: a Python list beats numpy indexing once there are many.
    many = len(todo) > parent.size // 1000
    up = parent.tolist() if many else parent.copy()
    for _, near, across in todo:
        prev, v = across, near
        while True:  # reverse the path near → … → root, then near points across
            nxt = int(up[v])
            up[v] = prev
            if nxt == v:
                break
            prev, v = v, nxt
    return np.asarray(up, dtype=np.int64) if many else up
