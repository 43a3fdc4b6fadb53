"""Surroundings in Blender (issue 21): the obstacle collection, groves from Add Tree and
from a mesh's vertices, Regenerate of a grove tree, and Pose Mode's Prune."""

import bpy
import numpy as np

from tests.helpers.surroundings import box
from treegen_addon.blender import build
from treegen_addon.blender.properties import params_from
from treegen_addon.core import build_tree
from treegen_addon.core.grove import build_grove
from treegen_addon.formats.presets import load_preset


def _mesh_object(name, triangles):
    verts = triangles.reshape(-1, 3)
    faces = [(3 * i, 3 * i + 1, 3 * i + 2) for i in range(len(triangles))]
    me = bpy.data.meshes.new(name)
    me.from_pydata(verts.tolist(), [], faces)
    ob = bpy.data.objects.new(name, me)
    return ob


def _bone_heads(arm_ob):
    return {b.name: tuple(b.head_local) for b in arm_ob.data.bones}


def test_a_tree_grows_around_the_obstacle_collection(scene):
    wall_tris = box((-1.2, -8.0, 0.0), (-1.0, 8.0, 12.0))
    coll = bpy.data.collections.new("Walls")
    scene.collection.children.link(coll)
    wall = _mesh_object("Wall", wall_tris - np.array([0.0, 0.0, 0.0]))
    coll.objects.link(wall)
    scene.treegen_obstacles = coll
    params = load_preset("broadleaf").replace(seed=1, light=True, obstacle_response="stop")
    arm_ob, model = build.create_tree(bpy.context, params, location=(0.0, 0.0, 0.0))
    expected = build_tree(params, wall_tris)
    assert model.bones.names == expected.bones.names
    assert (model.nodes.position[:, 0] < -1.0).sum() == 0
    # Moving the tree moves it relative to the wall: Regenerate sees the wall elsewhere.
    arm_ob.location = (3.0, 0.0, 0.0)
    bpy.context.view_layer.update()
    again = build.regenerate_tree(bpy.context, arm_ob, params_from(arm_ob.treegen))
    assert again.bones.names == build_tree(params, wall_tris - np.array([3.0, 0.0, 0.0])).bones.names
    assert again.bones.names != model.bones.names


def test_add_tree_grows_a_grove_and_regenerate_rebuilds_its_tree(scene):
    scene.cursor.location = (10.0, 0.0, 0.0)
    result = bpy.ops.object.treegen_add(seed=4, grove_columns=2, grove_spacing=3.0, light=True)
    assert result == {'FINISHED'}
    trees = [ob for ob in scene.objects if build.is_tree(ob)]
    assert len(trees) == 2
    grove = build_grove(params_from(trees[0].treegen))
    by_x = sorted(trees, key=lambda ob: ob.location.x)
    for ob, (model, place) in zip(by_x, grove):
        assert tuple(ob.location) == (10.0 + place[0], place[1], 0.0)
        assert [b.name for b in ob.data.bones] == model.bones.names
        assert ob.treegen.seed == 4                                   # the grove's seed
    before = _bone_heads(by_x[1])
    build.regenerate_tree(bpy.context, by_x[1], params_from(by_x[1].treegen))
    assert _bone_heads(by_x[1]) == before


def test_a_grove_from_a_mesh_s_vertices(scene):
    me = bpy.data.meshes.new("Places")
    me.from_pydata([(0.0, 0.0, 0.0), (4.0, 1.0, 0.0), (-3.0, 2.0, 0.0)], [], [])
    places = bpy.data.objects.new("Places", me)
    scene.collection.objects.link(places)
    scene.treegen_grove_object = places
    scene.cursor.location = (0.0, 0.0, 0.0)
    assert bpy.ops.object.treegen_add(seed=2) == {'FINISHED'}
    trees = [ob for ob in scene.objects if build.is_tree(ob)]
    assert sorted(tuple(ob.location) for ob in trees) == sorted(
        [(0.0, 0.0, 0.0), (4.0, 1.0, 0.0), (-3.0, 2.0, 0.0)])
    assert trees[0].treegen.grove_positions.count(";") == 2


