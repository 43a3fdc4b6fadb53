"""Phase one: grow the virtual tree of branch nodes (seed GenerateBranches, BuildBranchNodes,
DeviateNode, and the frond rules of section 12.7).

The seed's BuildBranchNodes is recursive; here the same walk runs on an explicit stack so
deep trees cannot hit Python's recursion limit. The order of random draws and of UIDs is
exactly the recursion's: a node's continuation and its whole subtree come first, then each
new branch and its subtree, then the frond.

Random numbers come from a ``random.Random`` owned by the build (Mersenne Twister: the same
sequence on every platform), never the global generator. Vector maths uses plain floats and
``math``: numpy's transcendental functions differ between numpy builds, so keeping growth in
libm is what makes a seed give the same tree on every Blender version.
"""

from __future__ import annotations

import itertools
import math
import random

import numpy as np

from ..model import BEGIN, END, FROND, SEGMENT, Branches, Nodes, nearest_marked_ancestor
from ..numbers import number_text
from ..params import TreeGrowthProperties
from ..vec3 import add as _add, cross as _cross, normalize as _normalize
from ..vec3 import rotate_cs as _rotate_cs
from ..vec3 import scale as _scale
from .shape import BranchState, Shape

# New branches start this many taper steps thinner than their parent (seed fStepScale):
# thin enough to be rotated inside the parent without piercing its skin.
BRANCH_STEP_SCALE = 4.0
# What the new branches at a node are: side branches, a fork that carries its branch on
# (the continuation ended at the split), or the limbs a trunk forks into (trunk_fork_*).
BRANCHES, FORK, LIMBS = "branches", "fork", "limbs"


class TreeTooLargeError(ValueError):
    """Growth would exceed ``max_nodes``."""


def initial_right(direction):
    """Right vector of a root node: direction x the world axis least aligned with it
    (seed GenerateBranches; ties go to X, then Y, as the seed's strict comparisons do)."""
    x, y, z = (abs(c) for c in direction)
    norm, cross = x, (1.0, 0.0, 0.0)
    if norm > y:
        norm, cross = y, (0.0, 1.0, 0.0)
    if norm > z:
        cross = (0.0, 0.0, 1.0)
    return _normalize(_cross(direction, cross))


