"""A tree made through the operator, checked as Blender data and as a deforming rig."""

import json
import math

import bpy
import numpy as np
import pytest

from tests.helpers.blender import data_counts, evaluated_positions, vertex_groups_of
from treegen_addon.blender import animation, build
from treegen_addon.core import build_tree
from treegen_addon.core.model import END, FROND
from treegen_addon.core.motion.wind import rest_space_axes

SEED = 11


def add_tree(**kwargs):
    result = bpy.ops.object.treegen_add(seed=SEED, **kwargs)
    assert result == {'FINISHED'}
    arm_ob = bpy.context.active_object
    assert build.is_tree(arm_ob)
    return arm_ob


def core_model(arm_ob):
    from treegen_addon.blender.properties import params_from
    return build_tree(params_from(arm_ob.treegen))


def mesh_part(arm_ob):
    parts = build.tree_parts(arm_ob)
    assert len(parts) == 1
    return parts[0]


def test_tree_objects_match_the_core(scene):
    arm_ob = add_tree()
    model = core_model(arm_ob)
    assert arm_ob.name == "Tree" and arm_ob.type == 'ARMATURE'
    assert tuple(arm_ob.location) == tuple(scene.cursor.location)
    bones = arm_ob.data.bones
    assert [b.name for b in bones] == model.bones.names
    for i, name in enumerate(model.bones.names):
        parent = model.bones.parent[i]
        expected = model.bones.names[parent] if parent >= 0 else None
        assert (bones[name].parent.name if bones[name].parent else None) == expected
        assert bones[name].use_deform
        assert bones[name].use_connect == bool(model.bones.connected[i])
    heads = np.array([b.head_local for b in bones])
    assert np.allclose(heads, model.bones.head, atol=1e-5)
    rest = np.array([np.array(b.matrix_local) for b in bones])
    assert np.allclose(rest[:, :3, :3], model.bones.matrix[:, :3, :3], atol=1e-4)

    mesh_ob = mesh_part(arm_ob)
    assert mesh_ob.name == "Tree_Mesh" and mesh_ob.parent == arm_ob
    me = mesh_ob.data
    assert len(me.vertices) == model.mesh.vertex_count
    assert len(me.polygons) == model.mesh.triangle_count
    assert sorted(g.name for g in mesh_ob.vertex_groups) == sorted(model.bones.names)
    groups = vertex_groups_of(mesh_ob)
    assert all(len(g) == 1 and g[0][1] == 1.0 for g in groups)
    bound = [g[0][0] for g in groups]
    assert bound == [model.bones.names[b] for b in model.mesh.vertex_bone]
    mods = [m for m in mesh_ob.modifiers if m.type == 'ARMATURE']
    assert len(mods) == 1 and mods[0].object == arm_ob and mods[0].use_vertex_groups
    assert [m.name for m in me.materials] == ["Bark", "Leaves"]
    mat_index = np.empty(len(me.polygons), np.int32)
    me.polygons.foreach_get("material_index", mat_index)
    assert np.array_equal(mat_index, model.mesh.material_index)
    assert me.uv_layers.active is not None and me.uv_layers.active.name == "UVMap"
    assert not me.copy().validate(verbose=False), "the mesh needed fixing"
    uv = np.empty(len(me.loops) * 2, np.float32)
    me.uv_layers.active.data.foreach_get("uv", uv)
    assert np.allclose(uv.reshape(-1, 2), model.mesh.corner_uv)
    smooth = np.empty(len(me.polygons), bool)
    me.polygons.foreach_get("use_smooth", smooth)
    assert np.array_equal(smooth, model.mesh.smooth)

    stats = json.loads(arm_ob.treegen.stats_json)
    for key in ("nodes", "branches", "bones", "vertices", "triangles", "fronds"):
        assert stats[key] == model.stats[key]
    assert stats["seed"] == SEED and stats["build_seconds"] > 0


def test_leaf_material_is_alpha_clipped_and_two_sided(scene):
    arm_ob = add_tree()
    leaves = mesh_part(arm_ob).data.materials[1]
    assert not leaves.use_backface_culling
    bsdf = next(n for n in leaves.node_tree.nodes if n.type == 'BSDF_PRINCIPLED')
    link = bsdf.inputs["Alpha"].links[0]
    math_node = link.from_node
    assert math_node.type == 'MATH' and math_node.operation == 'GREATER_THAN'
    assert math.isclose(math_node.inputs[1].default_value, 160 / 255, rel_tol=1e-6)
    assert math_node.inputs[0].links[0].from_node.type == 'TEX_IMAGE'


