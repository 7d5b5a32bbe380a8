"""Test helper: several meshes as one, vertices merged by exact coordinates."""

import numpy as np


def merge_exact(per_file: dict):
    """One mesh from {name: (vertices, faces)}, in name order; vertices equal in every
    coordinate become one. Returns (vertices, faces, {name: index map of its vertices})."""
    ids, verts, faces, maps = {}, [], [], {}
    for name, (v, f) in sorted(per_file.items()):
        local = []
        for p in map(tuple, v):
            if p not in ids:
                ids[p] = len(verts)
                verts.append(p)
            local.append(ids[p])
        maps[name] = np.array(local)
        faces.append(maps[name][f])
    return np.array(verts), np.vstack(faces), maps
