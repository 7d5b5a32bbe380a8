"""Thinning a set of samples to one-sample-wide 8-connected curves, and tracing them.

``thin``: Guo and Hall's parallel thinning with two subiterations (Comm. ACM 32(3), 1989,
algorithm A1). A sample is removed when its neighbourhood (an 8-bit code, neighbours
counter-clockwise from east) has one crossing (G1), two or three neighbour pairs on both
counts (G2: so end points stay), and — alternating — is not on the south-east / north-west
side (G3). Its conditions keep connectivity, and unlike thinning by subfields it leaves no spurs
along diagonal edges (tried: a diagonal band became a lattice of them). Bands collapse to their
middle lines; one-sample-wide curves stay. A last pass removes the simple samples that are not
ends (a sample in the corner of two others), so curves are minimal 8-connected.

``trace``: the curves as chains of flat indices between nodes. Nodes are junctions (three or
more neighbours; a cluster of adjacent junction samples is one node) and the samples in
``breaks``. A closed curve without nodes is a closed chain.
"""

from __future__ import annotations

import numpy as np

# Neighbour k (bit k of a neighbourhood code), counter-clockwise from east: (drow, dcol).
RING = ((0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1), (1, 0), (1, 1))


def _tables() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    first = np.zeros(256, bool)
    second = np.zeros(256, bool)
    simple = np.zeros(256, bool)
    count = np.zeros(256, np.int64)
    for code in range(256):
        x = [bool((code >> k) & 1) for k in range(8)]
        crossings = sum(1 for i in (0, 2, 4, 6) if not x[i] and (x[i + 1] or x[(i + 2) % 8]))
        n1 = sum(1 for k in (1, 3, 5, 7) if x[k - 1] or x[k])
        n2 = sum(1 for k in (1, 3, 5, 7) if x[k] or x[(k + 1) % 8])
        g12 = crossings == 1 and 2 <= min(n1, n2) <= 3
        first[code] = g12 and not ((x[1] or x[2] or not x[7]) and x[0])
        second[code] = g12 and not ((x[5] or x[6] or not x[3]) and x[4])
        count[code] = sum(x)
        # Yokoi's 8-connectivity number Σ x̄k − x̄k·x̄k+1·x̄k+2 over the 4-neighbours k:
        # 1 means removing the sample changes no connectivity (a simple sample).
        nx = [not v for v in x]
        yokoi = sum(int(nx[k]) - int(nx[k] and nx[(k + 1) % 8] and nx[(k + 2) % 8]) for k in (0, 2, 4, 6))
        simple[code] = yokoi == 1 and count[code] >= 2
    return first, second, count, simple


FIRST, SECOND, COUNT, SIMPLE = _tables()


def _codes(mask_padded: np.ndarray, at: np.ndarray, width: int) -> np.ndarray:
    flat = mask_padded.ravel()
    code = np.zeros(at.size, np.int64)
    for k, (dr, dc) in enumerate(RING):
        code |= flat[at + (dr * width + dc)].astype(np.int64) << k
    return code


def thin(mask: np.ndarray) -> np.ndarray:
    """The mask thinned to one-sample-wide curves with the same connectivity."""
    h, w = mask.shape
    m = np.pad(mask, 1)
    W = w + 2
    flat = m.ravel()
    at = np.flatnonzero(flat)
    while True:
        removed = 0
        for table in (FIRST, SECOND):
            gone = table[_codes(m, at, W)]
            flat[at[gone]] = False
            at = at[~gone]
            removed += int(gone.sum())
        if removed == 0:
            break
    # Guo–Hall keeps a sample sitting in the corner of two others (a tip, to its tests): remove
    # simple samples that are not ends, one subfield (row % 2, column % 2) at a time — samples of
    # a subfield are never neighbours — until none is left. L-steps become diagonal steps.
    while True:
        removed = 0
        for sub in ((0, 0), (0, 1), (1, 0), (1, 1)):
            r, c = at // W, at % W
            cand = at[(r % 2 == sub[0]) & (c % 2 == sub[1])]
            gone = cand[SIMPLE[_codes(m, cand, W)]]
            flat[gone] = False
            removed += gone.size
        if removed == 0:
            return m[1:-1, 1:-1].copy()
        at = np.flatnonzero(flat)


def fill_holes(mask: np.ndarray, max_area: float) -> np.ndarray:
    """The mask with its holes (4-connected background not reaching the border) of at most
    ``max_area`` samples filled: thinning keeps every hole as a loop, and small ones are only the
    gaps between parallel lines."""
    from scipy import ndimage

    labels, n = ndimage.label(~mask)
    if n == 0:
        return mask
    area = np.bincount(labels.ravel(), minlength=n + 1)
    edge = np.unique(np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]]))
    small = area <= max_area
    small[0] = False
    small[edge] = False
    return mask | small[labels]