def test_prune_in_pose_mode_removes_the_branch_and_is_stored(scene):
    assert bpy.ops.object.treegen_add(seed=3) == {'FINISHED'}
    arm_ob = bpy.context.active_object
    model = build_tree(params_from(arm_ob.treegen))
    n = model.nodes
    limb = next(name for name in model.bones.names
                if n.order[int(name[7:])] == 1 and n.type[int(name[7:])] == 1)
    bpy.ops.object.mode_set(mode='POSE')
    for pb in arm_ob.pose.bones:   # Blender 5.0 selects pose bones, 4.2 their bones
        (pb if hasattr(pb, "select") else pb.bone).select = pb.name == limb
    assert bpy.ops.pose.treegen_prune() == {'FINISHED'}
    assert bpy.context.mode == 'POSE'
    names = {b.name for b in arm_ob.data.bones}
    assert limb not in names and arm_ob.treegen.pruned_branches == limb[7:]
    cut = build_tree(params_from(arm_ob.treegen))
    assert sorted(names) == sorted(cut.bones.names)
    kept = {b: h for b, h in zip(model.bones.names, model.bones.head.tolist())}
    for name, head in zip(cut.bones.names, cut.bones.head.tolist()):
        assert kept[name] == head                                  # every other bone as before
    bpy.ops.object.mode_set(mode='OBJECT')


def test_new_seed_clears_the_prunes_of_the_old_tree(scene):
    assert bpy.ops.object.treegen_add(seed=3) == {'FINISHED'}
    arm_ob = bpy.context.active_object
    limb = next(b.name for b in arm_ob.data.bones if b.parent is not None)
    arm_ob.treegen.pruned_branches = limb[len("Branch_"):]        # a live edit regrows it
    build.regenerate_tree(bpy.context, arm_ob, params_from(arm_ob.treegen))
    assert limb not in {b.name for b in arm_ob.data.bones}
    assert bpy.ops.object.treegen_new_seed() == {'FINISHED'}
    assert arm_ob.treegen.pruned_branches == "" and arm_ob.treegen.seed != 3


def test_the_blender_mesh_of_a_tree_beside_a_wall_stays_out_of_it(scene):
    """Issue 32: the mesh Blender holds (Add Tree's, read back from the scene), not only the
    core's arrays, has no bark vertex and at most 1 % of its leaf vertices in or past the
    wall, with light as vigour."""
    coll = bpy.data.collections.new("Walls")
    scene.collection.children.link(coll)
    coll.objects.link(_mesh_object("Wall", box((1.0, -15.0, -1.0), (1.6, 15.0, 25.0))))
    scene.treegen_obstacles = coll
    params = load_preset("oak").replace(seed=3, light=True, light_vigour=True)
    arm_ob, _ = build.create_tree(bpy.context, params, location=(0.0, 0.0, 0.0))
    meshes = [ob for ob in arm_ob.children if ob.type == 'MESH']
    assert meshes
    bark = leaves = leaf_total = 0
    for ob in meshes:
        me = ob.data
        co = np.empty(len(me.vertices) * 3)
        me.vertices.foreach_get("co", co)
        world = np.array(ob.matrix_world)
        x = (co.reshape(-1, 3) @ world[:3, :3].T + world[:3, 3])[:, 0]
        leaf = np.zeros(len(me.vertices), bool)
        for poly in me.polygons:
            if me.materials[poly.material_index].name.startswith("Leaves"):
                leaf[list(poly.vertices)] = True
        past = x >= 1.0
        bark += int((past & ~leaf).sum())
        leaves += int((past & leaf).sum())
        leaf_total += int(leaf.sum())
    assert leaf_total > 0
    assert bark == 0 and leaves <= 0.01 * leaf_total
