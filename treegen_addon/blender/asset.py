"""A tree as a Blender asset: its collection (armature, meshes, collision capsules; the
materials, images and clips come with them as their data) marked as an asset, with tags,
a catalog and a rendered preview, for the Asset Browser.

The preview is a small Cycles render in the manual's studio (blender/preview.py), made in
a scene of its own that is removed again, set as the collection's preview the way
Blender's own ``bl_previews_render`` does (``preview_ensure``, ``image_pixels_float``).
Blender's ``ID.asset_generate_preview()`` is not used: under the bpy module (no window,
software EGL) it prints EGL errors and renders an OpenGL thumbnail that is not the lit tree,
and an interactive session would render another picture than the command line; Cycles
renders the same picture in both.

Asset files are saved with ``save_as_mainfile(copy=True)`` from a scene that holds only
the tree (the command line's export scene): ``bpy.data.libraries.write`` would write
exactly the chosen datablocks, but on Blender 5.0.1 it drops their previews (measured: a
collection's preview is gone when the file is read back; 4.2.23 keeps it).
"""

from __future__ import annotations

import os
import tempfile

import bpy
import numpy as np

from . import render_settings
from .build import tree_parts
from .preview import evaluated_points, frame_tree, read_square_png, studio_scene

PREVIEW_SIZE = 128            # Blender's own preview size (the Asset Browser's thumbnails)
PREVIEW_SAMPLES = 8
PREVIEW_AZIMUTH = 20.0
ASSET_OF_KEY = "treegen_asset_of"    # on a collection the sidebar made: its tree's name
AUTHOR = "TreeGen"


def tree_objects(arm_ob) -> list:
    """The tree's objects: the armature and everything under it (mesh parts, collision
    capsules), by name."""
    return [arm_ob] + sorted(arm_ob.children_recursive, key=lambda ob: ob.name)


def collect_scene(scene, name: str):
    """Every object of ``scene`` (the command line's export scene, which holds only the
    tree) in one new collection ``name`` under the scene's collection: objects and child
    collections (the collision capsules' own) moved into it. Returns the collection."""
    top = scene.collection
    coll = bpy.data.collections.new(name)
    for ob in list(top.objects):
        coll.objects.link(ob)
        top.objects.unlink(ob)
    for child in list(top.children):
        coll.children.link(child)
        top.children.unlink(child)
    top.children.link(coll)
    return coll


def collection_for(arm_ob):
    """The asset collection of a tree in the user's scene: the one made for it before, or
    a new one, holding exactly the tree's objects. It is not linked into the scene (the
    objects stay where they are; the asset's fake user keeps it in the file)."""
    coll = next((c for c in bpy.data.collections
                 if c.get(ASSET_OF_KEY) == arm_ob.name and c.library is None), None)
    if coll is None:
        coll = bpy.data.collections.new(arm_ob.name)
        coll[ASSET_OF_KEY] = arm_ob.name
    wanted = tree_objects(arm_ob)
    for ob in list(coll.objects):
        if ob not in wanted:
            coll.objects.unlink(ob)
    for ob in wanted:
        if ob.name not in coll.objects:
            coll.objects.link(ob)
    return coll


def tags_of(arm_ob, species: str) -> list[str]:
    """The asset's tags: TreeGen, the species, the seed, bones and triangles (of the
    full-detail mesh), so the Asset Browser's search finds "oak" or "seed 4"."""
    stats = arm_ob.treegen.stats()
    meshes = [ob for ob in tree_parts(arm_ob) if not ob.hide_render]
    triangles = stats.get("triangles")
    if triangles is None:
        triangles = sum(p.loop_total - 2 for ob in meshes[:1] for p in ob.data.polygons)
    return ["TreeGen", species, f"seed {arm_ob.treegen.seed}",
            f"{len(arm_ob.data.bones)} bones", f"{triangles} triangles"]


def mark(coll, arm_ob, *, species: str, catalog: tuple[str, str, str]) -> None:
    """Mark ``coll`` as an asset with the tree's tags, description and catalog
    (formats/asset_catalogs.species_catalog's (UUID, path, simple name))."""
    if coll.asset_data is None:
        coll.asset_mark()
    data = coll.asset_data
    while len(data.tags):
        data.tags.remove(data.tags[0])
    for tag in tags_of(arm_ob, species):
        data.tags.new(tag, skip_if_exists=True)
    data.catalog_id = catalog[0]
    data.author = AUTHOR
    data.description = (f"TreeGen {species}, seed {arm_ob.treegen.seed}: a rigged tree "
                        f"with its wind clip")


def render_preview(coll, arm_ob, size: int = PREVIEW_SIZE,
                   samples: int = PREVIEW_SAMPLES) -> np.ndarray:
    """A (size, size, 4) float RGBA render of the collection's render-visible meshes, as
    posed now, in the manual's studio; the render's scene, camera, lights, world and
    ground are removed again whatever happens."""
    meshes = [ob for ob in coll.all_objects if ob.type == 'MESH' and not ob.hide_render]
    points = evaluated_points(meshes)
    before = _data_ids()
    scene = bpy.data.scenes.new("TreeGen Asset Preview")
    folder = tempfile.mkdtemp(prefix="treegen_preview_")
    path = os.path.join(folder, "preview.png")
    try:
        scene.collection.children.link(coll)
        studio_scene(scene, samples)
        render_settings.raise_transparent_bounces(
            scene, arm_ob.treegen.stats().get("transparent_bounces", 0))
        frame_tree(scene, points, (size, size), azimuth_deg=PREVIEW_AZIMUTH)
        scene.render.filepath = path
        bpy.ops.render.render(write_still=True, scene=scene.name)
        pixels = read_square_png(path, size)
    finally:
        _remove_new_data(before)
        if os.path.exists(path):
            os.remove(path)
        os.rmdir(folder)
    return pixels


def set_preview(block, pixels: np.ndarray) -> None:
    """``pixels`` ((h, w, 4) floats, bottom row first) as ``block``'s preview."""
    h, w = pixels.shape[:2]
    preview = block.preview_ensure()
    preview.image_size = (w, h)
    preview.image_pixels_float.foreach_set(np.ascontiguousarray(pixels, np.float32).ravel())


# The kinds of datablock the preview render creates (scene, camera, sun, world, ground).
_RENDER_DATA = ("scenes", "objects", "cameras", "lights", "meshes", "worlds", "images")


def _data_ids() -> set:
    return {(kind, block.as_pointer()) for kind in _RENDER_DATA
            for block in getattr(bpy.data, kind)}


def _remove_new_data(before: set) -> None:
    """Remove every datablock of _RENDER_DATA that is not in ``before`` (objects first, so
    their data has no users left)."""
    for kind in _RENDER_DATA:
        collection = getattr(bpy.data, kind)
        for block in [b for b in collection if (kind, b.as_pointer()) not in before]:
            collection.remove(block)
