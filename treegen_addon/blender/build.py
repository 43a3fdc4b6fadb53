"""A tree model -> Blender data: the armature object ``Tree``, its mesh object(s), materials
and the wind action; and the same rebuilt in place for Regenerate.

Stages, as Rigify's generator: grow (core, no Blender data touched), write new data, swap it
in, then drop the old data. Everything created is recorded in a Ledger so that a failure at
any stage removes it again and leaves the scene as it was.
"""

from __future__ import annotations

import json
import time

import bpy

from ..core import build_tree, colliders
from ..core.wind import rest_space_axes
from ..core.params import TreeGrowthProperties
from . import animation, armature, collision, materials, mesh, render_settings
from .properties import params_into

PART_KEY = "treegen_part"   # custom property on our mesh objects: "mesh", "lod", "branch"
PART_INDEX_KEY = "treegen_part_index"   # LOD level or branch UID
WIND_KEY = "treegen_wind"   # custom property on our wind action
# Channel groups per bone make Blender's (quadratic) F-curve creation 2-3.5x dearer; above
# this many bones the wind curves are left ungrouped (W-large: 1.8 s -> about 0.5 s).
GROUPED_BONES_LIMIT = 500
# The wind's layout: one angle curve per bone about the bone's constant sway axis (a quarter
# of the quaternion layout's curves; see blender/animation.py).
WIND_ROTATION = 'AXIS_ANGLE'
# A tree with more bones than this gets its (single, full-detail) mesh as several objects,
# Tree_Mesh, Tree_Mesh_2, ..., of whole branches and at most this many bones each: Blender's
# vertex-group creation is quadratic in the groups of one object (W-huge, 62,000 bones: the
# weights took 144 s in one object, 8 s in eight; see blender/mesh.py branch_runs). Levels
# of detail and one-object-per-branch trees are not split.
PART_BONES = 8192


class Ledger:
    """Datablocks created during a build, removed again by rollback(), and changes to
    existing data, undone by it first (most recent first)."""

    def __init__(self):
        self.blocks = []
        self.undos = []

    def add(self, block):
        self.blocks.append(block)
        return block

    def extend(self, blocks):
        self.blocks.extend(blocks)

    def undo(self, restore):
        """Call ``restore()`` on rollback, before the created datablocks go."""
        self.undos.append(restore)

    def rollback(self):
        for restore in reversed(self.undos):
            restore()
        self.undos.clear()
        # Objects first so their data has no users left when it goes.
        for block in sorted(reversed(self.blocks), key=lambda b: not isinstance(b, bpy.types.Object)):
            try:
                _collection_of(block).remove(block)
            except ReferenceError:
                pass  # already removed together with its owner
        self.blocks.clear()


def _collection_of(block):
    kinds = {bpy.types.Object: bpy.data.objects, bpy.types.Mesh: bpy.data.meshes,
             bpy.types.Armature: bpy.data.armatures, bpy.types.Material: bpy.data.materials,
             bpy.types.Image: bpy.data.images, bpy.types.Action: bpy.data.actions}
    for kind, coll in kinds.items():
        if isinstance(block, kind):
            return coll
    raise TypeError(f"no collection for {block!r}")


def is_tree(ob) -> bool:
    return ob is not None and ob.type == 'ARMATURE' and ob.treegen.is_tree


def tree_parts(arm_ob) -> list:
    """The mesh objects TreeGen made for this tree (children tagged as our parts)."""
    return [c for c in arm_ob.children if c.type == 'MESH' and PART_KEY in c]


def create_tree(context, params: TreeGrowthProperties, *, location=None):
    """A new tree at ``location`` (default: the 3D cursor) in the active collection.
    Returns (armature object, model). On any error nothing is left behind."""
    started = time.perf_counter()
    model = build_tree(params)
    ledger = Ledger()
    try:
        arm_ob = ledger.add(bpy.data.objects.new("Tree", ledger.add(bpy.data.armatures.new("Tree"))))
        context.collection.objects.link(arm_ob)
        arm_ob.location = context.scene.cursor.location if location is None else location
        arm_ob.show_in_front = True
        armature.configure_display(arm_ob.data)
        mats = _new_materials(model.params, ledger)
        _write_tree(context, arm_ob, model, mats, reuse=None, ledger=ledger)
        _store(arm_ob, model, started)
    except BaseException:
        ledger.rollback()
        raise
    return arm_ob, model