def test_wind_action_has_one_angle_curve_per_bone_and_loops(scene):
    arm_ob = add_tree()
    model = core_model(arm_ob)
    action = arm_ob.animation_data.action
    assert action.name == "Tree_Wind"
    curves = animation.action_fcurves(action, arm_ob)
    assert sorted(fc.data_path for fc in curves) == sorted(
        f'pose.bones["{n}"].rotation_axis_angle' for n in model.bones.names)
    axes = rest_space_axes(model.bones, model.wind.axis)
    for fc in curves:
        assert fc.array_index == 0
        b = model.bones.names.index(fc.data_path.split('"')[1])
        co = np.empty(2 * len(fc.keyframe_points), np.float32)
        fc.keyframe_points.foreach_get("co", co)
        # the seed's keys: half the angle is the quaternion's, about the bone's sway axis
        q = model.wind.quaternions[b]
        np.testing.assert_allclose(np.cos(co[1::2] / 2), q[:, 0], atol=1e-6)
        np.testing.assert_allclose(np.sin(co[1::2] / 2)[:, None] * axes[b], q[:, 1:], atol=1e-6)
        assert any(m.type == 'CYCLES' for m in fc.modifiers)
        pose_bone = arm_ob.pose.bones[model.bones.names[b]]
        assert pose_bone.rotation_mode == 'AXIS_ANGLE'
        np.testing.assert_allclose(pose_bone.rotation_axis_angle[1:], axes[b], atol=1e-6)

    fps = scene.render.fps / scene.render.fps_base
    period = model.params.wind_period * fps
    deep = [i for i in range(len(model.bones)) if model.bones.iteration[i] > 0]
    for frame in (scene.frame_start + 7.3, scene.frame_start + 55.0):
        poses = []
        for f in (frame, frame + period):
            scene.frame_set(int(f), subframe=f - int(f))
            poses.append(np.array([np.array(arm_ob.pose.bones[model.bones.names[i]].matrix)
                                   for i in deep]))
        assert np.allclose(poses[0], poses[1], atol=1e-4)


def strongest_frame(model, scene):
    """The key frame where the deepest bones lean furthest downwind."""
    angles = 2 * np.arccos(np.clip(model.wind.quaternions[..., 0], -1, 1))
    deep = model.bones.iteration >= np.percentile(model.bones.iteration, 75)
    k = int(np.argmax(angles[deep].mean(axis=0)))
    fps = scene.render.fps / scene.render.fps_base
    return scene.frame_start + model.wind.times[k] * fps


def test_armature_modifier_deforms_the_mesh_with_the_wind(scene):
    arm_ob = add_tree(max_iteration_count=14, two_split_chance=40)
    model = core_model(arm_ob)
    mesh_ob = mesh_part(arm_ob)
    rest = model.mesh.positions.astype(np.float64)
    frame = strongest_frame(model, scene)
    scene.frame_set(int(frame), subframe=frame - int(frame))
    moved = evaluated_positions(mesh_ob, bpy.context.evaluated_depsgraph_get())
    # Object transforms are identity apart from the cursor location (origin here).
    offset = moved - rest
    dist = np.linalg.norm(offset, axis=1)

    root_bone_vertices = model.bones.iteration[model.mesh.vertex_bone] == 0
    assert dist[root_bone_vertices].max() < 1e-4
    tips = model.nodes.type[model.mesh.vertex_node] == END
    assert dist[tips].mean() > 5 * dist[~tips & ~root_bone_vertices].min() + 1e-3
    low = model.nodes.iteration[model.mesh.vertex_node] <= 3
    assert dist[tips].mean() > dist[low].mean()
    wind = np.array(model.params.wind_direction) / np.linalg.norm(model.params.wind_direction)
    assert (offset[tips] @ wind).mean() > 0

    # Rigid skin: every ring keeps its shape (no vertex tears away from its ring's bone).
    sides = model.params.branch_resolution - 1
    rings = 0
    for node in np.unique(model.mesh.vertex_node):
        idx = np.flatnonzero(model.mesh.vertex_node == node)
        if len(idx) != sides:
            continue
        d0 = np.linalg.norm(rest[idx][:, None] - rest[idx][None], axis=2)
        d1 = np.linalg.norm(moved[idx][:, None] - moved[idx][None], axis=2)
        assert np.allclose(d0, d1, atol=1e-4)
        rings += 1
    # That was every node's ring (all but the tips' single vertices and the leaf cards).
    kinds = model.nodes.type[np.unique(model.mesh.vertex_node)]
    assert rings == np.count_nonzero((kinds != END) & (kinds != FROND)) > 0


