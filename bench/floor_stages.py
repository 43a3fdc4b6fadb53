"""Blender's floor: what Blender needs to make data of the tree's size with none of our
logic, the cheapest calls of its Python API, for the counts of the sample's own tree.

* ``floor_mesh`` (vertices.add, position attribute, corner_vert / loop_start, edges),
  ``floor_bones`` (edit mode, edit_bones.new per bone, head/tail foreach_set),
  ``floor_vgroups`` (vertex_groups.new per bone), ``floor_weights`` (vertex-only mesh
  through a bmesh deform layer), ``floor_keys`` (4 fcurves.new per bone, then
  keyframe_points.add + foreach_set co on each; slotted channelbag on 4.4+) and
  ``floor_total``: the quaternion layout's floor.
* The route the builder takes, one axis-angle angle curve per bone, has its own floor:
  ``floor_keys_angle`` (1 fcurves.new per bone, then the same keys) and
  ``floor_total_angle`` (``floor_total`` with ``floor_keys_angle`` for ``floor_keys``).
* A tree over ``build.PART_BONES`` bones is built as several mesh objects, each with its
  own bones' vertex groups: ``floor_vgroups_parts`` (vertex_groups.new per bone on that
  many objects of those sizes; ``floor_vgroups`` when the tree is one object) and
  ``floor_total_route``, the builder's route (``floor_total_angle`` with
  ``floor_vgroups_parts`` for ``floor_vgroups``).

samples.py runs the floor before the operator, in a clean scene.
"""

from __future__ import annotations

from common import perf

import bpy  # (first: it makes bmesh importable)
import bmesh
import numpy as np

from treegen_addon.blender import build, mesh as blender_mesh


def bone_names(n_bones: int) -> list:
    return [f"Branch_{i}" for i in range(n_bones)]


def floor_mesh(positions, triangles) -> float:
    me = bpy.data.meshes.new("floor_mesh")
    pos = np.ascontiguousarray(positions, np.float32).ravel()
    tri = np.ascontiguousarray(triangles, np.int32).ravel()
    nv, nt = len(positions), len(triangles)
    starts = np.arange(0, 3 * nt, 3, dtype=np.int32)
    t0 = perf()
    me.vertices.add(nv)
    me.attributes["position"].data.foreach_set("vector", pos)
    me.loops.add(3 * nt)
    me.polygons.add(nt)
    me.attributes[".corner_vert"].data.foreach_set("value", tri)
    me.polygons.foreach_set("loop_start", starts)
    me.update(calc_edges=True)
    t = perf() - t0
    bpy.data.meshes.remove(me)
    return t


def floor_bones(n_bones: int) -> float:
    arm = bpy.data.armatures.new("floor_arm")
    ob = bpy.data.objects.new("floor_arm", arm)
    bpy.context.collection.objects.link(ob)
    bpy.context.view_layer.objects.active = ob
    names = bone_names(n_bones)
    head = np.zeros((n_bones, 3), np.float32)
    head[:, 0] = np.arange(n_bones, dtype=np.float32) * 0.01
    tail = head.copy()
    tail[:, 2] += 0.1
    t0 = perf()
    bpy.ops.object.mode_set(mode='EDIT')
    eb = arm.edit_bones
    for name in names:
        eb.new(name)
    eb.foreach_set("head", head.ravel())
    eb.foreach_set("tail", tail.ravel())
    bpy.ops.object.mode_set(mode='OBJECT')
    t = perf() - t0
    if len(arm.bones) != n_bones:
        raise RuntimeError("floor bones: bones were dropped")
    bpy.data.objects.remove(ob)
    bpy.data.armatures.remove(arm)
    return t