class _Grower:
    """One growth run: the node columns being filled and the generator that fills them."""

    def __init__(self, p: TreeGrowthProperties, seed: int):
        self.p = p
        self.rng = random.Random(seed)
        self.pos, self.dir, self.right, self.dims = [], [], [], []
        self.type, self.iteration, self.segment, self.parent, self.children = [], [], [], [], []
        self.order = []
        root = p.root_dimensions
        # Taper steps (seed ScalarX/Y/Z): radii reach 0 at Max_Iteration_Count; length
        # shrinks Length_Falloff_Scale times as fast.
        n = p.max_iteration_count
        self.step = (root[0] / n, root[1] / n, root[2] / n * p.length_falloff_scale)
        self.growth_dir = _normalize(tuple(p.growth_dir))
        self.shape = Shape(p, self.step)

    # -- seed ChanceResult / DeviateNode --------------------------------------------------
    def chance(self, percent: float) -> bool:
        return self.rng.random() * 100.0 < percent

    def deviate(self, uid: int, min_cone: float, max_cone: float, rotate: float, turn=None):
        """Bend the node about its right vector by +-[min, max] degrees, then turn it about
        the original (parent) direction by [-rotate/2, rotate/2]; re-orthogonalize right.
        A given ``turn`` (degrees, beyond the chapter) is added to the random turn, and the
        bend keeps its sign, so the turn alone says where around the parent it leans."""
        draw = self.rng.random
        azimuth = min_cone + (max_cone - min_cone) * draw()
        polar = rotate * draw() - rotate / 2.0
        if draw() * 100.0 < 50.0:   # self.chance(50.0), inlined: growth's hot path
            azimuth = -azimuth
        if turn is not None:   # the random turn becomes a jitter about the regular one
            azimuth, polar = abs(azimuth), turn + polar
        normal = self.dir[uid]
        right = self.right[uid]
        t = math.radians(azimuth)   # vec3.rotate, inlined: growth's hot path
        d = _rotate_cs(normal, right, math.cos(t), math.sin(t))
        t = math.radians(polar)   # both turns about the normal share its cosine and sine
        c, s = math.cos(t), math.sin(t)
        d0, d1, d2 = _rotate_cs(d, normal, c, s)
        r0, r1, r2 = _rotate_cs(right, normal, c, s)
        # ortho = d x r, right = normalize(ortho x d), dir = normalize(d): vec3's cross and
        # normalize spelt out (the same operations in the same order).
        o0, o1, o2 = d1 * r2 - d2 * r1, d2 * r0 - d0 * r2, d0 * r1 - d1 * r0
        self.right[uid] = _normalize((o1 * d2 - o2 * d1, o2 * d0 - o0 * d2, o0 * d1 - o1 * d0))
        self.dir[uid] = _normalize((d0, d1, d2))

    # -- node creation -------------------------------------------------------------------
    def new_node(self, kind, parent, position, direction, right, dims, iteration, segment,
                 order):
        uid = len(self.type)
        if uid >= self.p.max_nodes:
            raise TreeTooLargeError(_explosion_message(self.p))
        self.pos.append(position)
        self.dir.append(direction)
        self.right.append(right)
        self.dims.append(dims)
        self.type.append(kind)
        self.iteration.append(iteration)
        self.segment.append(segment)
        self.parent.append(parent)
        self.order.append(order)
        self.children.append([])
        if parent >= 0:
            self.children[parent].append(uid)
        return uid

    def grow(self):
        p = self.p
        direction = _normalize(tuple(p.initial_direction))
        right = initial_right(direction)
        for _ in range(p.initial_branch_count):
            root = self.new_node(BEGIN, -1, (0.0, 0.0, 0.0), direction, right,
                                 tuple(p.root_dimensions), 0, 0, 0)
            if p.initial_branch_count > 1:
                self.deviate(root, p.split_deviation_min_cone, p.split_deviation_max_cone,
                             p.split_deviation_rotate)
            self.build_branch_nodes(root, 0, self.shape.trunk())

    def build_branch_nodes(self, start: int, start_iteration: int, branch: BranchState):
        """The seed's recursive BuildBranchNodes, run on an explicit stack.

        A frame is [node, iteration, stage, new branches left, continuation is END, branch
        state, new branches in all, whorl index, kind of the new branches (BRANCHES, FORK:
        they carry the branch on, LIMBS: a trunk fork's)]; stage 0 makes the continuation, 1
        the new branches (one per visit), 2 the frond."""
        stack = [[start, start_iteration, 0, 0, False, branch, 0, 0, BRANCHES]]
        while stack:
            frame = stack[-1]
            node, iteration, stage, branch = frame[0], frame[1], frame[2], frame[5]
            if stage == 0:
                if self.type[node] == END:
                    stack.pop()
                    continue
                child, new_branches, ends, kind = self.continue_branch(node, iteration, branch)
                frame[2], frame[3], frame[4], frame[6] = 1, new_branches, ends, new_branches
                frame[8] = kind
                if new_branches:
                    # The whorl's number along its branch, taken now: the branches themselves
                    # start after the continuation's whole subtree has grown.
                    frame[7] = branch.whorls
                    branch.whorls += 1
                stack.append([child, iteration + 1, 0, 0, False, branch, 0, 0, BRANCHES])
            elif stage == 1 and frame[3] > 0:
                frame[3] -= 1
                index = frame[6] - frame[3] - 1
                uid, state = self.start_branch(node, iteration, branch, (index, frame[6],
                                               frame[7]), kind=frame[8])
                stack.append([uid, iteration + 1, 0, 0, False, state, 0, 0, BRANCHES])
            else:
                self.maybe_frond(node, iteration, frame[4], branch)
                stack.pop()

    def continue_branch(self, node: int, iteration: int, branch: BranchState):
        """Make the node's continuation child; return it, the number of new branches to
        start beside it, whether the continuation ends the branch, and the new branches'
        kind: FORK (they carry the branch on: the chapter, exactly when it ends at a split),
        LIMBS (a trunk fork's, branches of the trunk) or BRANCHES."""
        p = self.p
        dims = self.dims[node]
        ends = iteration == branch.end
        new_count = 1
        straight = self.shape.straight_trunk and branch.order == 0
        if (iteration < branch.end
                and p.min_split_iteration <= iteration <= p.max_split_iteration
                and p.min_split_size <= dims[0] <= p.max_split_size
                and p.min_split_size <= dims[1] <= p.max_split_size):
            # Three independent draws, in order; the last success wins.
            scale = self.shape.split_scale(branch.order)   # 1 on a trunk, and in the chapter
            draw = self.rng.random   # self.chance, inlined: growth's hot path
            if draw() * 100.0 < p.two_split_chance * scale:
                new_count = 2
            if draw() * 100.0 < p.three_split_chance * scale:
                new_count = 3
            if draw() * 100.0 < p.four_split_chance * scale:
                new_count = 4
            if new_count > 1 and draw() * 100.0 < p.split_end_chance and not straight:
                ends = True
        step = branch.step
        # New branches need room to start four steps thinner than this node.
        room = _can_step(dims, step, BRANCH_STEP_SCALE)
        limbs = self.shape.trunk_fork(branch.order, iteration)
        if not (limbs and iteration < branch.end and room):
            limbs = 0
        elif limbs:
            ends = True                                 # the trunk ends in its limbs
        sx, sy, sz = step
        if not _can_step(dims, step, 1.0):
            ends = True  # too thin or short for another full step
        child_dims = (max(dims[0] - sx, 0.0), max(dims[1] - sy, 0.0), max(dims[2] - sz, 0.0))
        direction = self.dir[node]
        (x, y, z), (dx, dy, dz), length = self.pos[node], direction, dims[2]
        child = self.new_node(END if ends else SEGMENT, node,
                              (x + dx * length, y + dy * length, z + dz * length),
                              direction, self.right[node], child_dims, iteration,
                              self.segment[node] + 1, branch.order)
        if self.rng.random() * 100.0 < p.segment_deviation_chance and not straight:
            self.deviate(child, p.segment_deviation_min_cone, p.segment_deviation_max_cone,
                         p.segment_deviation_rotate)
            # d + parent x w1 + growth x w2, vec3's add and scale spelt out (same order).
            d0, d1, d2 = self.dir[child]
            w1, w2 = p.segdev_parent_weight, p.segdev_growth_dir_weight
            g0, g1, g2 = self.growth_dir
            self.dir[child] = _normalize(((d0 + dx * w1) + g0 * w2, (d1 + dy * w1) + g1 * w2,
                                          (d2 + dz * w1) + g2 * w2))
            # The weights move the direction; keep right orthogonal to it (the seed leaves
            # it as it was, which tilts the next ring - see docs/algorithm.md).
            self.right[child] = _orthonormal_right(self.dir[child], self.right[child])
        if self.shape.gravity:
            self.droop(child, branch.order, dims[2])
        if not room:
            new_count = 1
        if limbs:
            return child, limbs, ends, LIMBS
        return (child, self.shape.split_count(new_count - 1, branch.order), ends,
                FORK if ends else BRANCHES)

    def droop(self, uid: int, order: int, length: float):
        """Gravity on a continuation (beyond the chapter, see shape.py)."""
        d = self.shape.droop(self.dir[uid], order, length, self.dims[uid][0],
                             self.pos[uid][2], self.dims[uid][2])
        if d is not self.dir[uid]:
            self.dir[uid] = d
            self.right[uid] = _orthonormal_right(d, self.right[uid])

    def start_branch(self, node: int, iteration: int, branch: BranchState, place: tuple,
                     kind: str):
        """A BEGIN node four taper steps thinner than its parent (a trunk fork's limb: one),
        bent with the split cone
        (a trunk fork's limbs: by trunk_fork_angle) and, unlike a continuation, not pulled
        toward the parent or growth direction. Returns it and its branch's state.
        ``place``: (index among this node's new branches, their count, the node's whorl
        number); ``kind``: FORK where the parent ends at this split, LIMBS for a trunk
        fork's, else BRANCHES."""
        fork = kind == FORK
        p = self.p
        dims = self.dims[node]
        # A trunk fork's limbs start as thick as the trunk's next segment would: the trunk
        # goes on in them (four steps thinner, they would leave a notch at the fork).
        k = 1.0 if kind == LIMBS else BRANCH_STEP_SCALE
        sx, sy, sz = branch.step
        position = _add(self.pos[node], _scale(self.dir[node], dims[2]))
        chapter_dims = (dims[0] - sx * k, dims[1] - sy * k, dims[2] - sz * k)
        start_dims = self.shape.start_radii(chapter_dims, fork)
        state = self.shape.new_branch_budget(branch, iteration, chapter_dims, start_dims,
                                             position, fork)
        uid = self.new_node(BEGIN, node, position, self.dir[node], self.right[node],
                            start_dims, iteration, 0, state.order)
        turn = self.shape.placement_turn(branch.placed, *place)
        branch.placed += 1
        lo, hi = ((p.trunk_fork_angle, p.trunk_fork_angle) if kind == LIMBS
                  else (p.split_deviation_min_cone, p.split_deviation_max_cone))
        self.deviate(uid, lo, hi, p.split_deviation_rotate, turn)
        if self.shape.gravity:
            self.level_above_ground(uid)
        return uid, state

    def level_above_ground(self, uid: int):
        """A new branch leaning into the ground grows level instead (beyond the chapter,
        with gravity; see shape.py)."""
        d = self.shape.above_ground(self.dir[uid], self.pos[uid][2], self.dims[uid][0],
                                    self.dims[uid][2])
        if d is not self.dir[uid]:
            self.dir[uid] = d
            self.right[uid] = _orthonormal_right(d, self.right[uid])

    def maybe_frond(self, node: int, iteration: int, continuation_ends: bool,
                    branch: BranchState):
        """Seed 12.7: from Min_Frond_Create_Iteration on, a frond with Frond_Create_Chance,
        and always beside a branch end. It sits at the node, with the node's dims. (Beyond
        the chapter, shape.py may keep fronds to the branch's last iterations.)"""
        p = self.p
        if not p.include_fronds or iteration < p.min_frond_create_iteration:
            return
        # self.chance, inlined (growth's hot path): the draw is made either way.
        if not (self.rng.random() * 100.0 < p.frond_create_chance or continuation_ends):
            return
        if not continuation_ends and not self.shape.frond_near_tip(branch, iteration):
            return
        position = self.pos[node]
        if continuation_ends and p.end_frond_at_tip:
            # Beyond the chapter: the frond beside a branch end hangs at the tip itself (the
            # END continuation), so the last segment is not bare wood.
            position = self.pos[next(c for c in self.children[node] if self.type[c] == END)]
        uid = self.new_node(FROND, node, position, self.dir[node], self.right[node],
                            self.dims[node], iteration + 1, 0, self.order[node])
        self.deviate(uid, p.split_deviation_min_cone, p.split_deviation_max_cone,
                     p.split_deviation_rotate)
        # The child list must hold the frond before an END child (the seed's skinning walks
        # the list and stops at the END); without an END it goes last.
        kids = self.children[node]
        kids.pop()
        for i, c in enumerate(kids):
            if self.type[c] == END:
                kids.insert(i, uid)
                break
        else:
            kids.append(uid)