def test_regenerate_keeps_objects_transform_and_edited_materials(scene):
    arm_ob = add_tree()
    mesh_ob = mesh_part(arm_ob)
    arm_ob.location = (1.0, 2.0, 3.0)
    arm_ob.rotation_euler = (0.0, 0.0, 0.5)
    coll = bpy.data.collections.new("Forest")
    scene.collection.children.link(coll)
    coll.objects.link(arm_ob)
    bark = mesh_ob.data.materials[0]
    bark.diffuse_color = (0.9, 0.1, 0.1, 1.0)
    bark.name = "MyBark"
    other = bpy.data.objects.new("Unrelated", bpy.data.meshes.new("Unrelated"))
    scene.collection.objects.link(other)
    before_bones = len(arm_ob.data.bones)

    arm_ob.treegen.seed = SEED + 1
    bpy.context.view_layer.objects.active = arm_ob
    assert bpy.ops.object.treegen_regenerate() == {'FINISHED'}

    assert bpy.data.objects["Tree"] == arm_ob and bpy.data.objects["Tree_Mesh"] == mesh_ob
    assert tuple(arm_ob.location) == (1.0, 2.0, 3.0)
    assert math.isclose(arm_ob.rotation_euler.z, 0.5)
    assert coll in arm_ob.users_collection
    assert mesh_ob.parent == arm_ob
    assert mesh_ob.data.materials[0] == bark and bark.name == "MyBark"
    assert tuple(bark.diffuse_color)[:3] == pytest.approx((0.9, 0.1, 0.1))
    assert arm_ob.data.name == "Tree" and mesh_ob.data.name == "Tree_Mesh"
    assert "Unrelated" in bpy.data.objects
    model = core_model(arm_ob)
    assert len(arm_ob.data.bones) == len(model.bones) != 0
    assert len(mesh_ob.vertex_groups) == len(model.bones)
    assert len(bpy.data.armatures) == 1 and len(bpy.data.actions) == 1
    assert before_bones > 0
    assert len([m for m in mesh_ob.modifiers if m.type == 'ARMATURE']) == 1


def test_one_object_per_branch_builds_the_seed_layout(scene):
    arm_ob = add_tree(one_object_per_branch=True)
    model = core_model(arm_ob)
    parts = build.tree_parts(arm_ob)
    assert sorted(p.name for p in parts) == sorted(f"Mesh_{u}" for u in model.branches.begin)
    for part in parts:
        b = int(np.flatnonzero(model.branches.begin == int(part.name.split("_")[1]))[0])
        own = {model.bones.names[i] for i in np.flatnonzero(model.bones.branch == b)}
        assert {g.name for g in part.vertex_groups} == own
        assert len(part.data.vertices) == model.mesh.branch_vertex_range[b, 1]
    # Switching back removes the per-branch objects and makes one mesh again.
    arm_ob.treegen.one_object_per_branch = False
    assert bpy.ops.object.treegen_regenerate() == {'FINISHED'}
    assert [p.name for p in build.tree_parts(arm_ob)] == ["Tree_Mesh"]
    assert not any(o.name.startswith("Mesh_") for o in bpy.data.objects)


def test_bad_parameter_leaves_the_scene_unchanged(scene):
    before = data_counts()
    with pytest.raises(RuntimeError, match="min_split_size"):
        bpy.ops.object.treegen_add(min_split_size=3.0, max_split_size=1.0)
    assert data_counts() == before


def test_node_budget_leaves_the_scene_unchanged(scene):
    before = data_counts()
    with pytest.raises(RuntimeError, match="max_nodes"):
        bpy.ops.object.treegen_add(max_nodes=10)
    assert data_counts() == before


def test_failed_regenerate_keeps_the_last_good_tree(scene):
    arm_ob = add_tree()
    bones = [b.name for b in arm_ob.data.bones]
    arm_ob.treegen.max_nodes = 5
    with pytest.raises(RuntimeError, match="Tree kept"):
        bpy.ops.object.treegen_regenerate()
    assert [b.name for b in arm_ob.data.bones] == bones
    assert "max_nodes" in arm_ob.treegen.last_error
    assert len(bpy.data.armatures) == 1 and len(bpy.data.meshes) == 1


def test_wind_off_means_no_action(scene):
    arm_ob = add_tree(wind_enabled=False)
    assert arm_ob.animation_data is None or arm_ob.animation_data.action is None
    assert len(bpy.data.actions) == 0


def test_convert_to_plain_rig(scene):
    arm_ob = add_tree()
    assert bpy.ops.object.treegen_convert_plain() == {'FINISHED'}
    assert not arm_ob.treegen.is_tree
    assert not build.tree_parts(arm_ob)
    assert arm_ob.children[0].modifiers[0].object == arm_ob
    assert arm_ob.animation_data.action is not None


def test_name_clashes_get_suffixes_and_nothing_is_renamed(scene):
    existing = bpy.data.objects.new("Tree", None)
    scene.collection.objects.link(existing)
    arm_ob = add_tree()
    assert existing.name == "Tree" and arm_ob.name == "Tree.001"
