"""Shared pieces of the surroundings tests: a box of triangles, the measurements."""

from __future__ import annotations

import numpy as np

from treegen_addon.core import BEGIN, FROND


def box(lo, hi) -> np.ndarray:
    """(12, 3, 3) triangles of an axis-aligned box."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    c = np.array([[x, y, z] for z in (lo[2], hi[2]) for y in (lo[1], hi[1])
                  for x in (lo[0], hi[0])])
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    return np.array([t for a, b, cc, d in quads for t in ((c[a], c[b], c[cc]), (c[a], c[cc], c[d]))])


def lowest_limb(model) -> float:
    """Height of the lowest living branch on the trunk (order 1) where it leaves it."""
    n = model.nodes
    limbs = (n.type == BEGIN) & (n.order == 1)
    return float(n.position[limbs, 2].min())


def leaf_share(model, side) -> float:
    """Share of the fronds (by count) where ``side(positions)`` holds."""
    n = model.nodes
    f = n.type == FROND
    return float(side(n.position[f]).mean())


def occupied_cells(model, place, cell=0.5) -> set:
    pos = model.nodes.position + np.asarray(place)
    return set(map(tuple, np.floor(pos / cell).astype(int).tolist()))
