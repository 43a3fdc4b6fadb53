"""Mesh arrays -> a Blender mesh with UVs, materials indices, shading and vertex groups.

Weights: ``VertexGroup.add`` looks its group up in the object's list of groups once per
index, so it costs the indices times the group's place in that list (2,000 groups on
113,000 vertices: 0.4-0.7 s; bpy 5.0.1, 198,000 vertices: all in the first group 20 ms, in
400 groups 92 ms), so instead the weights go through a bmesh deform layer while the mesh
still has only vertices (the same 400 groups: 49 ms, of which 13 ms the round trip) -
loading a vertex-only mesh into bmesh and back is cheap, a full mesh would be 0.35 s. Loops
and faces are added afterwards with foreach_set, which keeps the deform data. (The
attribute API does not hold vertex groups on 4.2 or 5.0; ``BMVert.copy_from`` of a weighted
vertex is 4x slower than setting the weight.)
"""

from __future__ import annotations

import bmesh
import numpy as np
import bpy

from ..core.model import MeshArrays
from ..core.motion.vertex_wind import UV_MAPS as WIND_UV_MAPS, uv_map_arrays

UV_NAME = "UVMap"


def mesh_subset(arrays: MeshArrays, branch: int) -> dict:
    """One branch's vertices and faces, re-indexed from 0."""
    return mesh_branches(arrays, branch, branch + 1)


def mesh_branches(arrays: MeshArrays, first: int, stop: int) -> dict:
    """Branches ``first`` .. ``stop - 1``: their vertices and faces, re-indexed from 0. The
    arrays hold each branch's vertices and faces in one run, branch after branch, and a
    branch's faces only use its own vertices, so a run of branches is two slices."""
    v0 = int(arrays.branch_vertex_range[first, 0])
    f0 = int(arrays.branch_face_range[first, 0])
    v1 = int(np.sum(arrays.branch_vertex_range[stop - 1]))
    f1 = int(np.sum(arrays.branch_face_range[stop - 1]))
    return _part(arrays, slice(v0, v1), slice(f0, f1), v0)


def mesh_whole(arrays: MeshArrays) -> dict:
    return _part(arrays, slice(None), slice(None), 0)


def branch_runs(arrays: MeshArrays, max_bones: int) -> list[tuple[int, int]]:
    """The branches cut into consecutive runs (first, stop) of at most ``max_bones`` bones
    each (a single branch with more bones is a run of its own); one run when the whole tree
    has no more. A branch's vertices are bound to the branch's own bones and no bone
    belongs to two branches, so a run's bone count is the sum of its branches' counts
    (smooth joints add, where a branch starts, the parent branch's bone on top).

    Why: each mesh object holds its own vertex groups, and ``vertex_groups.new`` is
    quadratic in the groups of one object (it checks the name against every group), so a
    tree of n bones written as n / max_bones objects costs about n * max_bones, not n^2."""
    n_branches = len(arrays.branch_vertex_range)
    first_vertex = np.unique(arrays.vertex_bone, return_index=True)[1]
    branch_of_bone = np.searchsorted(arrays.branch_vertex_range[:, 0], first_vertex,
                                     side="right") - 1
    bones = np.bincount(branch_of_bone, minlength=n_branches).tolist()
    runs, first, total = [], 0, 0
    for b, n in enumerate(bones):
        if total and total + n > max_bones:
            runs.append((first, b))
            first, total = b, 0
        total += n
    runs.append((first, n_branches))
    return runs


def _part(a: MeshArrays, vs: slice, fs: slice, v0: int) -> dict:
    tri = a.triangles[fs]
    corner = slice(None if fs.start is None else fs.start * 3,
                   None if fs.stop is None else fs.stop * 3)
    return {
        "positions": a.positions[vs],
        "triangles": tri - np.int32(v0) if v0 else tri,
        "corner_uv": a.corner_uv[corner],
        "material_index": a.material_index[fs],
        "smooth": a.smooth[fs],
        "vertex_bone": a.vertex_bone[vs],
        "wind_color": None if a.wind_color is None else a.wind_color[vs],
        "wind_uv": None if a.wind_uv is None else a.wind_uv[vs],
        "skin_bones": None if a.skin_bones is None else a.skin_bones[vs],
        "skin_weights": None if a.skin_weights is None else a.skin_weights[vs],
    }


def fill_mesh_object(ob, part: dict, bone_names: list):
    """Write ``part`` into the empty mesh of ``ob``, with one vertex group per bone that
    the part uses (named after the bone), each vertex weighted 1.0 to its bone."""
    me = ob.data
    positions = np.ascontiguousarray(part["positions"], np.float32)
    me.vertices.add(len(positions))
    # The position attribute takes the array as is; vertices.foreach_set("co") is 40x slower.
    me.attributes["position"].data.foreach_set("vector", positions.ravel())
    if part.get("skin_weights") is not None:
        _write_blended_weights(ob, part["skin_bones"], part["skin_weights"], bone_names)
    else:
        _write_weights(ob, part["vertex_bone"], bone_names)
    _write_faces(me, part)


# VertexGroup.add costs about 100 ns an index plus 2.5 ns an index for each group before
# its own in the object's list; the bmesh route about 320 ns a vertex (bpy 5.0.1, 4.2.23
# alike). So add is the cheaper route while the mean place of the vertices' groups is below
# about 90: a tree of few bones or most vertices on its first bones (poplar, 123 bones, mean
# place 60: 21 ms against 37; oak, 372 bones, mean place 190: 41 against 21). Both write
# the same weights.
ADD_MEAN_GROUP_PLACE = 88


