"""Growth rules beyond the chapter: droop, branch length budgets, crown envelopes, branch
placement and a dominant trunk.

``virtual_tree.py`` is the chapter; it calls this module at a few named points, each a no-op when
its parameters are at their defaults, so the chapter's tree stays bit-identical:

* :meth:`Shape.new_branch_budget` - the iteration budget (and so the taper) of a new
  branch, and :meth:`Shape.start_radii` its start thickness;
* :meth:`Shape.placement_turn` - the turn of a new branch about its parent (random in the
  chapter), and :meth:`Shape.split_count` - how many start at a whorl;
* :meth:`Shape.split_scale` - the split chances by branch order;
* :meth:`Shape.droop` - the pull of gravity on a continuation's direction;
* :meth:`Shape.frond_near_tip` - whether a frond may grow so far from its branch's end;
* :attr:`Shape.straight_trunk` - the trunk keeps its line and is never ended by a split;
* :meth:`Shape.trunk_fork` - the trunk ends in a fork of limbs at a chosen iteration.

The exact rules are stated in docs/algorithm.md, "Beyond the chapter". Vector maths uses
``math`` on tuples, as growth.py does, for the same bit-for-bit reasons.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .. import vec3
from ..params import TreeGrowthProperties

DOWN = (0.0, 0.0, -1.0)
UP = (0.0, 0.0, 1.0)


@dataclass
class BranchState:
    """What growth knows about the branch a node belongs to.

    ``order``: 0 for a trunk, parent's + 1 for a branch. ``end``: the iteration at which the
    branch ends (the chapter: Max_Iteration_Count for every branch). ``step``: the taper step
    (radius x, radius y, length) each continuation shrinks by (the chapter: one global step).
    ``placed`` / ``whorls``: branches started from it so far, and its nodes that split.
    """

    order: int
    end: int
    step: tuple
    placed: int = 0
    whorls: int = 0


# Weber-Penn's ShapeRatio: the length of a branch relative to the longest, by its position
# ``ratio`` on the crown (1 at the crown's base, 0 at the tree's top).
SHAPE_RATIOS = {
    "conical": lambda r: 0.2 + 0.8 * r,
    "spherical": lambda r: 0.2 + 0.8 * math.sin(math.pi * r),
    "hemispherical": lambda r: 0.2 + 0.8 * math.sin(0.5 * math.pi * r),
    "cylindrical": lambda r: 1.0,
    "tapered_cylindrical": lambda r: 0.5 + 0.5 * r,
    "flame": lambda r: r / 0.7 if r <= 0.7 else (1.0 - r) / 0.3,
    "inverse_conical": lambda r: 1.0 - 0.8 * r,
    "tend_flame": lambda r: 0.5 + 0.5 * r / 0.7 if r <= 0.7 else 0.5 + 0.5 * (1.0 - r) / 0.3,
}


class Shape:
    """The rules beyond the chapter for one growth run (parameters resolved once)."""

    def __init__(self, p: TreeGrowthProperties, step: tuple):
        self.p = p
        self.step = step
        self.ratios = (p.length_ratio_1, p.length_ratio_2, p.length_ratio_3)
        self.budgets = p.crown_shape != "none" or any(r != 1.0 for r in self.ratios)
        self.straight_trunk = p.dominant_trunk
        self.placement = p.branch_placement
        self.gravity = p.gravity
        self.root_radius = p.root_dimensions[0]
        self.axis = vec3.normalize(tuple(p.initial_direction))
        self.height, self.crown_base = _trunk_heights(p, step)

    # -- budgets -----------------------------------------------------------------------
    def trunk(self) -> BranchState:
        return BranchState(0, self.p.max_iteration_count, self.step)

    def new_branch_budget(self, parent: BranchState, iteration: int, dims: tuple,
                          radii: tuple, position: tuple, fork: bool) -> BranchState:
        """The state of a branch started at ``iteration`` beside a node of ``parent``, at
        ``position``, with the chapter's start ``dims`` and its own start ``radii`` (see
        start_radii). The chapter: the parent's end and step. A ``fork`` (the parent ends
        at this split) carries the parent on: same order, end and step."""
        if fork:
            return BranchState(parent.order, parent.end, parent.step)
        order = parent.order + 1
        if not self.budgets:
            return BranchState(order, parent.end, parent.step)
        fraction = self.ratios[min(order, 3) - 1]
        if order == 1:
            fraction *= self.envelope(position)
        if fraction >= 1.0:
            return BranchState(order, parent.end, parent.step)
        # A share of what the parent has left, but never longer than the chapter's branch
        # (which runs until the parent's end or until its radius runs out).
        step = parent.step
        natural = min(parent.end - iteration, dims[0] / step[0], dims[1] / step[1])
        share = math.floor(fraction * (parent.end - iteration) + 0.5)
        budget = max(1, int(min(share, math.floor(natural))))
        # Taper to a point in exactly ``budget`` continuations.
        k = max(radii[0] / (step[0] * budget), radii[1] / (step[1] * budget))
        return BranchState(order, iteration + budget, (step[0] * k, step[1] * k, step[2] * k))

    def envelope(self, position: tuple) -> float:
        """The crown shape's ratio for a branch starting at ``position`` (height along the
        trunk's initial direction, relative to the crown between its base and the top)."""
        shape = SHAPE_RATIOS.get(self.p.crown_shape)
        if shape is None:
            return 1.0
        h = vec3.dot(position, self.axis)
        span = self.height - self.crown_base
        ratio = (self.height - h) / span if span > 0 else 0.0
        return max(0.0, shape(min(1.0, max(0.0, ratio))))

    # -- placement ---------------------------------------------------------------------
    def placement_turn(self, placed: int, index: int, count: int, whorl: int):
        """The turn (degrees) of a new branch about its parent, or None for the chapter's
        random turn. ``placed``: branches already started from this parent branch;
        ``index`` / ``count``: this branch's place among those started at this node;
        ``whorl``: the node's number among the parent branch's splitting nodes, from its
        base."""
        if self.placement == "spiral":
            return (placed * self.p.divergence_angle) % 360.0
        if self.placement == "whorl":
            return (whorl * self.p.divergence_angle + index * 360.0 / count) % 360.0
        return None

    def split_count(self, count: int, order: int) -> int:
        """New branches at a splitting node: whorl_branches on a trunk in whorl placement,
        if set; else the split chances' count."""
        if (self.placement == "whorl" and self.p.whorl_branches > 0 and count > 0
                and order == 0):
            return self.p.whorl_branches
        return count

    def trunk_fork(self, order: int, iteration: int) -> int:
        """New branches a trunk line (order 0) forks into at this node, ending there (0: no
        forced fork). The limbs carry the trunk's order on, as a split that ends its branch
        does, but start after trunk_fork_iteration, so they do not fork again."""
        if (order == 0 and self.p.trunk_fork_iteration > 0
                and iteration == self.p.trunk_fork_iteration):
            return self.p.trunk_fork_branches
        return 0

    def start_radii(self, dims: tuple, fork: bool) -> tuple:
        """A new branch's start dims: the chapter's radii times branch_radius_scale (a fork
        carries its parent on at the chapter's radii); the length is the chapter's."""
        scale = self.p.branch_radius_scale
        if scale == 1.0 or fork:
            return dims
        return (dims[0] * scale, dims[1] * scale, dims[2])

    # -- fronds ------------------------------------------------------------------------
    def frond_near_tip(self, branch: BranchState, iteration: int) -> bool:
        """Whether a frond may grow at a node being grown with ``iteration`` on ``branch``:
        always in the chapter; with frond_tip_iterations = n > 0 only on the branch's last
        n nodes before its END (the needles of a pine's last years of shoot). A node is
        grown with its own iteration + 1 (the root and its first child share 0), and the
        END's is the branch's end, so the last n nodes are grown with end - n + 1 .. end."""
        n = self.p.frond_tip_iterations
        return n <= 0 or branch.end - iteration < n

    def split_scale(self, order: int) -> float:
        """Factor on the split chances of a node of this order (1 for the chapter)."""
        return self.p.split_chance_by_order ** order

    # -- gravity -----------------------------------------------------------------------
    def droop(self, direction: tuple, order: int, length: float, radius: float,
              height: float, next_length: float) -> tuple:
        """``direction`` turned toward the ground by gravity x length x thinness degrees
        (toward the sky for negative gravity), stopping at straight down (up). The trunk
        (order 0) and wood as thick as the trunk's root are not bent. A node at ``height``
        whose next segment (``next_length``) would take its underside (``radius`` below
        its axis) under the ground grows level."""
        if self.gravity == 0.0 or order == 0:
            return direction
        thinness = max(0.0, 1.0 - radius / self.root_radius)
        angle = abs(self.gravity) * length * thinness
        target = DOWN if self.gravity > 0 else UP
        return self.above_ground(turn_toward(direction, target, angle), height, radius,
                                 next_length)

    def above_ground(self, direction: tuple, height: float, radius: float,
                     length: float) -> tuple:
        """``direction``, or made level where a segment of ``length`` along it from a node
        at ``height`` would take the wood's underside (``radius`` below its axis) under the
        ground. Only with gravity: the chapter lets wood go where it grows."""
        if self.gravity == 0.0 or direction[2] >= 0.0:
            return direction
        if height - radius + direction[2] * length >= 0.0 or not (direction[0] or direction[1]):
            return direction
        return vec3.normalize((direction[0], direction[1], 0.0))


