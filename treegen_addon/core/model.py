"""The tree model: plain arrays that the Blender writers turn into data.

Everything here is in tree space (the armature's rest pose): metres, Z up, right-handed.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

# Node types, with the seed's values (BranchNodeType).
BEGIN, SEGMENT, END, FROND = 1, 2, 3, 4
TYPE_NAMES = {BEGIN: "BEGIN", SEGMENT: "SEGMENT", END: "END", FROND: "FROND"}


def nearest_marked_ancestor(parent: np.ndarray, marked: np.ndarray) -> np.ndarray:
    """Per node, the nearest node at or above it (towards the root) that is ``marked``;
    -1 where there is none. Pointer jumping: log2(depth) array passes, no per-node loop."""
    n = len(parent)
    idx = np.arange(n)
    # up[i]: i itself once decided (marked), else the next node to look at (-1: none).
    up = np.where(marked, idx, parent).astype(np.int64)
    done = marked | (parent < 0)
    while not done.all():
        open_ = np.flatnonzero(~done)
        nxt = up[open_]
        up[open_] = up[nxt]
        done[open_] = done[nxt]
    return up


@dataclass
class Nodes:
    """The virtual tree (seed phase one). Index == UID == creation order."""

    position: np.ndarray        # (N, 3) float64
    direction: np.ndarray       # (N, 3) float64, unit: the node's local Z
    right: np.ndarray           # (N, 3) float64, unit, orthogonal to direction: local X
    dimensions: np.ndarray      # (N, 3) float64: ellipse radii x, y and segment length z
    type: np.ndarray            # (N,) int8: BEGIN / SEGMENT / END / FROND
    iteration: np.ndarray       # (N,) int32
    branch_segment: np.ndarray  # (N,) int32: index along the branch, 0 at BEGIN
    parent: np.ndarray          # (N,) int32, -1 for a trunk's root
    branch: np.ndarray          # (N,) int32: index of the branch the node belongs to
    children: list              # children[i]: child UIDs in the seed's child-list order
    order: np.ndarray           # (N,) int32: branch order, 0 on a trunk, parent's + 1 on a
                                #   branch (a frond: its node's); beyond the chapter
    uid: np.ndarray | None = None   # (N,) int64: each node's UID in the full grown tree
                                #   where surroundings removed nodes (None: the index)

    def __len__(self) -> int:
        return len(self.type)


@dataclass
class Branches:
    """One entry per branch (per BEGIN node), in the order of their BEGIN UIDs."""

    begin: np.ndarray           # (Nb,) int32: UID of the BEGIN node
    parent_node: np.ndarray     # (Nb,) int32: node the branch grows from (-1 for a trunk)


@dataclass
class Skeleton:
    """Bones (seed BuildNode): one per BEGIN node and per SEGMENT node whose branch segment
    is a multiple of Bone_Resolution. Order: bone UID order, so a parent precedes its child."""

    names: list                 # "Branch_<uid>"
    node: np.ndarray            # (B,) int32: UID of the node the bone sits at
    branch: np.ndarray          # (B,) int32: branch index
    parent: np.ndarray          # (B,) int32: parent bone index, -1 for a trunk's root bone
    connected: np.ndarray       # (B,) bool: head coincides with the parent's tail
    head: np.ndarray            # (B, 3) float64
    tail: np.ndarray            # (B, 3) float64
    matrix: np.ndarray          # (B, 4, 4) float64 rest matrix, Blender convention:
                                #   column Y = head->tail, column X = node right, Z = X x Y
    iteration: np.ndarray       # (B,) int32: iteration of the bone's node (drives the wind)

    def __len__(self) -> int:
        return len(self.names)

    @property
    def z_axis(self) -> np.ndarray:
        """(B, 3) bone Z axes, for EditBone.align_roll."""
        return self.matrix[:, :3, 2]


@dataclass
class MeshArrays:
    """Flat arrays for Blender's foreach_set. Vertices and faces are grouped by branch."""

    positions: np.ndarray       # (V, 3) float32, tree space
    triangles: np.ndarray       # (T, 3) int32, counter-clockwise seen from outside
    corner_uv: np.ndarray       # (T*3, 2) float32, one UV per face corner
    material_index: np.ndarray  # (T,) int32: 0 bark, 1 leaves
    smooth: np.ndarray          # (T,) bool: bark smooth, fronds flat
    vertex_bone: np.ndarray     # (V,) int32: the one bone each vertex is bound to (weight 1)
    vertex_node: np.ndarray     # (V,) int32: the node each vertex was made for
    branch_vertex_range: np.ndarray  # (Nb, 2) int64: start, count of each branch's vertices
    branch_face_range: np.ndarray    # (Nb, 2) int64: start, count of each branch's triangles
    # Engine data beyond the chapter (None when its option is off):
    wind_color: np.ndarray | None = None    # (V, 4) float32 shader-wind colour (vertex_wind.py)
    wind_uv: np.ndarray | None = None       # (V, 2) float32 shader-wind second UV
    skin_bones: np.ndarray | None = None    # (V, 4) int32 bones of blended joints (skin.py),
    skin_weights: np.ndarray | None = None  # (V, 4) float32 their weights, sorted, sum 1

    @property
    def vertex_count(self) -> int:
        return len(self.positions)

    @property
    def triangle_count(self) -> int:
        return len(self.triangles)


@dataclass
class WindKeys:
    """Sway keys (seed BuildNodeAnimation): per bone, rotations relative to rest in the
    bone's own rest space. The first key equals the last, so a cyclic curve loops."""

    times: np.ndarray           # (K,) float64 seconds, 0 .. period
    quaternions: np.ndarray     # (B, K, 4) float64 (w, x, y, z)
    period: float
    axis: np.ndarray            # (3,) float64 sway axis in tree space (up x wind)
    name: str = "breeze"        # the clip (core/clip_list.py): calm, breeze or storm
    # The layered wind (core/motion/layered_wind.py) also hands on, per bone, the axis it
    # turns about in its rest space (up x wind, or the cross-wind axis) and the exact rate
    # of its angle at each key, which the Bezier handles carry; None: the chapter's keys,
    # every bone about ``axis``, handles fitted by blender/animation.py.
    local_axes: np.ndarray | None = None    # (B, 3) float64 unit axes in rest space
    rates: np.ndarray | None = None         # (B, K) float64 radians per second


@dataclass
class GrowKeys:
    """The Grow clip (core/motion/grow_clip.py): per bone, its uniform pose scale over the clip,
    relative to its parent's (scale is inherited), from a seedling to the rest pose (the
    last key is exactly 1)."""

    times: np.ndarray           # (K,) float64 seconds, 0 .. duration
    scales: np.ndarray          # (B, K) float64 local uniform scale
    world: np.ndarray           # (B, K) float64 the world scale each bone is keyed to reach
    duration: float
    name: str = "grow"


@dataclass
class TreeModel:
    params: object
    nodes: Nodes
    branches: Branches
    bones: Skeleton
    mesh: MeshArrays
    wind: WindKeys | None
    # Every clip in animation_clips order (WindKeys, GrowKeys); wind is the first wind clip.
    clips: list = field(default_factory=list)
    lods: list = field(default_factory=list)   # MeshArrays of levels 1..N; mesh is level 0
    stats: dict = field(default_factory=dict)
