"""The mesh kept out of obstacles (beyond the chapter): what growth cannot see.

Growth (core/growth/surroundings.py) keeps every node and the axis of every segment out of
the obstacles, but a branch has a radius, and a frond's leaf cards and twigs reach far from
their node. So the mesh tests each vertex against the obstacles' triangles
(core/growth/obstacles.py), along the straight line from the node it belongs to:

* a bark ring's vertex that would lie across an obstacle is pulled back toward its node, to
  CLEARANCE of the way to the obstacle's face (the branch flattens against it);
* a frond's block (its cards, or its twigs with their leaves) that would reach across one is,
  with obstacle_response "deflect", shrunk about its node until its farthest vertex stands
  at CLEARANCE of the way to the face, and dropped when that leaves less than MIN_FROND_SCALE
  of it; with "stop" it is dropped.

A frond that stays whole, and every vertex of a free ring, keeps its position bit for bit.
"""

from __future__ import annotations

import numpy as np

CLEARANCE = 0.9          # a pulled-back vertex stops this share of the way to the face
MIN_FROND_SCALE = 0.3    # a frond shrunk below this share of its size is dropped instead


def pull_back_rings(nodes, uids: np.ndarray, vstart: np.ndarray, sides: int,
                    positions: np.ndarray, obstacles) -> None:
    """In place: ring vertices of the nodes ``uids`` that lie across an obstacle from their
    node, moved toward it."""
    if len(uids) == 0:
        return
    idx = (vstart[uids][:, None] + np.arange(sides)).ravel()
    anchor = np.repeat(nodes.position[uids], sides, axis=0)
    verts = positions[idx]
    t = obstacles.first_hit(anchor, verts)
    hit = t <= 1.0
    if hit.any():
        k = (t[hit] * CLEARANCE)[:, None]
        positions[idx[hit]] = anchor[hit] + (verts[hit] - anchor[hit]) * k


def fit_fronds(fronds, nodes, obstacles, response: str):
    """The frond blocks (core/geometry/mesh.py FrondBlocks) kept out of the obstacles:
    shrunk ("deflect") or dropped."""
    n, v = fronds.positions.shape[:2]
    if n == 0:
        return fronds
    anchor = nodes.position[fronds.uids]
    ends = fronds.positions.reshape(-1, 3)
    t = obstacles.first_hit(np.repeat(anchor, v, axis=0), ends).reshape(n, v).min(axis=1)
    hit = t <= 1.0
    if not hit.any():
        return fronds
    scale = t * CLEARANCE
    keep = ~hit if response == "stop" else ~hit | (scale >= MIN_FROND_SCALE)
    shrink = np.flatnonzero(hit & keep)
    if len(shrink):
        base = anchor[shrink][:, None, :]
        fronds.positions[shrink] = base + (fronds.positions[shrink] - base) * scale[shrink,
                                                                                   None, None]
    return fronds.subset(np.flatnonzero(keep))