def _can_step(dims, step, steps: float) -> bool:
    """Can a node this size shrink by ``steps`` taper steps and keep a ring?

    The seed tests ``step > dims`` strictly, so a node exactly one step thick gets a child of
    radius 0 - a ring collapsed to a point, whose quads have no area. Its own example
    (line 1290: "Node 5 : X = 0 (end node ...)") makes that node the END instead, which is
    what the relative tolerance on the radii does. Length keeps the seed's strict test."""
    tol = 1e-6
    return (dims[0] - step[0] * steps > step[0] * tol
            and dims[1] - step[1] * steps > step[1] * tol
            and dims[2] >= step[2] * steps)


def _orthonormal_right(direction, right):
    """normalize((direction x right) x direction), the crosses spelt out."""
    d0, d1, d2 = direction
    r0, r1, r2 = right
    o0, o1, o2 = d1 * r2 - d2 * r1, d2 * r0 - d0 * r2, d0 * r1 - d1 * r0
    return _normalize((o1 * d2 - o2 * d1, o2 * d0 - o0 * d2, o0 * d1 - o1 * d0))


def _explosion_message(p: TreeGrowthProperties) -> str:
    t = number_text
    return (f"the tree would have more than max_nodes={t(p.max_nodes)} nodes; it grows from "
            f"max_iteration_count={t(p.max_iteration_count)}, split chances "
            f"two/three/four_split_chance={t(p.two_split_chance)}/{t(p.three_split_chance)}/"
            f"{t(p.four_split_chance)}, the split window min/max_split_iteration="
            f"{t(p.min_split_iteration)}/{t(p.max_split_iteration)}, min_split_size="
            f"{t(p.min_split_size)}, initial_branch_count={t(p.initial_branch_count)} and "
            f"frond_create_chance={t(p.frond_create_chance)}: lower those or raise max_nodes")


