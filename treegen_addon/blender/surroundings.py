"""A tree's surroundings in Blender: the obstacle collection and the grove object picked in
the sidebar (scene properties), read into the arrays core/growth/surroundings.py takes.

Obstacles: every object of the picked collection (and its child collections) that has
geometry, evaluated (modifiers applied), as triangles in the tree's (or grove's) space.
TreeGen's own trees and their meshes are never obstacles. The grove object: its mesh
vertices are the places of a grove's trees, written into grove_positions so the grove is
reproduced by Regenerate, presets and the command line.
"""

from __future__ import annotations

import bpy
import numpy as np

GROVE_INDEX_KEY = "treegen_grove_index"   # custom property: a grove tree's place in its grove
GROVE_PLACE_KEY = "treegen_grove_place"   # and where it stands relative to the grove's origin


def _is_mesh(self, ob):
    return ob.type == 'MESH'


def register():
    bpy.types.Scene.treegen_obstacles = bpy.props.PointerProperty(
        type=bpy.types.Collection, name="Obstacles",
        description="Objects trees grow around (stopped or deflected, obstacle_response) "
                    "and, with light on, that cast shade")
    bpy.types.Scene.treegen_grove_object = bpy.props.PointerProperty(
        type=bpy.types.Object, name="Grove Places", poll=_is_mesh,
        description="A mesh whose vertices are where Add Tree plants a grove's trees")


def unregister():
    del bpy.types.Scene.treegen_grove_object
    del bpy.types.Scene.treegen_obstacles


def _is_treegen(ob) -> bool:
    while ob is not None:
        if ob.type == 'ARMATURE' and getattr(ob, "treegen", None) and ob.treegen.is_tree:
            return True
        ob = ob.parent
    return False


def obstacle_triangles(context, space) -> np.ndarray | None:
    """The scene's obstacle triangles (T, 3, 3) in the space of the 4x4 world matrix
    ``space`` (the tree's or grove's origin), or None when no collection is picked."""
    collection = getattr(context.scene, "treegen_obstacles", None)
    if collection is None:
        return None
    depsgraph = context.evaluated_depsgraph_get()
    to_space = np.array(space.inverted(), dtype=np.float64)
    parts = []
    for ob in collection.all_objects:
        if ob.type not in {'MESH', 'CURVE', 'SURFACE', 'META', 'FONT'} or _is_treegen(ob):
            continue
        evaluated = ob.evaluated_get(depsgraph)
        me = evaluated.to_mesh()
        try:
            me.calc_loop_triangles()
            co = np.empty(len(me.vertices) * 3, dtype=np.float64)
            me.vertices.foreach_get("co", co)
            tri = np.empty(len(me.loop_triangles) * 3, dtype=np.int64)
            me.loop_triangles.foreach_get("vertices", tri)
        finally:
            evaluated.to_mesh_clear()
        matrix = to_space @ np.array(ob.matrix_world, dtype=np.float64)
        co = co.reshape(-1, 3) @ matrix[:3, :3].T + matrix[:3, 3]
        parts.append(co[tri.reshape(-1, 3)])
    return np.concatenate(parts) if parts else np.zeros((0, 3, 3))


def grove_positions_text(context, origin) -> str:
    """The picked grove object's vertices, relative to ``origin`` (world), as a
    grove_positions value; "" when none is picked."""
    ob = getattr(context.scene, "treegen_grove_object", None)
    if ob is None or ob.type != 'MESH':
        return ""
    co = np.empty(len(ob.data.vertices) * 3, dtype=np.float64)
    ob.data.vertices.foreach_get("co", co)
    m = np.array(ob.matrix_world, dtype=np.float64)
    world = co.reshape(-1, 3) @ m[:3, :3].T + m[:3, 3]
    rel = world - np.asarray(origin, dtype=np.float64)
    return "; ".join(f"{x:.4f},{y:.4f}" for x, y in rel[:, :2].tolist())
