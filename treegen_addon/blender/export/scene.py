"""The scene a tree is exported from: an empty factory scene, the tree at the origin
playing one wind loop, and the counts the manifest records."""

from __future__ import annotations

import re

import bpy

from ...core.params import TreeGrowthProperties
from .. import render_settings

LOD_NAME = re.compile(r"^Tree_LOD(\d+)$")


def ensure_properties() -> None:
    """Register the PropertyGroup ``create_tree`` writes, unless it already is (by this
    process or by the enabled add-on). read_factory_settings keeps classes a script
    registered but unregisters an enabled extension's, so this runs before every tree."""
    from .. import properties
    if hasattr(bpy.types.Object, "treegen"):
        return
    if properties.TreeGenSettings.is_registered:  # class kept, pointer gone
        bpy.types.Object.treegen = bpy.props.PointerProperty(type=properties.TreeGenSettings)
        return
    properties.register()


def reset_scene() -> None:
    """An empty factory scene (same frame rate and range in every process)."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    # The wind keys start at the scene's first frame; at 0 the exported clip starts at
    # t = 0 (the glTF exporter slides only sampled animation to zero).
    bpy.context.scene.frame_start = 0
    ensure_properties()


def build(params: TreeGrowthProperties, obstacles=None):
    """The tree at the origin of a fresh scene, grown around ``obstacles`` (triangles, or
    None); (armature object, model)."""
    from ..build import create_tree
    reset_scene()
    arm_ob, model = create_tree(bpy.context, params, location=(0.0, 0.0, 0.0),
                                obstacles=obstacles)
    # The saved .blend renders the crown in Cycles as it should (render_settings.py).
    render_settings.raise_transparent_bounces(
        bpy.context.scene, arm_ob.treegen.stats()["transparent_bounces"])
    _play_one_loop(arm_ob)
    return arm_ob, model


def grove_scenes(params: TreeGrowthProperties, obstacles=None):
    """A grove for export, grown once (core/grove.py): yields (tree index or None, [(arm_ob,
    model)]) - every tree in one fresh scene (index None) with grove_files "one", else one
    fresh scene per tree, the tree at its grove place."""
    from ...core.grove import build_grove
    from ..build import place_tree
    grove = build_grove(params, obstacles)
    base = params.replace(seed=grove[0][0].params.seed)
    members = [(i, model, place) for i, (model, place) in enumerate(grove)]
    groups = ([(None, members)] if params.grove_files == "one"
              else [(member[0], [member]) for member in members])
    for index, group in groups:
        reset_scene()
        trees = [(place_tree(bpy.context, model, place, grove_params=base, index=i,
                             place=place), model) for i, model, place in group]
        needed = max(arm.treegen.stats()["transparent_bounces"] for arm, _ in trees)
        render_settings.raise_transparent_bounces(bpy.context.scene, needed)
        _play_one_loop(trees[0][0])
        yield index, trees


def _play_one_loop(arm_ob) -> None:
    """Scene range = one wind loop, so the saved .blend plays it seamlessly (the closing
    key equals the first, so playback wraps one frame before it); a clip that plays once
    (Grow, when it is the first clip) to its last key."""
    action = wind_action(arm_ob)
    if action is None or not action.use_frame_range:
        return
    scene = bpy.context.scene
    first, last = int(round(action.frame_start)), int(round(action.frame_end))
    if last - 1 > first:
        scene.frame_start, scene.frame_end = first, last - 1 if action.use_cyclic else last
        scene.frame_set(first)


def wind_action(arm_ob):
    adt = arm_ob.animation_data
    return adt.action if adt is not None else None


def _mesh_counts(ob) -> dict:
    me = ob.data
    return {"object": ob.name, "vertices": len(me.vertices),
            "triangles": sum(p.loop_total - 2 for p in me.polygons)}


def tree_counts(arm_ob, model) -> dict:
    """What the manifest records: the model's counts, plus vertices and triangles per
    level of detail - from the Tree_LOD<i> objects when the build made them, else from
    the tree's mesh object(s)."""
    counts = {k: v for k, v in model.stats.items()
              if k != "seed" and not k.endswith("_seconds")}
    counts["armature_bones"] = len(arm_ob.data.bones)
    lods = sorted(((int(m.group(1)), ob) for ob in bpy.data.objects
                   if ob.type == 'MESH' and (m := LOD_NAME.match(ob.name))),
                  key=lambda item: item[0])
    if lods:
        counts["lods"] = [dict(lod=level, **_mesh_counts(ob)) for level, ob in lods]
    else:
        meshes = [ob for ob in bpy.data.objects if ob.type == 'MESH']
        parts = [_mesh_counts(ob) for ob in meshes]
        counts["lods"] = [{"lod": 0,
                           "object": meshes[0].name if len(meshes) == 1 else
                           [ob.name for ob in meshes],
                           "vertices": sum(p["vertices"] for p in parts),
                           "triangles": sum(p["triangles"] for p in parts)}]
    return counts