def trace(skel: np.ndarray, breaks=(), rank=None) -> list[list[int]]:
    """Chains of flat indices covering the curves of ``skel``, each from node to node (its ends
    are the representative samples of the node clusters it meets: the one of highest ``rank``,
    then the first), or closed loops."""
    from scipy import ndimage

    h, w = skel.shape
    W = w + 2
    m = np.pad(skel, 1)
    flat = m.ravel()
    at = np.flatnonzero(flat)
    if at.size == 0:
        return []
    node = np.zeros(flat.size, bool)
    node[at[COUNT[_codes(m, at, W)] >= 3]] = True
    b = np.asarray(sorted(breaks), dtype=np.int64)
    if b.size:
        bp = (b // w + 1) * W + b % w + 1
        node[bp[flat[bp]]] = True
    eight = np.ones((3, 3), bool)
    # A cluster of adjacent node samples is one node, met at its first sample.
    nlab, n = ndimage.label(node.reshape(m.shape), structure=eight)
    nlab = nlab.ravel()
    rep = np.zeros(n + 1, dtype=np.int64)
    nodes = np.flatnonzero(nlab)
    if rank is None:
        key = np.zeros(nodes.size)
    else:
        rp = np.pad(np.asarray(rank, dtype=np.float64).reshape(h, w), 1, constant_values=-np.inf).ravel()
        key = rp[nodes]
    # Last write wins: order by (rank, then index descending) so the best comes last.
    order = np.lexsort((-nodes, key))
    rep[nlab[nodes[order]]] = nodes[order]
    # The rest is paths and loops: none of its samples has more than two neighbours. Each
    # keeps its two neighbours on the curve (as positions in `pix`) and up to two nodes.
    rest = flat & ~node
    pix = np.flatnonzero(rest)
    pos = np.full(flat.size, -1, dtype=np.int64)
    pos[pix] = np.arange(pix.size)
    n1 = np.full(pix.size, -1, dtype=np.int64)
    n2, a1, a2 = n1.copy(), n1.copy(), n1.copy()
    for dr, dc in RING:
        u = pix + (dr * W + dc)
        on = pos[u]
        has = on >= 0
        n2 = np.where(has & (n1 >= 0), on, n2)
        n1 = np.where(has & (n1 < 0), on, n1)
        r = np.where(nlab[u] > 0, rep[nlab[u]], -1)
        has = (r >= 0) & (r != a1)
        a2 = np.where(has & (a1 >= 0) & (a2 < 0), r, a2)
        a1 = np.where(has & (a1 < 0), r, a1)
    def unpad(v):
        return (v // W - 1) * w + (v % W - 1)

    n1l, n2l, pixl = n1.tolist(), n2.tolist(), unpad(pix).tolist()
    a1 = np.where(a1 >= 0, unpad(a1), -1)
    a2 = np.where(a2 >= 0, unpad(a2), -1)
    seen = [False] * pix.size

    def walk(start: int) -> list[int]:
        path, prev, v = [start], -1, start
        seen[start] = True
        while True:
            nxt = n1l[v] if n1l[v] != prev else n2l[v]
            if nxt < 0 or seen[nxt]:
                return path
            seen[nxt] = True
            path.append(nxt)
            prev, v = v, nxt

    chains: list[list[int]] = []
    ends = np.flatnonzero(n2 < 0).tolist()  # fewer than two neighbours on the curve
    a1l, a2l = a1.tolist(), a2.tolist()
    for e in ends:
        if seen[e]:
            continue
        path = walk(e)
        head, tail = path[0], path[-1]
        if len(path) == 1:  # one sample: its (up to two) nodes are on either side
            first, last = a1l[head], a2l[head]
        else:
            first, last = a1l[head], a1l[tail]
        c = [pixl[v] for v in path]
        chains.append(([first] if first >= 0 else []) + c + ([last] if last >= 0 else []))
    for v in range(pix.size):  # what is left is closed loops that meet no node
        if not seen[v]:
            path = walk(v)
            chains.append([pixl[u] for u in path] + [pixl[v]])
    return [c for c in chains if len(c) >= 2]


def drop_small(skel: np.ndarray, min_samples: int) -> np.ndarray:
    """The skeleton without its 8-connected pieces of fewer than ``min_samples`` samples."""
    from scipy import ndimage

    labels, n = ndimage.label(skel, structure=np.ones((3, 3), bool))
    if n == 0:
        return skel
    size = np.bincount(labels.ravel(), minlength=n + 1)
    big = size >= min_samples
    big[0] = False
    return big[labels]
