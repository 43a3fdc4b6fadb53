"""Blender data read back for the Blender-layer tests: the counts of a file's datablocks,
evaluated (deformed) mesh positions and vertex groups, the wind loop of a tree's action, and
its pose compared with a glTF's joints played back as an engine plays them (glTF 2.0
interpolation of the rotation tracks). Imports bpy: for tests that run with Blender."""

from __future__ import annotations

import math

import bpy
import numpy as np
from mathutils import Matrix, Quaternion

from tests.helpers import gltf

# Blender Z up -> glTF Y up: (x, y, z) -> (x, z, -y).
Y_UP = Matrix(((1, 0, 0, 0), (0, 0, 1, 0), (0, -1, 0, 0), (0, 0, 0, 1)))


def data_counts() -> dict:
    """How many objects, meshes, armatures, materials, images and actions the file holds."""
    return {k: len(getattr(bpy.data, k)) for k in
            ("objects", "meshes", "armatures", "materials", "images", "actions")}


def vertex_groups_of(mesh_ob):
    """Per vertex, the (group name, weight) pairs."""
    names = [g.name for g in mesh_ob.vertex_groups]
    return [[(names[g.group], g.weight) for g in v.groups] for v in mesh_ob.data.vertices]


def evaluated_positions(mesh_ob, depsgraph):
    ev = mesh_ob.evaluated_get(depsgraph)
    me = ev.to_mesh()
    co = np.empty(len(me.vertices) * 3, np.float32)
    me.vertices.foreach_get("co", co)
    ev.to_mesh_clear()
    return co.reshape(-1, 3).astype(np.float64)


# --- the wind loop, and the pose against a glTF's joints -------------------------------------

def loop(arm_ob):
    """(first frame, last frame, frames per second) of the tree's wind action."""
    action = arm_ob.animation_data.action
    fps = bpy.context.scene.render.fps / bpy.context.scene.render.fps_base
    return action.frame_start, action.frame_end, fps


def set_frame(frame: float):
    bpy.context.scene.frame_set(int(math.floor(frame)), subframe=frame - math.floor(frame))


def floats(doc, binary, index) -> np.ndarray:
    """A float accessor (times, rotations) as float64."""
    assert doc["accessors"][index]["componentType"] == 5126
    return gltf.accessor(doc, binary, index).astype(np.float64)


def rotation_tracks(doc, binary, animation: int = 0, path: str = "rotation") -> dict:
    """node index -> (times, output, interpolation) of one clip's rotation (or ``path``)
    channels, the first clip's by default."""
    anim = doc["animations"][animation]
    tracks = {}
    for channel in anim["channels"]:
        if channel["target"]["path"] != path:
            continue
        sampler = anim["samplers"][channel["sampler"]]
        tracks[channel["target"]["node"]] = (floats(doc, binary, sampler["input"]).ravel(),
                                             floats(doc, binary, sampler["output"]),
                                             sampler["interpolation"])
    return tracks


def track_at(track, t) -> np.ndarray:
    """The glTF 2.0 interpolation of a rotation track at time t, normalized (x, y, z, w)."""
    times, out, kind = track
    t = min(max(t, times[0]), times[-1])
    k = int(min(np.searchsorted(times, t, side="right") - 1, len(times) - 2))
    dt = times[k + 1] - times[k]
    u = (t - times[k]) / dt
    if kind == "CUBICSPLINE":
        o = out.reshape(-1, 3, 4)
        q = ((2 * u**3 - 3 * u**2 + 1) * o[k, 1] + dt * (u**3 - 2 * u**2 + u) * o[k, 2]
             + (-2 * u**3 + 3 * u**2) * o[k + 1, 1] + dt * (u**3 - u**2) * o[k + 1, 0])
    elif kind == "LINEAR":
        a, b = (Quaternion(out[i][[3, 0, 1, 2]]) for i in (k, k + 1))
        q = np.array(a.slerp(b, u))[[1, 2, 3, 0]]
    else:
        q = out[k]
    return q / np.linalg.norm(q)


def linear_at(track, t) -> np.ndarray:
    """A LINEAR (scale, translation) track's value at time t, clamped to its keys."""
    times, out, kind = track
    assert kind == "LINEAR"
    return np.array([np.interp(t, times, out[:, c]) for c in range(out.shape[1])])


def joint_globals(doc, tracks, t, scales=None) -> dict:
    """Node name -> global 4x4 matrix at time t (glTF frame); ``scales``: scale tracks
    (``rotation_tracks(..., path="scale")``) played too."""
    nodes, out = doc["nodes"], {}
    scales = scales or {}

    def visit(i, parent):
        node = nodes[i]
        r = track_at(tracks[i], t) if i in tracks else node.get("rotation", [0, 0, 0, 1])
        s = linear_at(scales[i], t) if i in scales else node.get("scale", (1, 1, 1))
        local = Matrix.LocRotScale(node.get("translation", (0, 0, 0)),
                                   Quaternion((r[3], r[0], r[1], r[2])), s)
        world = parent @ local
        out[node.get("name")] = np.array(world)
        for child in node.get("children", []):
            visit(child, world)

    for root in doc["scenes"][doc.get("scene", 0)]["nodes"]:
        visit(root, Matrix.Identity(4))
    return out


def largest_pose_difference(arm_ob, doc, binary, times, frame_of, animation: int = 0) -> float:
    """Largest difference between Blender's pose (in glTF's frame) and the glTF's joints,
    playing the file's first clip (or ``animation``)."""
    tracks = rotation_tracks(doc, binary, animation)
    worst = 0.0
    for t in times:
        set_frame(frame_of(t))
        joints = joint_globals(doc, tracks, t)
        for pose_bone in arm_ob.pose.bones:
            blender = np.array(Y_UP @ arm_ob.matrix_world @ pose_bone.matrix)
            worst = max(worst, float(np.abs(blender - joints[pose_bone.name]).max()))
    return worst
