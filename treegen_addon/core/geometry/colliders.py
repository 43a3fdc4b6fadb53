"""Collision capsules for game physics (beyond the chapter): a few capsules along the bone
chains of the trunk and the limbs thicker than ``collision_radius``, so a character bumps
into the wood and walks through the leaves.

Along each branch (its nodes in growth order, the thick part only: the nodes whose radius
is at least ``collision_radius``) the nodes are cut greedily into runs, each as long as it
can be while it stays straight (every node within ``STRAIGHT`` x the run's radius of the
line from its first to its last node, so the capsule's axis stays inside the branch) and
keeps its taper (its thinnest node at least ``TAPER`` x its thickest). A run's capsule goes
from its first node to its last, with the radius of its thinnest node, so it lies inside
the branch's bark. Runs shorter than their own diameter are merged into the run before
them where the merged run is still straight. When there are more than ``collision_max``,
the thickest are kept (the trunk's base first), so the trunk is covered from the ground up.

Everything is in tree space (metres, Z up, the armature's rest pose); each capsule names the
bone its first node is bound to, so it can follow that bone.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import FROND, TreeModel, nearest_marked_ancestor

STRAIGHT = 0.25      # a run's nodes may stray this many of its radius from its axis
TAPER = 0.7          # a run's thinnest node is at least this fraction of its thickest


@dataclass(frozen=True)
class Capsule:
    """A capsule: the segment ``start``-``end`` (the centres of its two hemispheres) grown
    by ``radius``."""

    start: np.ndarray    # (3,) float64, tree space
    end: np.ndarray      # (3,) float64
    radius: float
    bone: int            # index of the bone it follows (the bone of its first node)
    branch: int          # index of the branch it lies in
    nodes: tuple         # (first, last) node of its run

    @property
    def length(self) -> float:
        """Distance between the hemispheres' centres (glTF's OMI_physics_shape height)."""
        return float(np.linalg.norm(self.end - self.start))

    @property
    def axis(self) -> np.ndarray:
        """Unit vector start -> end."""
        d = self.end - self.start
        return d / max(np.linalg.norm(d), 1e-12)

    @property
    def centre(self) -> np.ndarray:
        return (self.start + self.end) / 2.0


def node_radius(model: TreeModel) -> np.ndarray:
    """Per node, the smaller of its ring's two ellipse radii (what the bark is at least)."""
    return model.nodes.dimensions[:, :2].min(axis=1)


def node_bone(model: TreeModel) -> np.ndarray:
    """Per node, the bone it is bound to: the bone at the node or at its nearest ancestor
    with one (every branch's BEGIN node has one, so it is on the node's branch)."""
    nodes, bones = model.nodes, model.bones
    at = np.full(len(nodes), -1, np.int64)
    at[bones.node] = np.arange(len(bones))
    up = nearest_marked_ancestor(nodes.parent, at >= 0)
    return np.where(up >= 0, at[up], -1)


def _straight(points: np.ndarray, tolerance: float) -> bool:
    """Whether every point lies within ``tolerance`` of the line through the first and the
    last."""
    v = points - points[0]
    d = v[-1]
    length2 = float(d @ d)
    if length2 < 1e-24:
        return bool((np.einsum("ij,ij->i", v, v) <= tolerance * tolerance).all())
    along = v @ d
    off2 = np.einsum("ij,ij->i", v, v) - along * along / length2
    return bool((off2 <= tolerance * tolerance).all())


def _runs(chain: np.ndarray, pos: np.ndarray, radius: np.ndarray) -> list:
    """Greedy runs over one branch's thick nodes ``chain``: (first, last) positions in it."""
    runs, i = [], 0
    while i < len(chain) - 1:
        j = i + 1
        while j + 1 < len(chain):
            span = chain[i:j + 2]
            r = radius[span]
            if r.min() < TAPER * r.max() or not _straight(pos[span], STRAIGHT * r.min()):
                break
            j += 1
        runs.append([i, j])
        i = j
    merged = []
    for run in runs:
        if merged:
            span = chain[merged[-1][0]:run[1] + 1]
            first, last = chain[run[0]], chain[run[1]]
            short = np.linalg.norm(pos[last] - pos[first]) < 2.0 * radius[span].min()
            if short and _straight(pos[span], STRAIGHT * radius[span].min()):
                merged[-1][1] = run[1]
                continue
        merged.append(run)
    return merged


def tree_capsules(model: TreeModel, min_radius: float, max_count: int) -> list:
    """The tree's capsules (see the module docstring), by branch and along it."""
    nodes = model.nodes
    radius = node_radius(model)
    bone_of = node_bone(model)
    wood = np.flatnonzero(nodes.type != FROND)
    by_branch = wood[np.argsort(nodes.branch[wood], kind="stable")]   # UID order inside
    starts = np.searchsorted(nodes.branch[by_branch], np.arange(len(model.branches.begin) + 1))
    found = []
    # Only branches whose base is thick enough (a branch tapers, so the rest never is).
    for branch in np.flatnonzero(radius[model.branches.begin] >= min_radius).tolist():
        chain = by_branch[starts[branch]:starts[branch + 1]]
        thick = radius[chain] >= min_radius
        stop = int(np.argmin(thick)) if not thick.all() else len(chain)
        chain = chain[:stop]
        for first, last in _runs(chain, nodes.position, radius):
            span = chain[first:last + 1]
            a, b = int(chain[first]), int(chain[last])
            found.append(Capsule(start=nodes.position[a].copy(), end=nodes.position[b].copy(),
                                 radius=float(radius[span].min()), bone=int(bone_of[a]),
                                 branch=branch, nodes=(a, b)))
    # The thickest first (a stable sort: on a tie the trunk and the lower run win).
    keep = sorted(range(len(found)), key=lambda k: -found[k].radius)[:max_count]
    return [found[k] for k in sorted(keep)]
