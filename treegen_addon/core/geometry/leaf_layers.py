"""How many leaf cards a ray crosses through the crown: what Cycles' transparent bounces
must allow for the crown to render without black patches.

Every time a path passes the transparent part of a leaf card, Cycles spends one of its
transparent bounces (camera rays and shadow rays alike); a path that runs out turns black.
Blender's default, 8, is far below what a dense crown of overlapping cards needs (measured
on the pine preset's upper crown: 67 % of the pixels near black at 8, 23 % at 64).

The estimate treats the cards as a medium: the leaf area in each cell of a grid over the
crown, per volume, is an area density rho; a straight ray through a medium of randomly
oriented surfaces crosses on average rho * L / 2 of them over a length L (the mean of
|cos| over the sphere is 1/2). Summed along the grid's columns in each of the three axis
directions, that gives the mean number of crossings lambda of the rays along that column;
the count a ray may need is Poisson-like, so the column's bound is lambda + 3 sqrt(lambda)
+ 1. The answer is the largest column bound, rounded up - an upper bound on the transparent
hits, since a ray stops at the first opaque texel it meets. Cost: linear in the leaf
triangles, no ray casting.

The cards' opacity gives a second bound: where a fraction c of a card's texture is opaque,
a ray that crosses k cards passes them all with probability about (1 - c)^k, so k =
log(MISS) / log(1 - c) crossings leave at most MISS of the rays running out. The answer is
the smaller of the two bounds.
"""

from __future__ import annotations

import math

import numpy as np

from ..model import MeshArrays

LEAF_MATERIAL = 1
CELLS = 32               # grid cells along the crown's longest side
MIN_CELL = 0.05          # metres: a tiny tree's grid stays coarser than its cards' noise
# Cycles' own upper limit for the setting is 1024; a crown needing more is rendered with this.
MAX_LAYERS = 256
MISS = 1e-5              # the share of rays through many cards that may run out


def leaf_layers(mesh: MeshArrays, opaque_fraction: float | None = None) -> int:
    """The transparent bounces a ray through ``mesh``'s leaf cards may need (0 without
    leaves), at most MAX_LAYERS; ``opaque_fraction``: the share of the leaf texture's
    pixels that are opaque (see :func:`opaque_share`), when known."""
    leaf = mesh.material_index == LEAF_MATERIAL
    if not leaf.any():
        return 0
    # compress picks the same rows as a boolean index, 3-4x faster (oak: 0.13 ms, not 0.48)
    areas, centres = _triangle_areas_and_centres(mesh.positions,
                                                 np.compress(leaf, mesh.triangles, axis=0))
    lo, hi = centres.min(axis=1), centres.max(axis=1)
    # Cells at least twice a card's size: a card's area then lands in the column it crosses.
    cell = max(MIN_CELL, float((hi - lo).max()) / CELLS, 2.0 * math.sqrt(np.median(areas)))
    shape = np.maximum(1, np.ceil((hi - lo) / cell).astype(np.int64) + 1)
    index = np.minimum(((centres - lo[:, None]) / cell).astype(np.int64), (shape - 1)[:, None])
    flat = np.ravel_multi_index(index, shape)
    area = np.bincount(flat, weights=areas, minlength=int(np.prod(shape))).reshape(shape)
    density = area / cell ** 3
    worst = 0.0
    for axis in range(3):
        mean = density.sum(axis=axis) * cell / 2.0        # lambda per column
        worst = max(worst, float((mean + 3.0 * np.sqrt(mean) + 1.0).max()))
    if opaque_fraction is not None and 0.0 < opaque_fraction < 1.0:
        worst = min(worst, math.log(MISS) / math.log(1.0 - opaque_fraction))
    elif opaque_fraction is not None and opaque_fraction >= 1.0:
        worst = 0.0                       # opaque cards: no ray passes one
    return int(min(MAX_LAYERS, math.ceil(worst)))


def _triangle_areas_and_centres(positions: np.ndarray, triangles: np.ndarray):
    """Each triangle's area (T,) and centroid, as three rows (3, T), in float64.

    Spelt out per component, in rows: np.cross and np.linalg.norm on (T, 3) rows, and
    min, max and the cell index of (T, 3) centres, cost 10x as much (willow, 84,000 leaf
    triangles: about 75 ms against 7) for the same operations in the same order, so the
    same bits."""
    columns = np.ascontiguousarray(positions.T, dtype=np.float64)
    # take keeps the rows contiguous (columns[:, idx] does not: its min costs 20x).
    p0, p1, p2 = (np.take(columns, triangles[:, i], axis=1) for i in range(3))
    (ax, ay, az), (bx, by, bz) = p1 - p0, p2 - p0
    cx = ay * bz - az * by
    cy = az * bx - ax * bz
    cz = ax * by - ay * bx
    return 0.5 * np.sqrt(cx * cx + cy * cy + cz * cz), (p0 + p1 + p2) / 3.0


def opaque_share(alpha: np.ndarray, cutoff: float) -> float:
    """The share of a leaf texture's pixels that the material keeps (alpha >= cutoff)."""
    return float((np.asarray(alpha) >= cutoff).mean())
