"""Smooth joints (core/geometry/skin.py): weights sum to 1, at most four influences sorted as glTF
expects, the blend rule recomputed along branches, leaves weighted as their branch point,
and rigid skin (the chapter's) when the option is off."""

from __future__ import annotations

import numpy as np
import pytest

from tests.helpers.trees import grow
from treegen_addon.core import BEGIN, FROND, SEGMENT

CASES = {"default": {}, "fine": dict(bone_resolution=1, max_iteration_count=16,
                                      two_split_chance=40.0, min_split_size=0.02),
         "budget_lod": dict(max_iteration_count=18, two_split_chance=40.0,
                            min_split_size=0.02, max_bones=30, lod=2, bone_resolution=2)}


@pytest.fixture(scope="module", params=sorted(CASES))
def tree(request):
    return grow(5, smooth_joints=0.5, **CASES[request.param])


def test_rigid_by_default():
    m = grow(5)
    assert m.mesh.skin_bones is None and m.mesh.skin_weights is None


def test_weights_are_normalised_sorted_and_at_most_four(tree):
    for mesh in [tree.mesh] + tree.lods:
        b, w = mesh.skin_bones, mesh.skin_weights
        assert b.shape == w.shape == (mesh.vertex_count, 4)
        assert b.dtype == np.int32 and w.dtype == np.float32
        assert np.all(w >= 0) and np.all(np.abs(w.sum(axis=1) - 1) < 1e-6)
        assert np.all(np.diff(w, axis=1) <= 0)                     # largest first
        assert np.all(b[w == 0] == 0)                              # unused slots: 0, 0
        assert b.max() < len(tree.bones)
        used = np.where(w > 0, b, -1 - np.arange(4))
        assert np.all(np.sort(used, axis=1)[:, 1:] != np.sort(used, axis=1)[:, :-1])
        assert (w > 0).sum(axis=1).max() <= 2                      # zones never overlap
        assert (w[:, 1] > 0).mean() > 0.05                         # blending happens


def _first_ring(mesh) -> dict:
    """Node -> the first vertex of its ring in ``mesh`` (a level of detail drops rings)."""
    first = {}
    for i, u in enumerate(mesh.vertex_node.tolist()):
        first.setdefault(u, i)
    return first


def _weights(mesh, i) -> dict:
    """Bone -> weight of vertex i, its influences only."""
    return {b: w for b, w in zip(mesh.skin_bones[i].tolist(), mesh.skin_weights[i].tolist())
            if w > 0}


def _joints_inside_branches(tree) -> list[tuple[int, int]]:
    """(bone, the bone before it) for every joint inside a branch: a bone on a segment node
    whose parent bone lies on the same branch. Every case has some."""
    n, bones = tree.nodes, tree.bones
    joints = [(k, int(bones.parent[k])) for k in range(len(bones))
              if n.type[bones.node[k]] == SEGMENT and bones.parent[k] >= 0
              and bones.branch[bones.parent[k]] == bones.branch[k]]
    assert joints
    return joints


def test_blend_follows_the_rule_after_each_joint_inside_a_branch(tree):
    """A ring at distance d (along the branch) past a joint inside a branch gives the bone
    before 0.5 x (1 - d / L), L = smooth_joints x the shorter bone, and nothing from L on;
    recomputed from the node positions for every ring from the joint to the next one (or
    the branch's end), in the full mesh and every level of detail. With one segment a bone
    ("fine") every such ring lies at L or beyond: there it checks that the blend stops."""
    n, bones, p = tree.nodes, tree.bones, tree.params
    bone_at = {int(u): k for k, u in enumerate(bones.node.tolist())}

    def arc_between(a, b):   # a before b on one branch
        total, u = 0.0, b
        while u != a:
            total += float(np.linalg.norm(n.position[u] - n.position[n.parent[u]]))
            u = int(n.parent[u])
        return total

    def continuation(u):
        kids = [c for c in n.children[u] if n.branch[c] == n.branch[u] and n.type[c] != FROND]
        return kids[0] if kids else None

    def nodes_after(u):   # along the branch, up to the next bone's node or the branch's end
        v = continuation(u)
        while v is not None:
            yield v
            if v in bone_at:
                return
            v = continuation(v)

    def bone_length(k):
        u = int(bones.node[k])
        return arc_between(u, list(nodes_after(u))[-1])

    joints = _joints_inside_branches(tree)
    for mesh in [tree.mesh] + tree.lods:
        first = _first_ring(mesh)
        rings = 0
        for k, parent in joints:
            u = int(bones.node[k])
            span = p.smooth_joints * min(bone_length(k), bone_length(parent))
            for v in nodes_after(u):
                if v not in first:
                    continue
                d = arc_between(u, v)
                want = 0.5 * (1 - d / span) if d < span else 0.0
                got = _weights(mesh, first[v]).get(parent, 0.0)
                assert got == pytest.approx(want, abs=1e-5), (k, v, d, span)
                rings += 1
        if mesh is tree.mesh:   # a ring at every node: each joint has rings after it
            assert rings >= len(joints)


def test_joint_ring_is_half_and_half_inside_a_branch(tree):
    bones = tree.bones
    joints = _joints_inside_branches(tree)
    for mesh in [tree.mesh] + tree.lods:
        first = _first_ring(mesh)
        rings = [(k, parent, first[int(bones.node[k])]) for k, parent in joints
                 if int(bones.node[k]) in first]
        if mesh is tree.mesh:   # a ring at every node, so at every joint
            assert len(rings) == len(joints)
        for k, parent, i in rings:
            got = _weights(mesh, i)
            assert got.get(k) == pytest.approx(0.5) and got.get(parent) == pytest.approx(0.5)


def test_branch_start_is_all_parent(tree):
    n, me, bones = tree.nodes, tree.mesh, tree.bones
    first = _first_ring(me)
    starts = np.flatnonzero((n.type[bones.node] == BEGIN) & (bones.parent >= 0))
    assert starts.size, "a case without branches checks nothing"
    for k in starts:
        i = first[int(bones.node[k])]
        assert me.skin_bones[i, 0] == bones.parent[k] and me.skin_weights[i, 0] == 1.0


def test_leaves_follow_their_branch_point(tree):
    n, me = tree.nodes, tree.mesh
    first = _first_ring(me)
    fronds = np.flatnonzero(n.type == FROND)
    assert fronds.size, "a case without leaves checks nothing"
    for u in fronds[:40]:
        host = first[int(n.parent[u])]
        rows = np.flatnonzero(me.vertex_node == u)
        assert np.all(me.skin_bones[rows] == me.skin_bones[host])
        assert np.all(me.skin_weights[rows] == me.skin_weights[host])