def grow(p: TreeGrowthProperties, seed: int) -> tuple[Nodes, Branches]:
    """Grow the virtual tree for validated parameters and a resolved (non-zero) seed."""
    g = _Grower(p, seed)
    g.grow()
    types = np.array(g.type, dtype=np.int8)
    parent = np.array(g.parent, dtype=np.int32)
    begins = np.flatnonzero(types == BEGIN).astype(np.int32)
    branch = _branch_of_nodes(types, parent, begins)
    nodes = Nodes(
        position=_vectors(g.pos),
        direction=_vectors(g.dir),
        right=_vectors(g.right),
        dimensions=_vectors(g.dims),
        type=types,
        iteration=np.array(g.iteration, dtype=np.int32),
        branch_segment=np.array(g.segment, dtype=np.int32),
        parent=parent,
        branch=branch,
        children=g.children,
        order=np.array(g.order, dtype=np.int32),
    )
    branches = Branches(begin=begins, parent_node=parent[begins])
    return nodes, branches


def _vectors(tuples: list) -> np.ndarray:
    """(N, 3) float64 from a list of 3-tuples; fromiter over the flattened floats is ~10x
    faster than np.array on a list of tuples."""
    flat = np.fromiter(itertools.chain.from_iterable(tuples), dtype=np.float64,
                       count=3 * len(tuples))
    return flat.reshape(-1, 3)


def _branch_of_nodes(types, parent, begins):
    """Branch index per node: a BEGIN starts one; SEGMENT, END and FROND nodes belong to
    their parent's branch, i.e. to the nearest BEGIN above them."""
    index_of_begin = np.full(len(types), -1, dtype=np.int32)
    index_of_begin[begins] = np.arange(len(begins), dtype=np.int32)
    return index_of_begin[nearest_marked_ancestor(parent, types == BEGIN)]
