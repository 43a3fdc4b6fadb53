"""A tree model -> Blender data: the armature object ``Tree``, its mesh object(s), materials
and the wind action; and the same rebuilt in place for Regenerate.

Stages, as Rigify's generator: grow (core, no Blender data touched), write new data, swap it
in, then drop the old data. Everything created is recorded in a Ledger so that a failure at
any stage removes it again and leaves the scene as it was.
"""

from __future__ import annotations

import itertools
import json
import time
from collections import OrderedDict
from dataclasses import dataclass

import bpy

import mathutils

from ..core import build_tree
from ..core.build import CLIP_FIELDS, MATERIAL_FIELDS, regrow_tree
from ..core.geometry import colliders
from ..core.grove import build_grove, is_grove
from ..core.params import TreeGrowthProperties
from . import armature, clip_tracks, collision, materials, mesh, render_settings, surroundings
from .properties import params_into

PART_KEY = "treegen_part"   # custom property on our mesh objects: "mesh", "lod", "branch"
PART_INDEX_KEY = "treegen_part_index"   # LOD level or branch UID
WIND_KEY = clip_tracks.WIND_KEY   # custom property on our clip actions
# Channel groups per bone make Blender's (quadratic) F-curve creation 2-3.5x dearer; above
# this many bones the wind curves are left ungrouped (W-large: 1.8 s -> about 0.5 s).
GROUPED_BONES_LIMIT = 500
WIND_ROTATION = clip_tracks.WIND_ROTATION
# A tree with more bones than this gets its (single, full-detail) mesh as several objects,
# Tree_Mesh, Tree_Mesh_2, ..., of whole branches and at most this many bones each: Blender's
# vertex-group creation is quadratic in the groups of one object (W-huge, 62,000 bones: the
# weights took 144 s in one object, 8 s in eight; see blender/mesh.py branch_runs). Levels
# of detail and one-object-per-branch trees are not split.
PART_BONES = 8192
_build_counter = itertools.count()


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


def create_tree(context, params: TreeGrowthProperties, *, location=None, obstacles=None):
    """A new tree at ``location`` (default: the 3D cursor) in the active collection, grown
    around ``obstacles`` (triangles in tree space; default: the scene's obstacle
    collection). Returns (armature object, model). On any error nothing is left behind."""
    started = time.perf_counter()
    location, obstacles = _placed(context, location, obstacles)
    model = build_tree(params, obstacles)
    ledger = Ledger()
    try:
        arm_ob = _new_tree(context, model, location, started, ledger)
    except BaseException:
        ledger.rollback()
        raise
    return arm_ob, model


def create_grove(context, params: TreeGrowthProperties, *, location=None, obstacles=None):
    """A grove's trees grown together (core/grove.py) around ``location`` (default: the 3D
    cursor), each its own armature; every tree stores the grove's parameters and its place,
    so Regenerate regrows its grove. Returns [(armature object, model)]; on any error
    nothing is left behind."""
    started = time.perf_counter()
    location, obstacles = _placed(context, location, obstacles)
    grove = build_grove(params, obstacles)
    base = params.replace(seed=grove[0][0].params.seed)   # the seed resolved for tree 0
    ledger = Ledger()
    out = []
    try:
        for index, (model, place) in enumerate(grove):
            arm_ob = _new_tree(context, model, mathutils.Vector(location) + mathutils.Vector(place),
                               started, ledger)
            _store_grove(arm_ob, base, index, place)
            out.append((arm_ob, model))
    except BaseException:
        ledger.rollback()
        raise
    return out


def _placed(context, location, obstacles):
    """(location, obstacles) of a new tree: the 3D cursor unless given, and the scene's
    obstacle collection in the space of a tree standing there unless given."""
    location = context.scene.cursor.location.copy() if location is None else location
    if obstacles is None:
        obstacles = surroundings.obstacle_triangles(context, mathutils.Matrix.Translation(location))
    return location, obstacles


def place_tree(context, model, location, *, grove_params=None, index=0, place=(0, 0, 0)):
    """A tree from a model already grown (a grove's, grown once for several scenes); with
    ``grove_params`` it stores them and its place in the grove. On error nothing is left."""
    ledger = Ledger()
    try:
        arm_ob = _new_tree(context, model, location, time.perf_counter(), ledger)
        if grove_params is not None:
            _store_grove(arm_ob, grove_params, index, place)
    except BaseException:
        ledger.rollback()
        raise
    return arm_ob