def regenerate_tree(context, arm_ob, params: TreeGrowthProperties):
    """Rebuild ``arm_ob``'s tree in place: same objects, names, transforms, parents,
    collections and materials. On error the previous tree stays as it was."""
    started = time.perf_counter()
    model = build_tree(params)
    old_parts = {_part_key(p): p for p in tree_parts(arm_ob)}
    old_arm = arm_ob.data
    old_meshes = {key: ob.data for key, ob in old_parts.items()}
    old_capsules = collision.capsule_objects(arm_ob)
    mats = _current_materials(old_parts.values())
    ledger = Ledger()
    ledger.undo(collision.detach(old_capsules))
    try:
        new_arm = ledger.add(bpy.data.armatures.new(old_arm.name))
        new_arm.display_type = old_arm.display_type
        arm_ob.data = new_arm
        mats = _refresh_materials(mats, model.params, ledger)
        reused = _write_tree(context, arm_ob, model, mats, reuse=old_parts, ledger=ledger)
    except BaseException:
        arm_ob.data = old_arm
        for key, ob in old_parts.items():
            ob.data = old_meshes[key]
        ledger.rollback()
        raise
    _drop_old(arm_ob, old_arm, old_parts, old_meshes, reused)
    collision.remove_capsules(old_capsules)
    _store(arm_ob, model, started)
    return model


def _part_key(ob) -> tuple:
    """What a part object stands for: ("mesh", 0), ("lod", level) or ("branch", uid)."""
    return (ob[PART_KEY], int(ob.get(PART_INDEX_KEY, 0)))


def _write_tree(context, arm_ob, model, mats, *, reuse, ledger) -> set:
    """Bones, one mesh object per part, the wind. Parts whose key matches an object in
    ``reuse`` get new mesh data in that object. Returns the keys reused."""
    armature.write_bones(context, arm_ob, model.bones)
    collections = list(arm_ob.users_collection)
    names = model.bones.names
    reused = set()
    render_names = []
    for name, key, part in _parts(model):
        render_names.append(name)
        ob = _part_object(arm_ob, name, key, reuse, reused, collections, ledger)
        mesh.fill_mesh_object(ob, part, names)
        for mat in mats:
            ob.data.materials.append(mat)
        mesh.ensure_armature_modifier(ob, arm_ob)
    if model.params.impostor:
        _write_impostor(arm_ob, model, reuse, reused, collections, ledger)
    _write_capsules(arm_ob, model, render_names[0], ledger)
    _write_wind(context, arm_ob, model, ledger)
    return reused


def _write_capsules(arm_ob, model, render_name, ledger):
    """Collision capsules when asked (blender/collision.py); any old ones are renamed out of
    the way and removed by regenerate_tree once the build succeeded."""
    p = model.params
    found = (colliders.tree_capsules(model, p.collision_radius, p.collision_max)
             if p.collision else [])
    collision.write_capsules(arm_ob, found, render_name, ledger)


def _part_object(arm_ob, name, key, reuse, reused, collections, ledger):
    """The mesh object for part ``key``: the one in ``reuse`` with new (empty) mesh data
    (``key`` is added to ``reused``), else a new object parented to the armature."""
    ob = (reuse or {}).get(key)
    if ob is not None:
        ob.data = ledger.add(bpy.data.meshes.new(ob.data.name if ob.data else name))
        reused.add(key)
        return ob
    ob = ledger.add(mesh.new_mesh_object(name, collections))
    ledger.add(ob.data)
    ob.parent = arm_ob
    ob[PART_KEY], ob[PART_INDEX_KEY] = key
    return ob


def _write_impostor(arm_ob, model, reuse, reused, collections, ledger):
    """The impostor cards, the last level of detail: rendered from the full-detail mesh
    (Tree_LOD0) in its rest pose, bound to the root bone (blender/impostor.py)."""
    from . import impostor
    p = model.params
    level = len(model.lods) + 1
    key = ("lod", level)
    full = next(ob for ob in arm_ob.children if ob.name.startswith("Tree_LOD0")
                and PART_KEY in ob)
    card, atlas, seconds = impostor.build_impostor(arm_ob, full, model, p.impostor_views,
                                                   p.impostor_resolution)
    mat, created = impostor.impostor_material(atlas)
    ledger.extend(created)
    ob = _part_object(arm_ob, f"Tree_LOD{level}", key, reuse, reused, collections, ledger)
    mesh.fill_mesh_object(ob, mesh.mesh_whole(card), model.bones.names)
    ob.data.materials.append(mat)
    mesh.ensure_armature_modifier(ob, arm_ob)
    model.stats["impostor_triangles"] = card.triangle_count
    model.stats["impostor_render_seconds"] = seconds


def _parts(model):
    """(object name, part key, arrays) for each mesh object the tree needs: one mesh (in
    parts for a very large tree, PART_BONES), or levels of detail named as Unity's LOD
    groups expect, or one object per branch."""
    if model.params.one_object_per_branch:
        for b, uid in enumerate(model.branches.begin.tolist()):
            yield f"Mesh_{uid}", ("branch", uid), mesh.mesh_subset(model.mesh, b)
    elif model.lods or model.params.impostor:   # the impostor comes last (_write_impostor)
        for level, arrays in enumerate([model.mesh] + model.lods):
            yield f"Tree_LOD{level}", ("lod", level), mesh.mesh_whole(arrays)
    elif len(model.bones) > PART_BONES:
        runs = mesh.branch_runs(model.mesh, PART_BONES)
        for i, (first, stop) in enumerate(runs):
            yield part_name(i), ("mesh", i), mesh.mesh_branches(model.mesh, first, stop)
    else:
        yield part_name(0), ("mesh", 0), mesh.mesh_whole(model.mesh)


