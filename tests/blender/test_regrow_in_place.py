"""Regenerate after an edit of the wind or the materials alone keeps the tree's bones and
meshes and rewrites only its clips or materials (blender/build.py _LAST_BUILDS), and the
tree is then the one a full rebuild makes; a tree changed since its build, or any other
edit, is rebuilt in full."""

import json

import bpy
import numpy as np

from treegen_addon.blender import animation, build, materials
from treegen_addon.blender.properties import updates_muted


def _add():
    assert bpy.ops.object.treegen_add(seed=5, max_iteration_count=12) == {'FINISHED'}
    return bpy.context.active_object


def _edit(arm_ob, **values):
    with updates_muted():
        for name, value in values.items():
            setattr(arm_ob.treegen, name, value)
    bpy.context.view_layer.objects.active = arm_ob
    assert bpy.ops.object.treegen_regenerate() == {'FINISHED'}


def _keys(arm_ob):
    keys = animation.read_angle_keys(arm_ob)
    assert keys is not None
    return keys


def _same_keys(a, b):
    assert list(a.bones) == list(b.bones) and a.interpolation == b.interpolation
    for name in ("frames", "axes", "angles", "slope_in", "slope_out"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


def _positions(mesh_ob):
    out = np.empty(len(mesh_ob.data.vertices) * 3, np.float32)
    mesh_ob.data.vertices.foreach_get("co", out)
    return out


def _data(arm_ob):
    return arm_ob.data, [p.data for p in build.tree_parts(arm_ob)]


def test_a_wind_edit_rewrites_only_the_clips(scene):
    arm_ob = _add()
    before = _data(arm_ob)
    keys_before = _keys(arm_ob)
    _edit(arm_ob, wind_strength=0.8)
    assert _data(arm_ob) == before                      # bones and meshes kept
    kept = _keys(arm_ob)
    assert not np.array_equal(kept.angles, keys_before.angles)   # the wind did change
    positions = _positions(build.tree_parts(arm_ob)[0])
    # The same parameters rebuilt in full make the same clip and mesh.
    build._LAST_BUILDS.clear()
    _edit(arm_ob)
    assert _data(arm_ob)[0] != before[0]                # a full rebuild: new armature data
    _same_keys(_keys(arm_ob), kept)
    assert np.array_equal(_positions(build.tree_parts(arm_ob)[0]), positions)
    assert len(bpy.data.armatures) == 1 and len(bpy.data.meshes) == 1


def test_a_material_edit_repoints_the_material_and_keeps_the_meshes(scene):
    arm_ob = _add()
    before = _data(arm_ob)
    _edit(arm_ob, leaf_tint="autumn")
    assert _data(arm_ob) == before
    leaves = build.tree_parts(arm_ob)[0].data.materials[1]
    assert materials.texture_of(leaves) == materials.leaf_texture_key("broad", "autumn")
    assert arm_ob.treegen.leaf_tint == "autumn"


def test_a_shape_edit_rebuilds(scene):
    arm_ob = _add()
    before = _data(arm_ob)
    _edit(arm_ob, wind_strength=0.8, leaf_scale=1.4)
    after = _data(arm_ob)
    assert after[0] != before[0] and after[1] != before[1]


def test_a_tree_changed_since_its_build_is_rebuilt(scene):
    arm_ob = _add()
    part = build.tree_parts(arm_ob)[0]
    count = len(part.data.vertices)
    part.data = bpy.data.meshes.new("mine")              # the user swapped the mesh
    _edit(arm_ob, wind_strength=0.8)
    assert len(build.tree_parts(arm_ob)[0].data.vertices) == count   # grown back

    # Undo brings back the stats of another build: its token no longer matches.
    before = _data(arm_ob)
    stats = arm_ob.treegen.stats()
    stats[build.BUILD_ID_KEY] = "an earlier build"
    arm_ob.treegen.stats_json = json.dumps(stats)
    _edit(arm_ob, wind_strength=0.6)
    assert _data(arm_ob)[0] != before[0]


def test_regenerate_without_an_edit_rebuilds_the_tree(scene):
    """Regenerate restores a tree moved by hand (same counts, other positions)."""
    arm_ob = _add()
    part = build.tree_parts(arm_ob)[0]
    built = _positions(part)
    part.data.vertices[0].co.z += 1.0
    _edit(arm_ob)
    part = build.tree_parts(arm_ob)[0]
    assert np.array_equal(_positions(part), built)
