"""Light as vigour (beyond the chapter, with light and light_vigour on): the Borchert-Honda
allocation of Palubicki et al. 2009 (section 4.3) over the trees being settled.

Each year, the buds about to grow (the nodes of that year whose parents are settled)
report the light Q they receive (their exposure in the shade grid; with light_diffuse, the
share of the overcast sky they see, light.py, so a taller neighbour on one side darkens
that side). The light flows to the
root: every node collects the light of the buds above it. Vigour then flows back up from
the root and is split at every node between its continuation (the main axis) and its new
branches (the laterals) in proportion to

    lambda * Q_main    and    (1 - lambda) * Q_lateral,

lambda being the apical control (light_apical_control: above 0.5 the main axis is
favoured). The chapter's tree is the potential tree, the one a bud grows in full light,
so a bud's vigour is taken relative to what the same allocation gives it when every bud
gets the same light: f = v(Q) / v(1). In even light every f is 1 and every shoot is the
chapter's; a bud in relatively more light than its siblings (and its ancestors' siblings)
gets f > 1 and grows a longer shoot (up to light_vigour_max times the chapter's), one in
relatively less gets f < 1, a shorter one, and below light_vigour_stall it stalls: a
continuation ends there, a new branch is not grown. A bud's light is raised to the power
light_vigour_contrast first (1: the paper's, in proportion to the light). After the last
year the same allocation runs once more over the grown tree, from the light its leaves
receive: a branch (not a trunk) whose vigour is below light_vigour_stall is shed, as the
lower limbs of a stand whose light went to its tops. A tree's vigour is its own: shade
moves growth within a tree, toward its lit side, and never from one tree to another.

Only IEEE-exact numpy operations (+ * /, comparisons, np.add.at, which adds in index
order) are used, so the allocation is the same on every numpy build.
"""

from __future__ import annotations

import numpy as np

from ..model import END, FROND, SEGMENT


class Vigour:
    """The allocation for one stand: the node tree (parents, which child is a continuation)
    and its levels by depth, made once; ``allocate`` runs once a year."""

    def __init__(self, parent: np.ndarray, types: np.ndarray, apical_control: float):
        self.parent = parent
        self.main = (types == SEGMENT) | (types == END)     # a continuation of its parent
        self.frond = types == FROND
        self.weight = np.where(self.main, apical_control, 1.0 - apical_control)
        depth = np.zeros(len(parent), dtype=np.int64)
        has_parent = parent >= 0
        while True:        # parents come before their children, so this settles in depth steps
            nxt = np.where(has_parent, depth[np.maximum(parent, 0)] + 1, 0)
            if np.array_equal(nxt, depth):
                break
            depth = nxt
        order = np.argsort(depth, kind="stable")
        cuts = np.searchsorted(depth[order], np.arange(int(depth.max()) + 2))
        self.levels = [order[cuts[d]:cuts[d + 1]] for d in range(int(depth.max()) + 1)]
        self.depth = depth

    def allocate(self, buds: np.ndarray, light: np.ndarray) -> np.ndarray:
        """The vigour f (relative to the chapter's) of each bud, given the light each
        receives; ``buds`` are nodes none of which is an ancestor of another."""
        return self.through(buds, light)[buds]

    def through(self, buds: np.ndarray, light: np.ndarray) -> np.ndarray:
        """The vigour f of every node on the way to the ``buds`` (1 elsewhere)."""
        n = len(self.parent)
        if len(buds) == 0:
            return np.ones(n)
        collected = np.zeros(n)          # light of the buds above each node (Q)
        count = np.zeros(n)              # the same in even light (every bud Q = 1)
        collected[buds] = light
        count[buds] = 1.0
        top = int(self.depth[buds].max())
        for d in range(top, 0, -1):      # basipetal: each level adds itself to its parents
            level = self.levels[d]
            np.add.at(collected, self.parent[level], collected[level])
            np.add.at(count, self.parent[level], count[level])
        # At each node, the weighted light of its children, in light and in even light.
        split = np.zeros(n)
        even = np.zeros(n)
        vigour = np.ones(n)
        for d in range(1, top + 1):      # acropetal: each level takes its share
            level = self.levels[d]
            level = level[count[level] > 0.0]
            w = self.weight[level]
            np.add.at(split, self.parent[level], w * collected[level])
            np.add.at(even, self.parent[level], w * count[level])
        for d in range(1, top + 1):
            level = self.levels[d]
            level = level[count[level] > 0.0]
            q = self.parent[level]
            lit = split[q] > 0.0
            # share in light / share in even light = (Q_c / split) / (N_c / even)
            ratio = np.where(lit, collected[level] * even[q]
                             / np.where(lit, split[q] * count[level], 1.0), 0.0)
            vigour[level] = vigour[q] * ratio
        return vigour
