"""The levels of detail of the trees in the export scene (``Tree_LOD0`` ... and the
impostor, the objects ``blender/build.py`` tags as ("lod", level)), and one level alone
for the writers of ``--lod-files per-level``."""

from __future__ import annotations

import contextlib

import bpy

from ..build import PART_INDEX_KEY, PART_KEY, is_tree, tree_parts
from .. import collision


def level_objects(arm_ob) -> list:
    """The tree's level objects, LOD0 first ([] when it has no levels of detail)."""
    levels = [ob for ob in tree_parts(arm_ob) if ob[PART_KEY] == "lod"]
    return sorted(levels, key=lambda ob: int(ob.get(PART_INDEX_KEY, 0)))


def scene_trees() -> list:
    """Every tree (armature) of the export scene, by name: a grove's are several."""
    return sorted((ob for ob in bpy.context.scene.objects if is_tree(ob)),
                  key=lambda ob: ob.name)


def levels_by_tree() -> list[list[tuple[str, int]]]:
    """Per tree, its levels' (object name, triangles), LOD0 first: what
    formats/gltf_lod.add_msft_lod needs (a glTF node is named after its object)."""
    return [[(ob.name, sum(p.loop_total - 2 for p in ob.data.polygons))
             for ob in level_objects(arm)] for arm in scene_trees()]


@contextlib.contextmanager
def only_level(level: int):
    """Every tree's armature and its level ``level`` selected, nothing else (and level 0
    with the tree's collision capsules, which belong to the full-detail mesh), for an
    exporter run with ``use_selection``; the selection and active object as they were
    afterwards."""
    view_layer = bpy.context.view_layer
    before = [ob for ob in view_layer.objects if ob.select_get()]
    active = view_layer.objects.active
    wanted = []
    for arm in scene_trees():
        levels = level_objects(arm)
        if level >= len(levels):
            raise ValueError(f"{arm.name} has no level of detail {level} "
                             f"(levels 0 to {len(levels) - 1})")
        wanted += [arm, levels[level]]
        if level == 0:
            wanted += collision.capsule_objects(arm)
    try:
        for ob in view_layer.objects:
            ob.select_set(ob in wanted)
        view_layer.objects.active = wanted[0] if wanted else None
        yield
    finally:
        for ob in view_layer.objects:
            ob.select_set(ob in before)
        view_layer.objects.active = active
