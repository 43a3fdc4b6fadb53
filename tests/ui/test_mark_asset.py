"""The sidebar's Mark as Asset on the active tree: a collection of exactly the tree's
objects marked as an asset with its tags, the species' catalog and a rendered preview,
the scene otherwise as it was; a second run reuses it; in a file saved inside an asset
library the catalog is filed in the library's blender_assets.cats.txt, and the saved file
reads back as an asset library. (tests/ui/test_ui_draw.py checks the sidebar offers it.)"""

import bpy
import numpy as np
import pytest

from treegen_addon.blender import asset
from treegen_addon.formats import asset_catalogs

SMALL_TREE = dict(preset="lab_tree")


def _small_tree_with_capsules():
    assert bpy.ops.object.treegen_add(**SMALL_TREE) == {'FINISHED'}
    tree = bpy.context.active_object
    tree.treegen.collision = True
    assert bpy.ops.object.treegen_regenerate() == {'FINISHED'}
    return tree


def _scene_state(scene):
    return {"objects": sorted(o.name for o in scene.objects),
            "children": sorted(c.name for c in scene.collection.children),
            "scenes": len(bpy.data.scenes), "cameras": len(bpy.data.cameras),
            "lights": len(bpy.data.lights), "worlds": len(bpy.data.worlds),
            "images": sorted(i.name for i in bpy.data.images),
            "frame": scene.frame_current}


def test_mark_as_asset_makes_a_tagged_previewed_asset_and_leaves_the_scene(scene):
    tree = _small_tree_with_capsules()
    before = _scene_state(scene)
    assert bpy.ops.object.treegen_mark_asset.poll()
    assert bpy.ops.object.treegen_mark_asset(species="oak") == {'FINISHED'}
    assert _scene_state(scene) == before          # no render scene, camera, sun left over
    (coll,) = [c for c in bpy.data.collections if c.asset_data is not None]
    assert sorted(o.name for o in coll.objects) == sorted(
        [tree.name] + [o.name for o in tree.children_recursive])
    assert any(o.name.startswith("UCP_") for o in coll.objects)
    stats = tree.treegen.stats()
    assert [t.name for t in coll.asset_data.tags] == [
        "TreeGen", "oak", f"seed {tree.treegen.seed}", f"{len(tree.data.bones)} bones",
        f"{stats['triangles']} triangles"]
    assert coll.asset_data.catalog_id == asset_catalogs.species_catalog("oak")[0]
    px = np.array(coll.preview.image_pixels_float[:]).reshape(-1, 4)
    assert tuple(coll.preview.image_size) == (asset.PREVIEW_SIZE, asset.PREVIEW_SIZE)
    assert px[:, :3].std() > 0.02                 # a picture of the tree, not a flat colour
    # Again, with another species: the same collection, retagged.
    assert bpy.ops.object.treegen_mark_asset(species="birch") == {'FINISHED'}
    assert [c for c in bpy.data.collections if c.asset_data is not None] == [coll]
    assert "birch" in [t.name for t in coll.asset_data.tags]
    assert "oak" not in [t.name for t in coll.asset_data.tags]


def test_mark_as_asset_needs_a_tree(scene):
    bpy.ops.object.empty_add()
    assert not bpy.ops.object.treegen_mark_asset.poll()


@pytest.fixture
def asset_library(tmp_path):
    """``tmp_path`` as an asset library of the Preferences, with a user's own catalog file."""
    libs = bpy.context.preferences.filepaths.asset_libraries
    assert bpy.ops.preferences.asset_library_add(directory=str(tmp_path)) == {'FINISHED'}
    (tmp_path / asset_catalogs.FILE_NAME).write_text(
        "VERSION 1\n0b8f2a34-1111-4222-8333-944455556666:Rocks:Rocks\n")
    yield tmp_path
    # (read_factory_settings resets the Preferences too, which may have removed it already)
    for index, lib in enumerate(libs):
        if lib.path.rstrip("/") == str(tmp_path):
            bpy.ops.preferences.asset_library_remove(index=index)
            break


def test_in_an_asset_library_the_catalog_is_filed_and_the_file_reads_back(scene, asset_library):
    assert bpy.ops.object.treegen_add(**SMALL_TREE) == {'FINISHED'}
    path = asset_library / "trees.blend"
    assert bpy.ops.wm.save_as_mainfile(filepath=str(path)) == {'FINISHED'}
    assert bpy.ops.object.treegen_mark_asset(species="oak") == {'FINISHED'}
    catalogs = asset_catalogs.parse((asset_library / asset_catalogs.FILE_NAME).read_text())
    assert catalogs == [("0b8f2a34-1111-4222-8333-944455556666", "Rocks", "Rocks"),
                        asset_catalogs.species_catalog("oak")]
    assert bpy.ops.wm.save_mainfile() == {'FINISHED'}
    bpy.ops.wm.read_factory_settings(use_empty=True)    # a library is read from elsewhere
    with bpy.data.libraries.load(str(path), assets_only=True) as (src, _dst):
        assert list(src.collections) == ["Tree"]