def part_name(index: int) -> str:
    """The name of the ``index``-th (0-based) part of a tree's mesh: Tree_Mesh, Tree_Mesh_2,
    Tree_Mesh_3, ..."""
    return "Tree_Mesh" if index == 0 else f"Tree_Mesh_{index + 1}"


def _textures(params) -> tuple[str, str]:
    """The generated bark and leaf textures ``params`` ask for (their keys)."""
    return (materials.bark_texture_key(params.bark_kind),
            materials.leaf_texture_key(params.leaf_kind, params.leaf_tint, params.leaf_color))


def _new_materials(params, ledger):
    bark, created = materials.build_bark_material("Bark", params.bark_image, params.bark_kind)
    ledger.extend(created)
    leaves, created = materials.build_leaf_material(
        "Leaves", params.leaf_image, params.leaf_kind, params.leaf_tint, params.leaf_color)
    ledger.extend(created)
    return [bark, leaves]


def _current_materials(parts):
    """The materials on the tree's meshes now (slot 0 bark, slot 1 leaves), so an artist's
    material edits survive a regenerate."""
    for part in parts:
        if part.data and len(part.data.materials) >= 2:
            return list(part.data.materials[:2])
    return [None, None]


def _refresh_materials(mats, params, ledger):
    """Keep existing materials; make missing ones; point ours at a changed image path or
    generated texture (kind, tint, colour). A rollback puts the old images back."""
    bark, leaves = mats
    if bark is None or leaves is None:
        fresh = _new_materials(params, ledger)
        return [bark or fresh[0], leaves or fresh[1]]
    bark_texture, leaf_texture = _textures(params)   # validates before anything changes
    for mat, path, texture in ((bark, params.bark_image, bark_texture),
                               (leaves, params.leaf_image, leaf_texture)):
        if materials.material_is_treegen(mat) and materials.needs_image(mat, path, texture):
            restore = materials.image_state(mat)
            ledger.extend(materials.set_material_image(mat, path, texture))
            ledger.undo(restore)
    return [bark, leaves]


def _write_wind(context, arm_ob, model, ledger):
    current = arm_ob.animation_data.action if arm_ob.animation_data else None
    ours = current if current is not None and WIND_KEY in current else None
    if model.wind is None:
        if ours is not None:
            arm_ob.animation_data.action = None
            if ours.users == 0:
                bpy.data.actions.remove(ours)
        return
    scene = context.scene
    fps = scene.render.fps / scene.render.fps_base
    action = animation.write_wind_action(
        arm_ob, model.bones.names, model.wind.times, model.wind.quaternions, fps=fps,
        frame_start=scene.frame_start, name="Tree_Wind", action=ours,
        group_curves=len(model.bones) <= GROUPED_BONES_LIMIT, rotation=WIND_ROTATION,
        axes=rest_space_axes(model.bones, model.wind.axis))
    if ours is None:
        ledger.add(action)
        action[WIND_KEY] = True


def _drop_old(arm_ob, old_arm, old_parts, old_meshes, reused):
    """After a successful regenerate: remove the replaced data and the old part objects
    that were not reused; give the new data the old names. Only TreeGen's data is touched."""
    for key, ob in old_parts.items():
        if key not in reused:
            bpy.data.objects.remove(ob)
    for key, data in old_meshes.items():
        if data is None or data.users:
            continue
        name = data.name
        bpy.data.meshes.remove(data)
        if key in reused:
            old_parts[key].data.name = name
    if old_arm.users == 0:
        name = old_arm.name
        bpy.data.armatures.remove(old_arm)
        arm_ob.data.name = name


def _store(arm_ob, model, started):
    settings = arm_ob.treegen
    params_into(settings, model.params)
    settings.is_tree = True
    settings.last_error = ""
    stats = dict(model.stats)
    stats["build_seconds"] = time.perf_counter() - started
    stats["transparent_bounces"] = render_settings.transparent_bounces_needed(model)
    settings.stats_json = json.dumps(stats)


def convert_to_plain_rig(arm_ob):
    """Drop TreeGen's bookkeeping; the armature, meshes, materials and action stay as
    ordinary Blender data."""
    for part in tree_parts(arm_ob):
        del part[PART_KEY]
        part.pop(PART_INDEX_KEY, None)
    action = arm_ob.animation_data.action if arm_ob.animation_data else None
    if action is not None and WIND_KEY in action:
        del action[WIND_KEY]
    arm_ob.property_unset("treegen")