def floor_weights(n_verts: int, n_bones: int) -> tuple[float, float]:
    """The vertex groups (``floor_vgroups``), then one weight a vertex through a bmesh
    deform layer (``floor_weights``)."""
    me = bpy.data.meshes.new("floor_weights")
    ob = bpy.data.objects.new("floor_weights", me)
    me.vertices.add(n_verts)
    group_of_vertex = (np.arange(n_verts, dtype=np.int64) * n_bones // max(n_verts, 1)).tolist()
    names = bone_names(n_bones)
    t0 = perf()
    _new_groups(ob, names)
    t1 = perf()
    bm = bmesh.new()
    bm.from_mesh(me)
    layer = bm.verts.layers.deform.verify()
    for vert, group in zip(bm.verts, group_of_vertex):
        vert[layer][group] = 1.0
    bm.to_mesh(me)
    bm.free()
    t2 = perf()
    bpy.data.objects.remove(ob)
    bpy.data.meshes.remove(me)
    return t1 - t0, t2 - t1


def _new_groups(ob, names: list) -> None:
    """vertex_groups.new per name: the timed floor call (names made beforehand)."""
    groups = ob.vertex_groups
    for name in names:
        groups.new(name=name)


def floor_vgroups_parts(bone_counts: list) -> float:
    """vertex_groups.new per bone, spread over one mesh object per entry of ``bone_counts``."""
    total = 0.0
    for n_bones in bone_counts:
        me = bpy.data.meshes.new("floor_part")
        ob = bpy.data.objects.new("floor_part", me)
        names = bone_names(n_bones)
        t0 = perf()
        _new_groups(ob, names)
        total += perf() - t0
        bpy.data.objects.remove(ob)
        bpy.data.meshes.remove(me)
    return total


def part_bone_counts(arrays, n_bones: int) -> list:
    """The bones of each mesh object the builder makes (blender/build.py PART_BONES)."""
    if n_bones <= build.PART_BONES:
        return [n_bones]
    return [len(np.unique(blender_mesh.mesh_branches(arrays, first, stop)["vertex_bone"]))
            for first, stop in blender_mesh.branch_runs(arrays, build.PART_BONES)]


def floor_keys(n_bones: int, n_keys: int, path="rotation_quaternion", indices=range(4)) -> float:
    co = np.empty((n_keys, 2), np.float32)
    co[:, 0] = np.arange(n_keys, dtype=np.float32) * 12 + 1
    co[:, 1] = np.linspace(0.0, 1.0, n_keys, dtype=np.float32)
    co = co.ravel()
    paths = [f'pose.bones["Branch_{i}"].{path}' for i in range(n_bones)]
    action = bpy.data.actions.new("floor_keys")
    t0 = perf()
    if bpy.app.version >= (4, 4, 0):
        slot = action.slots.new(id_type='OBJECT', name="floor")
        strip = action.layers.new("Layer").strips.new(type='KEYFRAME')
        curves = strip.channelbag(slot, ensure=True).fcurves
    else:
        curves = action.fcurves
    # All curves first, then the keys: measured cheaper than filling each curve as it is made
    # (bench/api_scaling.py: 4.2 up to 5x, 5.0 about 1.4x at 16,000 curves).
    made = [curves.new(path, index=i) for path in paths for i in indices]
    for fcurve in made:
        points = fcurve.keyframe_points
        points.add(n_keys)
        points.foreach_set("co", co)
    t = perf() - t0
    bpy.data.actions.remove(action)
    return t


def run_floor(model, counts) -> dict:
    """Every floor stage for the tree of ``model`` (run_core's) and its ``counts``."""
    arrays, n_bones = model["mesh"], counts["bones"]
    n_keys = len(model["wind"].times) if model["wind"] is not None else 0
    t = {"floor_mesh": floor_mesh(arrays.positions, arrays.triangles),
         "floor_bones": floor_bones(n_bones)}
    t["floor_vgroups"], t["floor_weights"] = floor_weights(arrays.vertex_count, n_bones)
    t["floor_keys"] = floor_keys(n_bones, n_keys) if n_keys else 0.0
    t["floor_total"] = sum(t.values())
    # The axis-angle route: one angle curve per bone (the axis is a pose-bone property).
    t["floor_keys_angle"] = floor_keys(n_bones, n_keys, "rotation_axis_angle", (0,)) if n_keys else 0.0
    t["floor_total_angle"] = t["floor_total"] - t["floor_keys"] + t["floor_keys_angle"]
    # The route taken: axis-angle keys, and the vertex groups spread over the mesh's parts.
    parts = part_bone_counts(arrays, n_bones)
    t["floor_vgroups_parts"] = (t["floor_vgroups"] if len(parts) == 1
                                else floor_vgroups_parts(parts))
    t["floor_total_route"] = (t["floor_total_angle"] - t["floor_vgroups"]
                              + t["floor_vgroups_parts"])
    return t
