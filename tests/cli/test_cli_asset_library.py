"""`treegen generate --asset-library DIR`, read back as Blender reads an asset library: the
.blend files' assets through ``bpy.data.libraries.load(path, assets_only=True)`` (the
tree's collection, its tags, the species' catalog, a rendered preview), the catalog file
parsed with the user's own catalog kept through the merge, an appended asset that still
plays its wind, a rerun that adds nothing; bad folders refused with nothing written."""

from __future__ import annotations

import json

import pytest

from tests.helpers.cli import SMALL, blender_child, treegen
from treegen_addon.formats import asset_catalogs

TREE = ["--preset", "lab_tree", "--seeds", "3,4", "--collision", *SMALL]
USER_CATALOG = "0b8f2a34-1111-4222-8333-944455556666:Rocks/Granite:Rocks-Granite"
USER_FILE = f"VERSION 1\n\n# my rocks\n{USER_CATALOG}\n"


@pytest.fixture(scope="module")
def library(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("assets")
    lib = tmp / "lib"
    lib.mkdir()
    (lib / asset_catalogs.FILE_NAME).write_text(USER_FILE)
    proc = treegen("generate", *TREE, "--asset-library", lib, "--out", tmp / "out",
                   "--manifest", tmp / "manifest.json", "--quiet")
    assert proc.returncode == 0, proc.stderr
    return {"lib": lib, "tmp": tmp, "manifest": json.loads((tmp / "manifest.json").read_text())}


READ_ASSETS = r'''
    import json, os, sys
    import bpy
    import numpy as np
    bpy.ops.wm.read_factory_settings(use_empty=True)
    path = sys.argv[1]
    with bpy.data.libraries.load(path, assets_only=True) as (src, dst):
        listed = {"collections": list(src.collections), "objects": list(src.objects),
                  "meshes": list(src.meshes), "actions": list(src.actions)}
        dst.collections = list(src.collections)
    (coll,) = dst.collections
    data = coll.asset_data
    preview = coll.preview
    px = np.array(preview.image_pixels_float[:], np.float32).reshape(-1, 4)
    # Appended into a scene, the tree still plays its wind: the frame moves the vertices.
    bpy.context.scene.collection.children.link(coll)
    arm = next(o for o in coll.all_objects if o.type == 'ARMATURE')
    mesh = next(o for o in coll.all_objects if o.type == 'MESH' and not o.hide_render)
    def positions(frame):
        bpy.context.scene.frame_set(frame)
        ev = mesh.evaluated_get(bpy.context.evaluated_depsgraph_get())
        me = ev.to_mesh()
        co = np.empty(len(me.vertices) * 3)
        me.vertices.foreach_get("co", co)
        ev.to_mesh_clear()
        return co
    rest = positions(0)
    adt = arm.animation_data
    out = {"listed": listed, "name": coll.name, "tags": [t.name for t in data.tags],
           "catalog": data.catalog_id, "author": data.author,
           "preview": list(preview.image_size), "preview_std": float(px[:, :3].std()),
           "preview_alpha": float(px[:, 3].min()),
           "objects": sorted(o.name for o in coll.all_objects),
           "action": adt.action.name if adt is not None and adt.action else None,
           "bones": len(arm.data.bones),
           "moved_at_6": float(np.abs(positions(6) - rest).max()),
           "moved_at_0": float(np.abs(positions(0) - rest).max())}
    print("TREEGEN_RESULT " + json.dumps(out), flush=True)
    os._exit(0)
'''


def test_each_tree_is_an_asset_collection_with_tags_catalog_and_preview(library):
    species = asset_catalogs.species_catalog("lab_tree")
    counts = {t["seed"]: t["counts"] for t in library["manifest"]["trees"]}
    for seed in (3, 4):
        got = blender_child(READ_ASSETS, library["lib"] / f"lab_tree_{seed}.blend")
        # only the collection is an asset; its objects and data come with it
        assert got["listed"] == {"collections": [f"lab_tree_{seed}"], "objects": [],
                                 "meshes": [], "actions": []}
        assert got["tags"] == ["TreeGen", "lab_tree", f"seed {seed}",
                               f"{counts[seed]['armature_bones']} bones",
                               f"{counts[seed]['triangles']} triangles"]
        assert got["bones"] == counts[seed]["armature_bones"]
        assert got["catalog"] == species[0] and got["author"] == "TreeGen"
        assert "Tree" in got["objects"] and "Tree_Mesh" in got["objects"]
        assert any(n.startswith("UCP_") for n in got["objects"])    # the capsules too
        assert got["preview"] == [128, 128]
        assert got["preview_std"] > 0.02          # a picture, not a flat colour
        assert got["action"] == "Tree_Wind"
        assert got["moved_at_6"] > 1e-3           # the appended tree sways
        assert got["moved_at_0"] < 1e-9           # and comes back


def test_the_catalog_file_keeps_the_users_catalog_and_gains_the_species(library):
    path = library["lib"] / asset_catalogs.FILE_NAME
    text = path.read_text()
    assert text.startswith(USER_FILE)
    parsed = asset_catalogs.parse(text)
    assert parsed == [tuple(USER_CATALOG.split(":")), asset_catalogs.species_catalog("lab_tree")]


def test_a_rerun_adds_no_catalog_and_keeps_the_assets(library):
    lib, tmp = library["lib"], library["tmp"]
    before = {p.name: p.read_bytes() for p in lib.iterdir()}
    proc = treegen("generate", *TREE, "--asset-library", lib, "--out", tmp / "out")
    assert proc.returncode == 0, proc.stderr
    assert "skipped" in proc.stderr
    assert {p.name: p.read_bytes() for p in lib.iterdir()} == before


@pytest.mark.parametrize("where, message", [
    ("a_file", "exists and is not a folder"),
    ("a_file/lib", "is not a folder"),
    ("/proc/treegen-library", "--asset-library"),      # not writable even for root
    ("bad_cats", "expected 'VERSION 1'"),
])
def test_a_bad_library_folder_is_refused_and_nothing_is_written(tmp_path, where, message):
    (tmp_path / "a_file").write_text("not a folder")
    (tmp_path / "bad_cats").mkdir()
    (tmp_path / "bad_cats" / asset_catalogs.FILE_NAME).write_text("my notes\n")
    before = {str(p): p.read_bytes() if p.is_file() else None for p in tmp_path.rglob("*")}
    lib = where if where.startswith("/") else tmp_path / where
    proc = treegen("generate", "--asset-library", lib, "--out", tmp_path / "out")
    assert proc.returncode == 2, proc.stderr
    assert "--asset-library" in proc.stderr and message in proc.stderr
    assert {str(p): p.read_bytes() if p.is_file() else None
            for p in tmp_path.rglob("*")} == before


def test_an_asset_file_that_is_also_the_blend_output_is_refused(tmp_path):
    proc = treegen("generate", "--format", "blend", "--out", tmp_path,
                   "--asset-library", tmp_path)
    assert proc.returncode == 2 and "would be both" in proc.stderr, proc.stderr
    assert list(tmp_path.iterdir()) == []
