"""Which nodes become bones, their rest matrices and their parents (seed BuildNode)."""

from __future__ import annotations

import numpy as np

from ..model import BEGIN, END, FROND, SEGMENT, Nodes, Skeleton, nearest_marked_ancestor

# Blender drops zero-length bones when leaving edit mode; a bone whose branch ends where it
# starts gets this length along its node's direction instead.
MIN_BONE_LENGTH = 1e-4


def bone_nodes(nodes: Nodes, bone_resolution: int) -> np.ndarray:
    """Mask of bone nodes: every BEGIN, and every SEGMENT whose branch segment index is a
    multiple of Bone_Resolution; never an END or a FROND."""
    t = nodes.type
    return (t == BEGIN) | ((t == SEGMENT) & (nodes.branch_segment % bone_resolution == 0))


def thin_to_budget(nodes: Nodes, is_bone: np.ndarray, max_bones: int) -> np.ndarray:
    """A bone mask with exactly ``max_bones`` bones (when there are more).

    First the spacing gets coarser where branches are thin: SEGMENT bones go, thinnest node
    first. If every branch is down to its BEGIN bone and there are still too many, the
    smallest branches' bones are merged into their parent's (their nodes then follow the
    bone governing the node they grow from). Trunk roots always keep their bone."""
    mask = is_bone.copy()
    excess = int(mask.sum()) - max_bones
    if max_bones <= 0 or excess <= 0:
        return mask
    thickness = nodes.dimensions[:, 0]
    uid = np.arange(len(nodes))
    segment_bones = np.flatnonzero(mask & (nodes.type == SEGMENT))
    order = segment_bones[np.lexsort((-uid[segment_bones], thickness[segment_bones]))]
    drop = order[:excess]
    mask[drop] = False
    excess -= len(drop)
    if excess > 0:
        starts = np.flatnonzero(mask & (nodes.type == BEGIN) & (nodes.parent >= 0))
        order = starts[np.lexsort((-uid[starts], thickness[starts]))]
        mask[order[:excess]] = False
    return mask


def governing_bone(nodes: Nodes, is_bone: np.ndarray) -> np.ndarray:
    """Per node, the index of the bone that moves it: its own bone, or else its parent's
    governing bone (the last bone on the path from the root)."""
    bone_index = np.cumsum(is_bone) - 1
    return bone_index[nearest_marked_ancestor(nodes.parent, is_bone)].astype(np.int32)


def chain_order(nodes: Nodes) -> np.ndarray:
    """The branch nodes (all but fronds) sorted by branch, then along the branch."""
    uids = np.flatnonzero(nodes.type != FROND)
    return uids[np.lexsort((uids, nodes.branch[uids]))]


def build_skeleton(nodes: Nodes, bone_resolution: int,
                   max_bones: int = 0) -> tuple[Skeleton, np.ndarray]:
    """The bones and, per node, the index of its governing bone. ``max_bones`` > 0 thins
    the skeleton to that budget (see thin_to_budget)."""
    is_bone = thin_to_budget(nodes, bone_nodes(nodes, bone_resolution), max_bones)
    governing = governing_bone(nodes, is_bone)
    bone_uid = np.flatnonzero(is_bone).astype(np.int32)

    head = nodes.position[bone_uid]
    tail = nodes.position[_next_bone_or_end(nodes, is_bone)[bone_uid]]
    short = np.linalg.norm(tail - head, axis=1) < MIN_BONE_LENGTH
    tail[short] = head[short] + nodes.direction[bone_uid[short]] * MIN_BONE_LENGTH

    parent_node = nodes.parent[bone_uid]
    parent = np.where(parent_node >= 0, governing[np.maximum(parent_node, 0)], -1)
    parent = parent.astype(np.int32)
    is_segment = nodes.type[bone_uid] == SEGMENT
    connected = is_segment & (parent >= 0)
    connected[connected] = np.all(tail[parent[connected]] == head[connected], axis=1)

    skeleton = Skeleton(
        names=[f"Branch_{u}" for u in _uids(nodes, bone_uid).tolist()],
        node=bone_uid,
        branch=nodes.branch[bone_uid],
        parent=parent,
        connected=connected,
        head=head,
        tail=tail,
        matrix=_rest_matrices(head, tail, nodes.right[bone_uid]),
        iteration=nodes.iteration[bone_uid],
    )
    return skeleton, governing