def _new_tree(context, model, location, started, ledger):
    arm_ob = ledger.add(bpy.data.objects.new("Tree", ledger.add(bpy.data.armatures.new("Tree"))))
    context.collection.objects.link(arm_ob)
    arm_ob.location = location
    arm_ob.show_in_front = True
    armature.configure_display(arm_ob.data)
    mats = _new_materials(model.params, ledger)
    _write_tree(context, arm_ob, model, mats, reuse=None, ledger=ledger)
    _store(arm_ob, model, started)
    return arm_ob


def _store_grove(arm_ob, params, index, place):
    """A grove tree keeps the grove's parameters (tree 0's seed), its index and place."""
    params_into(arm_ob.treegen, params)
    arm_ob[surroundings.GROVE_INDEX_KEY] = index
    arm_ob[surroundings.GROVE_PLACE_KEY] = list(place)


def _grown(context, arm_ob, params, previous=None):
    """The model Regenerate builds, the grove's parameters when it is a grove's tree, and
    the parameters changed since ``previous`` when the model shares its geometry (see
    core.build.regrow_tree; None otherwise): the tree alone, or its place in its regrown
    grove (always grown anew)."""
    index = arm_ob.get(surroundings.GROVE_INDEX_KEY)
    if index is None or not is_grove(params):
        space = arm_ob.matrix_world.copy()
        model, changed = regrow_tree(previous, params,
                                     surroundings.obstacle_triangles(context, space))
        return model, None, changed
    place = mathutils.Vector(arm_ob.get(surroundings.GROVE_PLACE_KEY, (0.0, 0.0, 0.0)))
    space = arm_ob.matrix_world @ mathutils.Matrix.Translation(-place)
    grove = build_grove(params, surroundings.obstacle_triangles(context, space))
    if index >= len(grove):
        raise ValueError(f"this tree was number {index + 1} of its grove, which now has "
                         f"{len(grove)} trees: raise grove_columns/grove_rows or add places")
    return grove[index][0], params.replace(seed=grove[0][0].params.seed), None


def regenerate_tree(context, arm_ob, params: TreeGrowthProperties):
    """Rebuild ``arm_ob``'s tree in place: same objects, names, transforms, parents,
    collections and materials. On error the previous tree stays as it was. When wind or
    material parameters changed since the tree was built, and nothing else (the tree as
    that build left it), only its clips or materials are rewritten (_rewrite_in_place)."""
    started = time.perf_counter()
    previous = _previous_build(arm_ob)
    model, grove_params, changed = _grown(context, arm_ob, params,
                                          previous and previous.model)
    if changed:   # an unchanged Regenerate rebuilds (it restores a tree edited by hand)
        _rewrite_in_place(context, arm_ob, model, changed)
        _store(arm_ob, model, started, bounces=previous.bounces)
        return model
    old_parts = {_part_key(p): p for p in tree_parts(arm_ob)}
    old_arm = arm_ob.data
    old_meshes = {key: ob.data for key, ob in old_parts.items()}
    old_capsules = collision.capsule_objects(arm_ob)
    mats = _current_materials(old_parts.values())
    ledger = Ledger()
    ledger.undo(collision.detach(old_capsules))
    try:
        _blank_parts(old_parts, ledger)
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
    if grove_params is not None:
        params_into(arm_ob.treegen, grove_params)
    return model


# The model each tree was last built from, so that a change of wind or material parameters
# alone rewrites only the clips or materials (on the willow a wind edit then takes about
# 20 ms instead of 250). By the armature object's session_uid; the two trees built last
# only (a willow's model holds about 20 MB of arrays). An entry counts only while the tree
# is as that build left it: the build's token in its stats (undo, redo and loading a file
# bring back other stats), the same part objects with the same vertex counts, the bones.
_LAST_BUILDS: "OrderedDict[int, LastBuild]" = OrderedDict()
LAST_BUILDS_KEPT = 2
BUILD_ID_KEY = "build_id"


@dataclass
class LastBuild:
    token: str
    model: object
    parts: dict      # part key -> vertex count
    bones: int
    bounces: int