def _write_weights(ob, vertex_bone: np.ndarray, bone_names: list):
    used, group_of_vertex = np.unique(vertex_bone, return_inverse=True)
    group_of_vertex = group_of_vertex.reshape(-1)
    groups = [ob.vertex_groups.new(name=bone_names[bone]) for bone in used.tolist()]
    if len(group_of_vertex) and group_of_vertex.mean() < ADD_MEAN_GROUP_PLACE:
        order = np.argsort(group_of_vertex, kind="stable")
        ends = np.cumsum(np.bincount(group_of_vertex, minlength=len(groups))).tolist()
        start = 0
        for group, end in zip(groups, ends):
            group.add(order[start:end].tolist(), 1.0, 'REPLACE')
            start = end
        return
    bm = bmesh.new()
    try:
        bm.from_mesh(ob.data)
        layer = bm.verts.layers.deform.verify()
        for vert, group in zip(bm.verts, group_of_vertex.tolist()):
            vert[layer][group] = 1.0
        bm.to_mesh(ob.data)
    finally:
        bm.free()


def _write_blended_weights(ob, bones: np.ndarray, weights: np.ndarray, bone_names: list):
    """Smooth joints (core/geometry/skin.py): up to four (bone, weight) pairs per vertex, the zero
    weights left out. Same bmesh route as the rigid weights; only the blended vertices pay
    for a second pass."""
    used = np.unique(bones[weights > 0])
    for bone in used.tolist():
        ob.vertex_groups.new(name=bone_names[bone])
    group = np.searchsorted(used, bones)
    bm = bmesh.new()
    try:
        bm.from_mesh(ob.data)
        layer = bm.verts.layers.deform.verify()
        bm.verts.ensure_lookup_table()
        for vert, g, w in zip(bm.verts, group[:, 0].tolist(), weights[:, 0].tolist()):
            vert[layer][g] = w
        for slot in range(1, bones.shape[1]):
            rows = np.flatnonzero(weights[:, slot] > 0)
            for i, g, w in zip(rows.tolist(), group[rows, slot].tolist(),
                               weights[rows, slot].tolist()):
                bm.verts[i][layer][g] = w
        bm.to_mesh(ob.data)
    finally:
        bm.free()


def _write_faces(me, part: dict):
    triangles = np.ascontiguousarray(part["triangles"], np.int32)
    n = len(triangles)
    me.loops.add(3 * n)
    me.polygons.add(n)
    # The corner-vertex attribute takes the array as is (~1 ms for 500,000 corners);
    # loops.foreach_set("vertex_index") goes through RNA per corner (~80 ms).
    corner_vert = me.attributes.get(".corner_vert")
    if corner_vert is not None:
        corner_vert.data.foreach_set("value", triangles.ravel())
    else:
        me.loops.foreach_set("vertex_index", triangles.ravel())
    me.polygons.foreach_set("loop_start", np.arange(0, 3 * n, 3, dtype=np.int32))
    me.update(calc_edges=True)
    # A UV map is a 2D float corner attribute; writing it as one is 10x faster than through
    # uv_layers, and it is the mesh's (active) UV map all the same.
    uv = me.attributes.new(UV_NAME, 'FLOAT2', 'CORNER')
    uv.data.foreach_set("vector", np.ascontiguousarray(part["corner_uv"], np.float32).ravel())
    _face_attribute(me, "material_index", "INT", part["material_index"].astype(np.int32))
    _face_attribute(me, "sharp_face", "BOOLEAN", ~part["smooth"])
    _write_wind_data(me, part, triangles)
    me.update()


def _write_wind_data(me, part: dict, triangles: np.ndarray):
    """The shader-wind channels (core/motion/vertex_wind.py) as three UV maps after the bark's
    (glTF TEXCOORD_1..3, FBX UV sets 1..3), never a colour attribute, which glTF viewers
    would multiply into the base colour; the bark's UVMap stays the active map."""
    if part.get("wind_color") is None:
        return
    corners = triangles.ravel()
    for (name, _, _), values in zip(WIND_UV_MAPS, uv_map_arrays(part["wind_color"],
                                                                part["wind_uv"])):
        uv = me.attributes.new(name, 'FLOAT2', 'CORNER')
        uv.data.foreach_set("vector", _corner_pairs(values, corners))
    me.uv_layers.active = me.uv_layers[UV_NAME]
    me.uv_layers[UV_NAME].active_render = True


def _corner_pairs(values: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """The flat float32 (u, v) of each corner's vertex from per-vertex pairs ``values``
    (V, 2). Each pair is gathered as one 64-bit item: a 1-D gather is 4x faster than
    np.take(values, corners, axis=0) (oak, 144,000 corners: 0.4 ms, not 1.9), and the
    bits are the same, only moved."""
    pairs = np.ascontiguousarray(values, np.float32).view(np.int64).reshape(-1)
    return pairs[corners].view(np.float32)


def _face_attribute(me, name, kind, values):
    """Face attributes directly: 10-100x faster than polygons.foreach_set on big meshes."""
    attr = me.attributes.get(name) or me.attributes.new(name, kind, 'FACE')
    attr.data.foreach_set("value", values)


def new_mesh_object(name: str, collections) -> "bpy.types.Object":
    me = bpy.data.meshes.new(name)
    ob = bpy.data.objects.new(name, me)
    for coll in collections:
        coll.objects.link(ob)
    return ob


def ensure_armature_modifier(ob, arm_ob):
    """The one Armature modifier that binds ``ob`` to the tree's armature (kept, not
    duplicated, when a tree is regenerated)."""
    for mod in ob.modifiers:
        if mod.type == 'ARMATURE' and (mod.object is None or mod.object == arm_ob):
            mod.object = arm_ob
            break
    else:
        mod = ob.modifiers.new("Armature", 'ARMATURE')
        mod.object = arm_ob
    mod.use_vertex_groups = True
    mod.use_bone_envelopes = False
    return mod
