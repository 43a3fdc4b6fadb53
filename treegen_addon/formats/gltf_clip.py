"""The animation clips of a glTF file, written by TreeGen from the rig's keys: the wind clips' angle keys
(rotation channels) and the Grow clip's scale keys (scale channels), one named animation each.

The tree's pose bones turn about one constant axis each, and one F-curve per bone keys the
angle (``blender/animation.py``). Blender's glTF exporter samples such bones every frame,
so the command line exports the tree without animation and adds the clip here: one
rotation channel per bone, TreeGen's own keys (the same key times), as quaternions -
``CUBICSPLINE`` for Bezier curves, with the tangents the angle's Bezier handles give, or
``LINEAR`` (which glTF plays as slerp: exactly Blender's linear angle about a fixed axis).

Frames: a joint node's animated rotation is its rest rotation (the exporter's ``rotation``:
the bone's rest pose relative to its parent; for a root bone with the armature's transform
and the Z-up to Y-up turn in front) times the pose bone's own rotation, which is in the
bone's rest space - a bone's frame is the same in Blender and glTF, only the root carries
the axis change. The first key's in-tangent and the last key's out-tangent are zero (never
used inside the loop), as Blender's exporter writes them. The last key equals the first (the same angle), so the loop closes exactly.

Nothing here needs Blender: the file is read, extended and written back with json and numpy
(GLB: the JSON chunk and the BIN chunk; embedded .gltf: the data-URI buffer), in the layout
Blender's exporter uses (compact JSON for GLB, tab-indented for .gltf, key order kept), so
the same tree gives the same bytes.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from . import gltf_json

FLOAT = 5126
# Blender's exporter writes the top-level properties in this order.
ORDER = ("asset", "extensionsUsed", "extensionsRequired", "extensions", "extras", "scene",
         "scenes", "nodes", "cameras", "animations", "materials", "meshes", "textures",
         "images", "skins", "accessors", "bufferViews", "samplers", "buffers")


# --- quaternions (w, x, y, z) -----------------------------------------------------------------

def _qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw], axis=-1)


def clip_samples(rest_xyzw: np.ndarray, axes: np.ndarray, angles: np.ndarray,
                 slope_in: np.ndarray, slope_out: np.ndarray):
    """Per bone and key: glTF rotations (x, y, z, w) and their time derivatives arriving
    and leaving (per unit of the slopes' time). ``rest_xyzw`` (B, 4) node rest rotations,
    ``axes`` (B, 3) bone-space axes, ``angles`` / slopes (B, K)."""
    rest = np.asarray(rest_xyzw, np.float64)[:, None, [3, 0, 1, 2]]          # (B, 1, 4) wxyz
    axis = np.asarray(axes, np.float64)[:, None, :]                           # (B, 1, 3)
    half = angles / 2.0
    c, s = np.cos(half)[..., None], np.sin(half)[..., None]
    pose = np.concatenate([c, axis * s], axis=-1)                             # (B, K, 4)
    d_pose = np.concatenate([-s / 2.0, axis * (c / 2.0)], axis=-1)            # d/d angle
    value = _qmul(rest, pose)
    d_value = _qmul(rest, d_pose)
    wxyz_to_xyzw = [1, 2, 3, 0]
    return (value[..., wxyz_to_xyzw], (d_value * slope_in[..., None])[..., wxyz_to_xyzw],
            (d_value * slope_out[..., None])[..., wxyz_to_xyzw])


# --- the file ---------------------------------------------------------------------------------

def _append(doc: dict, binary: bytearray, array: np.ndarray) -> int:
    """A buffer view over ``array`` (float32, little-endian) at the end of buffer 0."""
    binary.extend(b"\0" * ((4 - len(binary) % 4) % 4))
    data = np.ascontiguousarray(array, "<f4").tobytes()
    views = doc.setdefault("bufferViews", [])
    views.append({"buffer": 0, "byteOffset": len(binary), "byteLength": len(data)})
    binary.extend(data)
    return len(views) - 1


def _accessor(doc: dict, view: int, offset: int, count: int, kind: str, **extra) -> int:
    accessors = doc.setdefault("accessors", [])
    accessor = {"bufferView": view, "componentType": FLOAT, "count": count, "type": kind}
    if offset:
        accessor["byteOffset"] = offset
    accessor.update(extra)
    accessors.append(accessor)
    return len(accessors) - 1


def joint_nodes(doc: dict) -> dict:
    """Bone name -> node index, over every skin's joints."""
    nodes = doc.get("nodes", [])
    return {nodes[j]["name"]: j for skin in doc.get("skins", []) for j in skin["joints"]}


def add_wind_clip(path: Path, fmt: str, keys, fps: float, name: str = "Wind") -> None:
    """Add the clip of ``keys`` (``blender.animation.AngleKeys``) to the glTF file at
    ``path`` (``fmt`` 'glb' or 'gltf'), played at ``fps`` frames per second from t = 0 at
    the first key."""
    add_clips(path, fmt, [(name, keys)], fps)


def add_clips(path: Path, fmt: str, clips, fps: float) -> None:
    """Add one named animation per ``(name, keys)`` of ``clips``, in order: rotation
    channels for a wind clip's ``AngleKeys``, LINEAR scale channels for the Grow clip's
    ``ScaleKeys`` (``blender.animation``); each clip's time starts at 0 at its first key.
    The file is read and written once."""
    path = Path(path)
    doc, binary = gltf_json.read(path, fmt, binary=True)
    index = joint_nodes(doc)
    for name, keys in clips:
        missing = [b for b in keys.bones if b not in index]
        if missing:
            raise ValueError(f"{path}: no joint nodes for bones {missing[:5]}")
        targets = [index[b] for b in keys.bones]
        if hasattr(keys, "scales"):
            _add_scale_animation(doc, binary, targets, keys, float(fps), name)
        else:
            _add_rotation_animation(doc, binary, targets, keys, float(fps), name)
    doc["buffers"][0]["byteLength"] = len(binary)
    rank = {key: i for i, key in enumerate(ORDER)}
    doc = dict(sorted(doc.items(), key=lambda item: rank.get(item[0], len(ORDER))))
    gltf_json.write(path, fmt, doc, binary)


def _time_accessor(doc, binary, frames, per_second) -> int:
    times32 = ((frames - frames[0]) / per_second).astype(np.float32)
    view = _append(doc, binary, times32)
    return _accessor(doc, view, 0, len(times32), "SCALAR", min=[float(times32[0])],
                     max=[float(times32[-1])])


def _add_animation(doc, binary, targets, out, time_acc, interpolation, path, name):
    """One animation: a sampler and a channel per target node, over the rows of ``out``
    (B, n, components)."""
    out_view = _append(doc, binary, out)
    stride = out.shape[1] * out.shape[2] * 4
    kind = {3: "VEC3", 4: "VEC4"}[out.shape[2]]
    samplers, channels = [], []
    for b, node in enumerate(targets):
        acc = _accessor(doc, out_view, b * stride, out.shape[1], kind)
        samplers.append({"input": time_acc, "interpolation": interpolation, "output": acc})
        channels.append({"sampler": b, "target": {"node": node, "path": path}})
    doc.setdefault("animations", []).append(
        {"channels": channels, "name": name, "samplers": samplers})


def _add_rotation_animation(doc, binary, targets, keys, per_second, name) -> None:
    nodes = doc["nodes"]
    rest = np.array([nodes[n].get("rotation", [0.0, 0.0, 0.0, 1.0]) for n in targets])
    value, tan_in, tan_out = clip_samples(rest, keys.axes, keys.angles,
                                          keys.slope_in * per_second,
                                          keys.slope_out * per_second)
    B, K = keys.angles.shape
    if keys.interpolation == 'BEZIER':
        tan_in[:, 0] = 0.0
        tan_out[:, -1] = 0.0
        out = np.stack([tan_in, value, tan_out], axis=2).reshape(B, 3 * K, 4)
        interpolation = "CUBICSPLINE"
    else:
        out = value
        interpolation = "LINEAR"
    time_acc = _time_accessor(doc, binary, keys.frames, per_second)
    _add_animation(doc, binary, targets, out, time_acc, interpolation, "rotation", name)


def _add_scale_animation(doc, binary, targets, keys, per_second, name) -> None:
    """The Grow clip: uniform scale keys, LINEAR (Blender's linear keys, component by
    component, are glTF's LINEAR scale)."""
    out = np.repeat(np.asarray(keys.scales, np.float64)[..., None], 3, axis=-1)
    time_acc = _time_accessor(doc, binary, keys.frames, per_second)
    _add_animation(doc, binary, targets, out, time_acc, "LINEAR", "scale", name)