def turn_toward(direction: tuple, target: tuple, angle_deg: float) -> tuple:
    """Rotate the unit ``direction`` toward the unit ``target`` by ``angle_deg``, no further
    than reaching it."""
    # vec3's cross, dot, scale and rotate spelt out (the same operations in the same order,
    # so the same bits): gravity calls this for every continuation.
    d0, d1, d2 = direction
    t0, t1, t2 = target
    a0, a1, a2 = d1 * t2 - d2 * t1, d2 * t0 - d0 * t2, d0 * t1 - d1 * t0
    n = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
    if n < 1e-12 or angle_deg <= 0.0:
        return direction   # already there (or exactly opposite: no preferred side)
    between = math.degrees(math.acos(max(-1.0, min(1.0, d0 * t0 + d1 * t1 + d2 * t2))))
    s = 1.0 / n
    t = math.radians(min(angle_deg, between))
    return vec3.normalize(vec3.rotate_cs(direction, (a0 * s, a1 * s, a2 * s),
                                         math.cos(t), math.sin(t)))


def _trunk_heights(p: TreeGrowthProperties, step: tuple) -> tuple[float, float]:
    """The height of a straight trunk (the sum of its segment lengths, each one length step
    shorter than the one before, down to Max_Iteration_Count) and the height at which it
    may first split (Min_Split_Iteration): the crown envelope's top and base."""
    # Segment i is root length - i length steps; the END ends segment Max_Iteration_Count.
    lengths = [max(0.0, p.root_dimensions[2] - i * step[2])
               for i in range(p.max_iteration_count + 1)]
    # The first new branch can start on top of the node of Min_Split_Iteration, which is the
    # (Min_Split_Iteration + 2)-th trunk node (the root and its first child share iteration 0).
    base = sum(lengths[:min(p.min_split_iteration + 1, len(lengths))])
    return sum(lengths), base