def _uids(nodes: Nodes, rows: np.ndarray) -> np.ndarray:
    """The UIDs of node rows: the rows themselves, or the full tree's UIDs of nodes that
    surroundings thinned (core/growth/surroundings.py), so a bone keeps its name."""
    return rows if nodes.uid is None else nodes.uid[rows]


def _next_bone_or_end(nodes: Nodes, is_bone: np.ndarray) -> np.ndarray:
    """Per node uid (defined for branch nodes), the uid of the next bone node or END node
    after it along its branch - where a bone starting there has its tail."""
    order = chain_order(nodes)
    target = is_bone[order] | (nodes.type[order] == END)
    m = len(order)
    pos = np.where(target, np.arange(m), m)
    # Minimum over strictly later positions; every branch ends with an END, so the next
    # target never lies in another branch.
    later = np.minimum.accumulate(pos[::-1])[::-1]
    next_pos = np.append(later[1:], m)
    out = np.full(len(nodes), -1, dtype=np.int64)
    valid = next_pos < m
    out[order[valid]] = order[next_pos[valid]]
    return out


def _rest_matrices(head, tail, right) -> np.ndarray:
    """Blender bone matrices: Y along the bone, X the node's right vector made orthogonal
    to it, Z = X x Y (the seed's frame: X = right, Z = direction, rolled onto Blender's
    Y-along-the-bone convention)."""
    y = tail - head
    y /= np.linalg.norm(y, axis=1, keepdims=True)
    x = right - np.sum(right * y, axis=1, keepdims=True) * y
    xn = np.linalg.norm(x, axis=1, keepdims=True)
    bad = xn[:, 0] < 1e-9
    if np.any(bad):  # right parallel to the bone: any perpendicular will do
        alt = np.where(np.abs(y[bad, 0:1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
        x[bad] = alt - np.sum(alt * y[bad], axis=1, keepdims=True) * y[bad]
        xn[bad] = np.linalg.norm(x[bad], axis=1, keepdims=True)
    x /= xn
    z = np.cross(x, y)
    mat = np.zeros((len(head), 4, 4))
    mat[:, :3, 0] = x
    mat[:, :3, 1] = y
    mat[:, :3, 2] = z
    mat[:, :3, 3] = head
    mat[:, 3, 3] = 1.0
    return mat


def node_arc(nodes: Nodes) -> tuple[np.ndarray, np.ndarray]:
    """Per branch node, its distance along its branch from the branch's BEGIN node, and the
    branch's whole length (per node). Fronds get their parent's values."""
    n = len(nodes)
    order = chain_order(nodes)          # by branch, then along it (UIDs grow along a branch)
    seg = np.zeros(n)
    inner = order[nodes.type[order] != BEGIN]
    seg[inner] = np.linalg.norm(nodes.position[inner] - nodes.position[nodes.parent[inner]],
                                axis=1)
    run = np.cumsum(seg[order])
    first = nodes.type[order] == BEGIN
    base = np.maximum.accumulate(np.where(first, np.arange(len(order)), 0))
    arc_sorted = run - run[base]
    arc = np.zeros(n)
    arc[order] = arc_sorted
    length_per_branch = np.zeros(int(nodes.branch.max()) + 1 if n else 0)
    np.maximum.at(length_per_branch, nodes.branch[order], arc_sorted)
    length = length_per_branch[nodes.branch]
    frond = np.flatnonzero(nodes.type == FROND)
    arc[frond] = arc[nodes.parent[frond]]
    return arc, length
