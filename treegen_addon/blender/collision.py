"""The tree's collision capsules in Blender (core/geometry/colliders.py computes them): a
``Tree_Collision`` collection of low-poly capsule meshes, each parented to the bone its run
starts on, named by Unreal's FBX import convention (``UCP_<render mesh>_NN``), drawn as
wire and left out of renders.

Each object keeps what it stands for in ``ob[COLLIDER_KEY]`` (the capsule's axis end points
in tree space and its radius), which the glTF writer turns into OMI_physics_shape nodes
without reading the mesh back."""

from __future__ import annotations

import contextlib
import math

import bpy
import numpy as np
from mathutils import Matrix, Vector

from ..core.geometry.colliders import Capsule

COLLECTION_NAME = "Tree_Collision"
COLLIDER_KEY = "treegen_collider"      # on our capsule objects and on their collection
SEGMENTS = 8                           # around the axis
CAP_RINGS = 3                          # rings per hemisphere, the equator included


def capsule_objects(arm_ob) -> list:
    """The capsule objects of this tree, by name."""
    return sorted((c for c in arm_ob.children if COLLIDER_KEY in c), key=lambda c: c.name)


def capsule_mesh_data(radius: float, length: float) -> tuple[list, list]:
    """Vertices and faces of a capsule around the local Z axis, its hemispheres' centres at
    z = -length/2 and +length/2: a bottom pole, CAP_RINGS rings per half, a top pole."""
    verts = [(0.0, 0.0, -length / 2 - radius)]
    rings = []
    for half, sign in ((0, -1.0), (1, 1.0)):
        for k in range(CAP_RINGS):
            # bottom: from near the pole to the equator; top: from the equator up
            step = (k + 1) if half == 0 else (CAP_RINGS - k)
            polar = math.pi / 2 * step / CAP_RINGS          # angle from the pole
            ring_r = radius * math.sin(polar)
            z = sign * (length / 2 + radius * math.cos(polar))
            rings.append(len(verts))
            verts += [(ring_r * math.cos(2 * math.pi * s / SEGMENTS),
                       ring_r * math.sin(2 * math.pi * s / SEGMENTS), z)
                      for s in range(SEGMENTS)]
    verts.append((0.0, 0.0, length / 2 + radius))
    top = len(verts) - 1
    faces = [(0, rings[0] + (s + 1) % SEGMENTS, rings[0] + s) for s in range(SEGMENTS)]
    for a, b in zip(rings, rings[1:]):
        faces += [(a + s, a + (s + 1) % SEGMENTS, b + (s + 1) % SEGMENTS, b + s)
                  for s in range(SEGMENTS)]
    last = rings[-1]
    faces += [(last + s, last + (s + 1) % SEGMENTS, top) for s in range(SEGMENTS)]
    return verts, faces


def capsule_matrix(capsule: Capsule) -> Matrix:
    """Tree space <- capsule's local space (origin at its centre, Z along its axis)."""
    z = Vector(capsule.axis.tolist())
    rotation = z.to_track_quat('Z', 'Y').to_matrix().to_4x4()
    return Matrix.Translation(Vector(capsule.centre.tolist())) @ rotation


def _collection_for(arm_ob, ledger):
    """The tree's Tree_Collision collection: the one its capsules are in, else a new one
    under the armature's first collection (``ledger`` removes it on a rollback)."""
    for ob in capsule_objects(arm_ob):
        for coll in ob.users_collection:
            if COLLIDER_KEY in coll:
                return coll
    coll = bpy.data.collections.new(COLLECTION_NAME)
    coll[COLLIDER_KEY] = True
    (arm_ob.users_collection or [bpy.context.scene.collection])[0].children.link(coll)
    ledger.undo(lambda: bpy.data.collections.remove(coll))
    return coll


