"""Collision capsules into a glTF file as the OMI physics extensions Godot 4 imports.

``OMI_physics_shape`` (document level) lists one capsule shape per capsule; one node,
``Tree_Collision``, a root of the scene, is a static body (``OMI_physics_body`` motion
``static``) whose children each place one shape (``OMI_physics_body`` ``collider``). That
is the structure Godot's importer (modules/gltf/extensions/physics) turns into one
``StaticBody3D`` with a ``CollisionShape3D`` per capsule: it gives a shape a body only when
the body is its direct parent. The body does not follow the bones: game physics wants a
static tree, and the trunk and limbs the capsules cover barely sway.

A capsule's ``height`` is, as the specification says, the distance between its
hemispheres' centres, along the node's +Y. Godot's importer reads ``radius`` (not the
specification's ``radiusTop``/``radiusBottom``), so the shape carries both; it also takes
``height`` as the full height of its CapsuleShape3D, so in Godot a capsule comes out 2 x
radius shorter, its ends at our hemispheres' centres: still inside the wood.
"""

from __future__ import annotations

import numpy as np

BODY = "OMI_physics_body"
SHAPE = "OMI_physics_shape"
COLLECTION_NODE = "Tree_Collision"


def to_gltf_axes(v) -> np.ndarray:
    """Blender's Z-up tree space -> glTF's Y-up: (x, y, z) -> (x, z, -y)."""
    x, y, z = np.asarray(v, np.float64)
    return np.array([x, z, -y])


def _rotation_y_to(axis: np.ndarray) -> list:
    """The unit quaternion (x, y, z, w) turning +Y onto unit ``axis``."""
    y = np.array([0.0, 1.0, 0.0])
    c = float(np.dot(y, axis))
    if c < -1.0 + 1e-12:
        return [1.0, 0.0, 0.0, 0.0]          # half a turn about X
    cross = np.cross(y, axis)
    q = np.array([cross[0], cross[1], cross[2], 1.0 + c])
    return (q / np.linalg.norm(q)).tolist()


def add_capsules(doc: dict, capsules: list) -> None:
    """Add ``capsules`` - (name, start, end, radius), tree space - to the glTF ``doc``."""
    if not capsules:
        return
    shapes = doc.setdefault("extensions", {}).setdefault(SHAPE, {}).setdefault("shapes", [])
    nodes = doc.setdefault("nodes", [])
    children = []
    for name, start, end, radius in capsules:
        a, b = to_gltf_axes(start), to_gltf_axes(end)
        length = float(np.linalg.norm(b - a))
        axis = (b - a) / length if length > 0 else np.array([0.0, 1.0, 0.0])
        shapes.append({"type": "capsule", "capsule": {
            "height": length, "radiusTop": radius, "radiusBottom": radius, "radius": radius}})
        children.append(len(nodes))
        nodes.append({"name": name, "translation": ((a + b) / 2).tolist(),
                      "rotation": _rotation_y_to(axis),
                      "extensions": {BODY: {"collider": {"shape": len(shapes) - 1}}}})
    nodes.append({"name": COLLECTION_NODE, "children": children,
                  "extensions": {BODY: {"motion": {"type": "static"}}}})
    scene = doc.get("scene", 0)
    doc["scenes"][scene].setdefault("nodes", []).append(len(nodes) - 1)
    used = doc.setdefault("extensionsUsed", [])
    used += [e for e in (BODY, SHAPE) if e not in used]


def read_capsules(doc: dict) -> list:
    """The capsules of a glTF ``doc`` written by add_capsules: (name, start, end, radius) in
    glTF axes, from the nodes' placement and their shapes (for tests and tools)."""
    shapes = doc.get("extensions", {}).get(SHAPE, {}).get("shapes", [])
    out = []
    for node in doc.get("nodes", []):
        collider = node.get("extensions", {}).get(BODY, {}).get("collider")
        if collider is None:
            continue
        shape = shapes[collider["shape"]]["capsule"]
        x, y, z, w = node.get("rotation", [0.0, 0.0, 0.0, 1.0])
        # +Y rotated by (x, y, z, w)
        axis = np.array([2 * (x * y - w * z), 1 - 2 * (x * x + z * z), 2 * (y * z + w * x)])
        centre = np.array(node.get("translation", [0.0, 0.0, 0.0]))
        half = shape["height"] / 2 * axis
        out.append((node["name"], centre - half, centre + half, shape["radiusTop"]))
    return out
