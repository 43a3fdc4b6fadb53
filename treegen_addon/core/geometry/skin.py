"""Smooth joints: skin weights blended across each joint, so a swaying branch bends instead of
hinging (beyond the chapter; the chapter's skin is rigid, ``mesh.vertex_bone`` weight 1).

Lengths are measured along a branch (``skeleton.node_arc``). At a joint inside a branch
(a bone and the continuation bone after it) the blend is symmetric: over a length L on
either side the weight goes linearly from the bone before to the bone after, half and half
at the joint's ring, L = smooth_joints x the shorter of the two bones. Where a branch starts
from its parent (its first bone), the blend lies on the branch only, from all-parent at its
first ring to all-own at L = smooth_joints x its first bone: the parent's wood never follows
a side branch. Since L is at most half a bone, the two zones of a bone never overlap, so a
vertex has at most two influences (the format allows four). Leaves take the weights of the
branch point they grow from, so they stay attached to the bark that carries them.
"""

from __future__ import annotations

import numpy as np

from ..model import FROND, MeshArrays, Nodes, Skeleton
from .skeleton import _next_bone_or_end, node_arc

INFLUENCES = 4


def node_weights(nodes: Nodes, bones: Skeleton, governing: np.ndarray,
                 blend: float) -> tuple[np.ndarray, np.ndarray]:
    """Per node, (N, 3) bones (own, before, after) and (N, 3) weights summing to 1; a
    missing partner has weight 0 and bone = own."""
    n = len(nodes)
    arc, _ = node_arc(nodes)
    is_bone = np.zeros(n, bool)
    is_bone[bones.node] = True
    tail_node = _next_bone_or_end(nodes, is_bone)[bones.node]
    length = np.where(tail_node >= 0, arc[np.maximum(tail_node, 0)] - arc[bones.node], 0.0)
    parent = bones.parent
    same = (parent >= 0) & (bones.branch[np.maximum(parent, 0)] == bones.branch)
    after = np.full(len(bones), -1)
    children = np.flatnonzero(same)
    after[parent[children]] = children         # a bone has at most one continuation

    g = governing.astype(np.int64)
    own = g.copy()
    w_before = np.zeros(n)
    w_after = np.zeros(n)
    on_branch = (nodes.type != FROND) & (nodes.branch == bones.branch[g])

    # Zone after the bone's head: toward the parent bone.
    pb = parent[g]
    has_parent = on_branch & (pb >= 0)
    ell_parent = length[np.maximum(pb, 0)]
    span = np.where(same[g], blend * np.minimum(ell_parent, length[g]), blend * length[g])
    d = arc - arc[bones.node[g]]
    inside = has_parent & (span > 0) & (d >= 0) & (d < span)
    peak = np.where(same[g], 0.5, 1.0)
    w_before[inside] = (peak * (1.0 - d / np.where(span > 0, span, 1.0)))[inside]
    # Zone before the bone's tail: toward the continuation bone.
    c = after[g]
    has_after = on_branch & (c >= 0)
    cc = np.maximum(c, 0)
    span_after = blend * np.minimum(length[g], length[cc])
    e = arc[bones.node[cc]] - arc
    inside = has_after & (span_after > 0) & (e > 0) & (e < span_after)
    w_after[inside] = (0.5 * (1.0 - e / np.where(span_after > 0, span_after, 1.0)))[inside]

    frond = np.flatnonzero(nodes.type == FROND)
    host = nodes.parent[frond]
    w_before[frond], w_after[frond] = w_before[host], w_after[host]
    before_bone = np.where(pb >= 0, pb, own)
    after_bone = np.where(c >= 0, c, own)
    before_bone[frond], after_bone[frond] = before_bone[host], after_bone[host]
    own[frond] = own[host]
    bone3 = np.stack([own, before_bone, after_bone], axis=1)
    w3 = np.stack([1.0 - w_before - w_after, w_before, w_after], axis=1)
    return bone3, w3


def vertex_skin(mesh: MeshArrays, bone3: np.ndarray, w3: np.ndarray):
    """(V, 4) int32 bones and (V, 4) float32 weights: sorted by weight, largest first, unused
    slots bone 0 with weight 0, each row summing to 1 in float32."""
    b = bone3[mesh.vertex_node]
    w = w3[mesh.vertex_node]
    order = np.argsort(-w, axis=1, kind="stable")
    b = np.take_along_axis(b, order, axis=1)
    w = np.take_along_axis(w, order, axis=1)
    bones = np.zeros((mesh.vertex_count, INFLUENCES), np.int32)
    weights = np.zeros((mesh.vertex_count, INFLUENCES), np.float32)
    used = w > 0
    bones[:, :3] = np.where(used, b, 0)
    weights[:, :3] = np.where(used, w, 0.0)
    weights[:, 0] = np.float32(1.0) - weights[:, 1:].sum(axis=1, dtype=np.float32)
    return bones, weights


def with_smooth_joints(meshes: list, nodes: Nodes, bones: Skeleton, governing: np.ndarray,
                       blend: float) -> None:
    """Fill ``skin_bones`` and ``skin_weights`` of each mesh."""
    bone3, w3 = node_weights(nodes, bones, governing, blend)
    for mesh in meshes:
        mesh.skin_bones, mesh.skin_weights = vertex_skin(mesh, bone3, w3)