def write_capsules(arm_ob, capsules: list, render_name: str, ledger) -> list:
    """One capsule object per capsule, parented to its bone in the armature's rest pose.
    Capsule objects the tree already has are renamed out of the way first (``ledger`` puts
    their names back on a rollback); the caller removes them when the build succeeded."""
    for ob in capsule_objects(arm_ob):
        name = ob.name
        ob.name = f"{name}.old"
        ledger.undo(lambda ob=ob, name=name: _rename(ob, name))
    if not capsules:
        return []
    coll = _collection_for(arm_ob, ledger)
    bones = arm_ob.data.bones
    made = []
    for k, capsule in enumerate(capsules):
        name = f"UCP_{render_name}_{k:02d}"
        verts, faces = capsule_mesh_data(capsule.radius, capsule.length)
        me = ledger.add(bpy.data.meshes.new(name))
        me.from_pydata(verts, [], faces)
        me.update()
        ob = ledger.add(bpy.data.objects.new(name, me))
        coll.objects.link(ob)
        bone = bones[capsule.bone]
        ob.parent = arm_ob
        ob.parent_type = 'BONE'
        ob.parent_bone = bone.name
        # A bone parent's frame is the bone's tail in the pose: at rest, matrix_local moved
        # along the bone's Y by its length.
        at_tail = bone.matrix_local @ Matrix.Translation((0.0, bone.length, 0.0))
        ob.matrix_parent_inverse = Matrix.Identity(4)
        ob.matrix_basis = at_tail.inverted() @ capsule_matrix(capsule)
        ob.display_type = 'WIRE'
        ob.hide_render = True
        ob[COLLIDER_KEY] = {"start": capsule.start.tolist(), "end": capsule.end.tolist(),
                            "radius": capsule.radius, "bone": bone.name}
        made.append(ob)
    return made


def detach(objects):
    """Parent ``objects`` to the armature object instead of their bones, so they do not
    point at bones that a regenerate's new armature data does not have yet (the depsgraph
    warns about every one); returns the function that puts the bone parents back."""
    kept = [(ob, ob.parent_bone, ob.matrix_parent_inverse.copy(), ob.matrix_basis.copy())
            for ob in objects]
    for ob, *_ in kept:
        ob.parent_type = 'OBJECT'

    def restore():
        for ob, bone, inverse, basis in kept:
            ob.parent_type = 'BONE'
            ob.parent_bone = bone
            ob.matrix_parent_inverse = inverse
            ob.matrix_basis = basis
    return restore


def _rename(ob, name: str) -> None:
    """``ob`` called ``name`` again; a rollback's new capsule holding the name (about to be
    removed) steps aside, or Blender would call ``ob`` ``name.001``."""
    clash = bpy.data.objects.get(name)
    if clash is not None and clash != ob:
        clash.name = f"{name}.discarded"
    ob.name = name


def remove_capsules(objects) -> None:
    """Remove capsule objects and their meshes (and their collection once it is empty)."""
    for ob in list(objects):
        me, colls = ob.data, list(ob.users_collection)
        bpy.data.objects.remove(ob)
        if me is not None and me.users == 0:
            bpy.data.meshes.remove(me)
        for coll in colls:
            if COLLIDER_KEY in coll and not coll.objects and not coll.children:
                bpy.data.collections.remove(coll)


def capsules_in_tree_space(arm_ob) -> list:
    """Per capsule object: (name, start, end, radius) as stored, tree space."""
    return [(ob.name, np.array(ob[COLLIDER_KEY]["start"]), np.array(ob[COLLIDER_KEY]["end"]),
             float(ob[COLLIDER_KEY]["radius"])) for ob in capsule_objects(arm_ob)]



@contextlib.contextmanager
def out_of_the_scene(arm_ob):
    """The capsules' collections unlinked from the scene for the duration, so an exporter
    that goes by the view layer leaves them out (Blender 4.2's USD exporter writes
    render-hidden objects too)."""
    links = []
    for coll in {c for ob in capsule_objects(arm_ob) for c in ob.users_collection}:
        for parent in [p for p in bpy.data.collections if coll.name in p.children]:
            links.append((parent, coll))
        for sc in bpy.data.scenes:
            if coll.name in sc.collection.children:
                links.append((sc.collection, coll))
    for parent, coll in links:
        parent.children.unlink(coll)
    try:
        yield
    finally:
        for parent, coll in links:
            parent.children.link(coll)
