"""Smooth joints as a deforming rig: the blended weights reach Blender's vertex groups, and
during the wind loop the largest kink between consecutive branch rings is much smaller than
with the rigid skin (the measurement docs/export.md quotes)."""

from __future__ import annotations

import bpy
import numpy as np
import pytest

from treegen_addon.blender import build
from treegen_addon.core import BEGIN, SEGMENT, TreeGrowthProperties

SEED = 3
FRAMES = 12


def ring_kinks(context, params: TreeGrowthProperties, frames: int = FRAMES) -> dict:
    """Build the tree, play ``frames`` frames of one wind loop and measure the angle between
    the normals of consecutive rings (Newell's normal of each ring's polygon): the largest
    change against the rest pose over every pair, and the largest angle while the tree
    moves over the pairs that straddle a joint (a hinge of the rigid skin). Degrees."""
    arm_ob, model = build.create_tree(context, params, location=(0, 0, 0))
    ob = build.tree_parts(arm_ob)[0]
    n, me = model.nodes, model.mesh
    ring = (n.type == BEGIN) | (n.type == SEGMENT)
    sides = params.branch_resolution - 1
    ring_nodes = np.flatnonzero(ring)
    # vertices are grouped by node: each ring's block
    starts = {u: i for i, u in zip(*np.unique(me.vertex_node, return_index=True)[::-1])}
    index = np.array([starts[u] + np.arange(sides) for u in ring_nodes.tolist()])
    pos_of = {u: k for k, u in enumerate(ring_nodes.tolist())}
    # Every ring and the ring before it: along its branch, or for a branch's first ring the
    # ring of the node it grows from.
    pairs = np.array([(pos_of[u], pos_of[int(n.parent[u])]) for u in ring_nodes.tolist()
                      if n.parent[u] >= 0 and ring[n.parent[u]]])
    g = model.mesh.vertex_bone[index[:, 0]]
    joint = g[pairs[:, 0]] != g[pairs[:, 1]]          # the rigid skin's hinges
    scene = context.scene
    action = arm_ob.animation_data.action
    lo, hi = action.frame_range

    def angles():
        deps = context.evaluated_depsgraph_get()
        ev = ob.evaluated_get(deps).data
        co = np.empty(len(ev.vertices) * 3)
        ev.vertices.foreach_get("co", co)
        v = co.reshape(-1, 3)[index]
        normal = np.cross(v, np.roll(v, -1, axis=1)).sum(axis=1)
        normal /= np.linalg.norm(normal, axis=1, keepdims=True)
        cos = np.clip((normal[pairs[:, 0]] * normal[pairs[:, 1]]).sum(axis=1), -1, 1)
        return np.degrees(np.arccos(cos))

    arm_ob.data.pose_position = 'REST'
    scene.frame_set(int(lo))
    rest = angles()
    arm_ob.data.pose_position = 'POSE'
    largest, change = 0.0, 0.0
    for f in np.linspace(lo, hi, frames, endpoint=False):
        scene.frame_set(int(round(f)))
        a = angles()
        largest = max(largest, float(a[joint].max()))
        change = max(change, float(np.abs(a - rest).max()))
    return {"rest": float(rest[joint].max()), "largest": largest, "change": change,
            "pairs": len(pairs)}


@pytest.fixture(scope="module")
def measured(registered):
    out = {}
    for label, blend in (("rigid", 0.0), ("smooth", 0.5)):
        bpy.ops.wm.read_factory_settings(use_empty=True)
        p = TreeGrowthProperties(seed=SEED, smooth_joints=blend)
        out[label] = ring_kinks(bpy.context, p)
    return out


def test_smooth_joints_bend_instead_of_hinging(measured):
    rigid, smooth = measured["rigid"], measured["smooth"]
    print(f"\nring kinks (deg): {measured}")
    assert rigid["pairs"] == smooth["pairs"] > 50
    assert rigid["rest"] == pytest.approx(smooth["rest"], abs=1e-3)   # same tree at rest
    assert rigid["change"] > 3.0                                  # the wind does bend joints
    assert smooth["change"] < 0.6 * rigid["change"]
    assert smooth["largest"] < rigid["largest"]


def test_blended_weights_reach_the_vertex_groups(scene):
    p = TreeGrowthProperties(seed=SEED, smooth_joints=0.4)
    arm_ob, model = build.create_tree(bpy.context, p, location=(0, 0, 0))
    ob = build.tree_parts(arm_ob)[0]
    names = [g.name for g in ob.vertex_groups]
    bones, weights = model.mesh.skin_bones, model.mesh.skin_weights
    for i in range(0, len(ob.data.vertices), 7):
        got = {names[g.group]: g.weight for g in ob.data.vertices[i].groups}
        want = {model.bones.names[b]: w for b, w in zip(bones[i], weights[i]) if w > 0}
        assert got.keys() == want.keys()
        assert np.allclose([got[k] for k in want], list(want.values()), atol=1e-6)
