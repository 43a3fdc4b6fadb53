"""Smooth joints (core/skin.py): weights sum to 1, at most four influences sorted as glTF
expects, the blend rule recomputed along branches, leaves weighted as their branch point,
and rigid skin (the chapter's) when the option is off."""

from __future__ import annotations

import numpy as np
import pytest

from tests.core.conftest import grow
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


def test_blend_follows_the_rule_after_each_joint_inside_a_branch(tree):
    """A ring at distance d (along the branch) past a joint inside a branch gives the bone
    before 0.5 x (1 - d / L), L = smooth_joints x the shorter bone; recomputed from the
    node positions."""
    n, me, bones, p = tree.nodes, tree.mesh, tree.bones, tree.params
    first = {}
    for i, u in enumerate(me.vertex_node.tolist()):
        first.setdefault(u, i)
    bone_at = {int(u): k for k, u in enumerate(bones.node.tolist())}

    def arc_between(a, b):   # a before b on one branch
        total, u = 0.0, b
        while u != a:
            total += float(np.linalg.norm(n.position[u] - n.position[n.parent[u]]))
            u = int(n.parent[u])
        return total

    def bone_length(k):
        u = int(bones.node[k])
        chain = [u]
        while True:
            kids = [c for c in n.children[chain[-1]] if n.branch[c] == n.branch[u]
                    and n.type[c] != FROND]
            if not kids:
                break
            chain.append(kids[0])
            if kids[0] in bone_at:
                break
        return arc_between(u, chain[-1])

    checked = 0
    for k in range(len(bones)):
        u, parent = int(bones.node[k]), int(bones.parent[k])
        if n.type[u] != SEGMENT or parent < 0 or bones.branch[parent] != bones.branch[k]:
            continue
        span = p.smooth_joints * min(bone_length(k), bone_length(parent))
        kids = [c for c in n.children[u] if n.branch[c] == n.branch[u] and n.type[c] == SEGMENT
                and c not in bone_at]
        if not kids or kids[0] not in first:
            continue
        d = arc_between(u, kids[0])
        i = first[kids[0]]
        got = {b: w for b, w in zip(me.skin_bones[i].tolist(), me.skin_weights[i].tolist())
               if w > 0}
        want = 0.5 * (1 - d / span) if d < span else 0.0
        assert got.get(parent, 0.0) == pytest.approx(want, abs=1e-5)
        checked += 1
    assert checked or tree.params.max_bones or tree.params.bone_resolution == 1


def test_joint_ring_is_half_and_half_inside_a_branch(tree):
    n, me, bones = tree.nodes, tree.mesh, tree.bones
    first = {}
    for i, u in enumerate(me.vertex_node.tolist()):
        first.setdefault(u, i)
    checked = 0
    for k in range(len(bones)):
        u, parent = int(bones.node[k]), int(bones.parent[k])
        if n.type[u] != SEGMENT or parent < 0 or bones.branch[parent] != bones.branch[k]:
            continue
        i = first[u]
        got = {b: w for b, w in zip(me.skin_bones[i].tolist(), me.skin_weights[i].tolist())
               if w > 0}
        assert got.get(k) == pytest.approx(0.5) and got.get(parent) == pytest.approx(0.5)
        checked += 1
    assert checked or tree.params.max_bones or tree.params.bone_resolution == 1


def test_branch_start_is_all_parent(tree):
    n, me, bones = tree.nodes, tree.mesh, tree.bones
    first = {}
    for i, u in enumerate(me.vertex_node.tolist()):
        first.setdefault(u, i)
    for k in np.flatnonzero((n.type[bones.node] == BEGIN) & (bones.parent >= 0)):
        i = first[int(bones.node[k])]
        assert me.skin_bones[i, 0] == bones.parent[k] and me.skin_weights[i, 0] == 1.0


def test_leaves_follow_their_branch_point(tree):
    n, me = tree.nodes, tree.mesh
    first = {}
    for i, u in enumerate(me.vertex_node.tolist()):
        first.setdefault(u, i)
    for u in np.flatnonzero(n.type == FROND)[:40]:
        host = first[int(n.parent[u])]
        rows = np.flatnonzero(me.vertex_node == u)
        assert np.all(me.skin_bones[rows] == me.skin_bones[host])
        assert np.all(me.skin_weights[rows] == me.skin_weights[host])