def _remember_build(arm_ob, model, bounces: int) -> str:
    token = f"{time.time_ns():x}-{next(_build_counter)}"
    parts = {_part_key(p): len(p.data.vertices) for p in tree_parts(arm_ob) if p.data}
    _LAST_BUILDS[arm_ob.session_uid] = LastBuild(token, model, parts,
                                                 len(arm_ob.data.bones), bounces)
    _LAST_BUILDS.move_to_end(arm_ob.session_uid)
    while len(_LAST_BUILDS) > LAST_BUILDS_KEPT:
        _LAST_BUILDS.popitem(last=False)
    return token


def _previous_build(arm_ob) -> LastBuild | None:
    """The tree's last build, if the tree is still as it left it (see _LAST_BUILDS) and it
    has nothing drawn from its materials (an impostor is rendered from them)."""
    last = _LAST_BUILDS.get(arm_ob.session_uid)
    if (last is None or last.model.params.impostor
            or arm_ob.treegen.stats().get(BUILD_ID_KEY) != last.token
            or arm_ob.data is None or len(arm_ob.data.bones) != last.bones):
        return None
    parts = tree_parts(arm_ob)
    if {_part_key(p): len(p.data.vertices) if p.data else -1 for p in parts} != last.parts:
        return None
    if any(p.data is None or len(p.data.materials) < 2 or None in p.data.materials[:2]
           for p in parts):
        return None
    return last


def _rewrite_in_place(context, arm_ob, model, changed: frozenset):
    """The tree's bones and meshes stay; its materials and clips are rewritten as far as
    ``changed`` (parameter names) reaches. On error what was created is removed again."""
    ledger = Ledger()
    try:
        if changed & MATERIAL_FIELDS:
            _refresh_materials(_current_materials(tree_parts(arm_ob)), model.params, ledger)
        if changed & CLIP_FIELDS:
            _write_wind(context, arm_ob, model, ledger)
    except BaseException:
        ledger.rollback()
        raise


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


def _blank_parts(parts: dict, ledger):
    """Give each of a regrown tree's part objects new, empty mesh data before anything else
    changes. Why: writing the bones enters and leaves Edit Mode, and each mode switch
    updates the view layer, which would evaluate the old mesh (Armature modifier and all)
    against the half-built armature: on the willow (198,000 vertices) two such updates
    cost 45-60 ms of a 320 ms regrow; on empty meshes they cost about 1 ms."""
    for ob in parts.values():
        ob.data = ledger.add(bpy.data.meshes.new(ob.data.name if ob.data else ob.name))


def _part_object(arm_ob, name, key, reuse, reused, collections, ledger):
    """The mesh object for part ``key``: the one in ``reuse``, whose mesh data
    _blank_parts made new and empty (``key`` is added to ``reused``), else a new object
    parented to the armature."""
    ob = (reuse or {}).get(key)
    if ob is not None:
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
    """Every clip of the model (the wind loop and any others; blender/clip_tracks.py)."""
    clip_tracks.write_clips(context, arm_ob, model, ledger,
                            group_curves=len(model.bones) <= GROUPED_BONES_LIMIT)


def _drop_old(arm_ob, old_arm, old_parts, old_meshes, reused):
    """After a successful regenerate: remove the replaced data and the old part objects
    that were not reused; give the new data the old names. Only TreeGen's data is touched."""
    for key, ob in old_parts.items():
        if key not in reused:
            blank = ob.data
            bpy.data.objects.remove(ob)
            if blank is not None and not blank.users:
                bpy.data.meshes.remove(blank)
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


def _store(arm_ob, model, started, bounces: int | None = None):
    """The parameters and stats on the tree, and the build remembered (_LAST_BUILDS);
    ``bounces``: the transparent bounces when the leaves are those of the last build."""
    settings = arm_ob.treegen
    params_into(settings, model.params)
    settings.is_tree = True
    settings.last_error = ""
    if bounces is None:
        bounces = render_settings.transparent_bounces_needed(model)
    stats = dict(model.stats)
    stats["build_seconds"] = time.perf_counter() - started
    stats["transparent_bounces"] = bounces
    stats[BUILD_ID_KEY] = _remember_build(arm_ob, model, bounces)
    settings.stats_json = json.dumps(stats)


def convert_to_plain_rig(arm_ob):
    """Drop TreeGen's bookkeeping; the armature, meshes, materials and action stay as
    ordinary Blender data."""
    for part in tree_parts(arm_ob):
        del part[PART_KEY]
        part.pop(PART_INDEX_KEY, None)
    clip_tracks.convert_to_plain(arm_ob)
    arm_ob.property_unset("treegen")
