"""Collision capsules in Blender (blender/collision.py): a Tree_Collision collection of
capsule meshes named UCP_<mesh>_NN, each parented to its bone, lying on the core's capsules
at rest and following the bone when it moves; Regenerate replaces them, a failed one keeps
them, turning the option off removes them."""

import bpy
import numpy as np
import pytest

from treegen_addon.blender import build, collision
from treegen_addon.blender.properties import params_from
from treegen_addon.core import build_tree
from treegen_addon.core.geometry.colliders import tree_capsules

SEED = 3


def add_tree(**kwargs):
    assert bpy.ops.object.treegen_add(seed=SEED, collision=True, **kwargs) == {'FINISHED'}
    return bpy.context.active_object


def core_capsules(arm_ob):
    p = params_from(arm_ob.treegen)
    return tree_capsules(build_tree(p), p.collision_radius, p.collision_max)


def surface_error(ob, capsule, arm_ob) -> float:
    """Largest |distance from the capsule's axis - radius| over ``ob``'s vertices, in the
    armature's space."""
    to_tree = arm_ob.matrix_world.inverted() @ ob.matrix_world
    v = np.array([to_tree @ x.co for x in ob.data.vertices])
    ab = capsule.end - capsule.start
    t = np.clip(((v - capsule.start) @ ab) / (ab @ ab), 0.0, 1.0)
    d = np.linalg.norm(v - (capsule.start + t[:, None] * ab), axis=1)
    return float(np.abs(d - capsule.radius).max())


def test_capsules_are_bone_parented_meshes_on_the_cores_capsules(scene):
    arm_ob = add_tree()
    arm_ob.location = (2.0, -1.0, 0.5)              # anywhere: they sit in the tree's space
    arm_ob.data.pose_position = 'REST'
    bpy.context.view_layer.update()
    obs = collision.capsule_objects(arm_ob)
    want = core_capsules(arm_ob)
    assert 0 < len(obs) == len(want) <= arm_ob.treegen.collision_max
    (coll,) = [c for c in bpy.data.collections if c.name == collision.COLLECTION_NAME]
    assert set(coll.objects) == set(obs)
    render = build.tree_parts(arm_ob)[0].name
    for k, (ob, capsule) in enumerate(zip(obs, want)):
        assert ob.name == f"UCP_{render}_{k:02d}"
        assert ob.parent == arm_ob and ob.parent_type == 'BONE'
        assert ob.parent_bone == arm_ob.data.bones[capsule.bone].name
        assert ob.hide_render and ob.display_type == 'WIRE'
        assert surface_error(ob, capsule, arm_ob) < 1e-5
    assert not any(ob in build.tree_parts(arm_ob) for ob in obs)   # not a mesh part


def test_a_capsule_follows_its_bone(scene):
    arm_ob = add_tree()
    arm_ob.data.pose_position = 'REST'
    bpy.context.view_layer.update()
    ob = collision.capsule_objects(arm_ob)[-1]
    pose_bone = arm_ob.pose.bones[ob.parent_bone]
    rest_world = ob.matrix_world.copy()
    rest_local = pose_bone.matrix.inverted() @ ob.matrix_world
    arm_ob.data.pose_position = 'POSE'
    pose_bone.rotation_mode = 'QUATERNION'
    arm_ob.animation_data_clear()
    pose_bone.rotation_quaternion = (0.9, 0.3, 0.2, 0.1)
    bpy.context.view_layer.update()
    moved_local = pose_bone.matrix.inverted() @ ob.matrix_world
    assert (ob.matrix_world.translation - rest_world.translation).length > 0.01
    assert np.allclose(np.array(rest_local), np.array(moved_local), atol=1e-5)


def test_regenerate_replaces_them_and_off_removes_them(scene):
    arm_ob = add_tree()
    before = [ob.name for ob in collision.capsule_objects(arm_ob)]
    arm_ob.treegen.seed = SEED + 1
    assert bpy.ops.object.treegen_regenerate() == {'FINISHED'}
    obs = collision.capsule_objects(arm_ob)
    assert [ob.name for ob in obs][:1] == before[:1]         # the same names, no .001
    assert not any("." in ob.name for ob in obs)
    arm_ob.data.pose_position = 'REST'
    bpy.context.view_layer.update()
    for ob, capsule in zip(obs, core_capsules(arm_ob)):
        assert surface_error(ob, capsule, arm_ob) < 1e-5
    assert len(bpy.data.meshes) == 1 + len(obs)               # the old ones are gone
    arm_ob.treegen.collision = False
    assert bpy.ops.object.treegen_regenerate() == {'FINISHED'}
    assert collision.capsule_objects(arm_ob) == []
    assert collision.COLLECTION_NAME not in bpy.data.collections
    assert len(bpy.data.meshes) == 1


def test_a_failed_regenerate_keeps_the_capsules(scene, monkeypatch):
    arm_ob = add_tree()
    kept = {ob.name: (ob.parent_bone, ob.matrix_basis.copy())
            for ob in collision.capsule_objects(arm_ob)}
    meshes = len(bpy.data.meshes)

    def broken(*args, **kwargs):
        raise RuntimeError("wind failed")
    monkeypatch.setattr(build, "_write_wind", broken)
    arm_ob.treegen.seed = SEED + 1
    with pytest.raises(RuntimeError):
        bpy.ops.object.treegen_regenerate()
    now = collision.capsule_objects(arm_ob)
    assert {ob.name for ob in now} == set(kept)
    for ob in now:
        bone, basis = kept[ob.name]
        assert ob.parent_type == 'BONE' and ob.parent_bone == bone
        assert np.allclose(np.array(ob.matrix_basis), np.array(basis), atol=1e-6)
    assert len(bpy.data.meshes) == meshes


def test_capsule_mesh_is_a_closed_capsule():
    verts, faces = collision.capsule_mesh_data(0.3, 2.0)
    v = np.array(verts)
    assert v[:, 2].min() == pytest.approx(-1.3) and v[:, 2].max() == pytest.approx(1.3)
    edges = {}
    for f in faces:
        for a, b in zip(f, f[1:] + f[:1]):
            edges[frozenset((a, b))] = edges.get(frozenset((a, b)), 0) + 1
    assert set(edges.values()) == {2}                             # closed: every edge twice
