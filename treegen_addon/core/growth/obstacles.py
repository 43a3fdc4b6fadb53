"""Exact obstacle tests: where a straight segment first meets an obstacle's triangles.

The shade grid (``light.py``) knows obstacles only as voxels, half a metre wide by default:
a segment can slip between two marked cells, and a leaf card or a branch's radius is not a
segment of the grid at all. Growth (``surroundings.py``) and the mesh (``geometry/mesh.py``,
which turns, shortens or drops what would cross) ask this module instead, which tests the
obstacles' own triangles (Moller-Trumbore), after a broad phase on bounding boxes.

A point counts as "across" an obstacle when the segment from its anchor (the node it grows
from, which stands on the free side) to it meets a triangle, touching included. Only
IEEE-exact numpy operations (+ - * /, comparisons, minimum) are used, so the same input
gives the same answer on every numpy build.
"""

from __future__ import annotations

import numpy as np

PAIR_BATCH = 2_000_000   # segment x triangle box tests per broad-phase step (bool array)
EPSILON = 1e-12          # |det| below this: the segment runs parallel to the triangle


class Obstacles:
    """Obstacle triangles (T, 3, 3), in the space of the points they are asked about."""

    def __init__(self, triangles):
        tris = np.asarray(triangles, dtype=np.float64).reshape(-1, 3, 3)
        self.a = tris[:, 0]
        self.e1 = tris[:, 1] - tris[:, 0]
        self.e2 = tris[:, 2] - tris[:, 0]
        self.lo = tris.min(axis=1)
        self.hi = tris.max(axis=1)
        self.box_lo = self.lo.min(axis=0) if len(tris) else np.zeros(3)
        self.box_hi = self.hi.max(axis=0) if len(tris) else np.zeros(3)

    def __len__(self) -> int:
        return len(self.a)

    def moved(self, offset) -> "Obstacles":
        """The same obstacles seen from a point ``offset`` away (a grove tree's place)."""
        o = np.asarray(offset, dtype=np.float64)
        tris = np.stack([self.a, self.a + self.e1, self.a + self.e2], axis=1) - o
        return Obstacles(tris)

    def first_hit(self, starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
        """Per segment, the fraction t in [0, 1] of the way from start to end where it
        first meets a triangle; 2.0 where it meets none."""
        starts = np.asarray(starts, dtype=np.float64).reshape(-1, 3)
        ends = np.asarray(ends, dtype=np.float64).reshape(-1, 3)
        t = np.full(len(starts), 2.0)
        if len(self) == 0 or len(starts) == 0:
            return t
        seg_lo, seg_hi = np.minimum(starts, ends), np.maximum(starts, ends)
        near = np.flatnonzero(np.all((seg_hi >= self.box_lo) & (seg_lo <= self.box_hi), axis=1))
        if len(near) == 0:
            return t
        step = max(1, PAIR_BATCH // len(near))
        for first in range(0, len(self), step):
            tri = np.arange(first, min(first + step, len(self)))
            overlap = np.all((seg_hi[near, None, :] >= self.lo[None, tri, :])
                             & (seg_lo[near, None, :] <= self.hi[None, tri, :]), axis=2)
            si, ti = np.nonzero(overlap)
            if len(si) == 0:
                continue
            seg, tr = near[si], tri[ti]
            hit = _segment_triangle(starts[seg], ends[seg] - starts[seg], self.a[tr],
                                    self.e1[tr], self.e2[tr])
            np.minimum.at(t, seg, hit)
        return t

    def crosses(self, starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
        """Does each segment meet an obstacle (its end touching one included)?"""
        return self.first_hit(starts, ends) <= 1.0


def _dot(u, v):
    return u[:, 0] * v[:, 0] + u[:, 1] * v[:, 1] + u[:, 2] * v[:, 2]


def _cross(u, v):
    return np.stack([u[:, 1] * v[:, 2] - u[:, 2] * v[:, 1],
                     u[:, 2] * v[:, 0] - u[:, 0] * v[:, 2],
                     u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]], axis=1)


def _segment_triangle(origin, span, a, e1, e2) -> np.ndarray:
    """Moller-Trumbore, row by row: t in [0, 1] along ``span`` where the segment meets the
    triangle (a, a + e1, a + e2), or 2.0. A segment lying in the triangle's plane misses."""
    pvec = _cross(span, e2)
    det = _dot(e1, pvec)
    ok = np.abs(det) > EPSILON
    inv = 1.0 / np.where(ok, det, 1.0)
    tvec = origin - a
    u = _dot(tvec, pvec) * inv
    qvec = _cross(tvec, e1)
    v = _dot(span, qvec) * inv
    t = _dot(e2, qvec) * inv
    ok &= (u >= 0.0) & (v >= 0.0) & (u + v <= 1.0) & (t >= 0.0) & (t <= 1.0)
    return np.where(ok, t, 2.0)
