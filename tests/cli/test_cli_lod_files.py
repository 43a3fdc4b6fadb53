"""Levels of detail in the files, through the command: in one glTF file the lighter levels
hang on Tree_LOD0 as MSFT_lod (outside the scene, so a plain viewer draws LOD0 alone; the
viewer test shows it in three.js) and the file still validates; with ``--lod-files
per-level`` each level is a file of its own, skinned and with the clip, in glTF and FBX;
bad combinations are refused before anything is written."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.helpers.cli import SMALL, blender_child, treegen
from tests.helpers.gltf import Glb, validate

TREE = ["--seed", "3", "--lod", "1", "--set", "impostor=true",
        "--set", "impostor_resolution=64", *SMALL]
LEVELS = ["Tree_LOD0", "Tree_LOD1", "Tree_LOD2"]          # two meshes and the impostor
# What the validator may say about such a file, as information: it knows no MSFT_lod, so
# it cannot see that the lighter levels are used; the impostor's cards have no normal map.
INFOS = {"UNSUPPORTED_EXTENSION", "UNUSED_OBJECT", "UNUSED_MESH_TANGENT"}


def triangles(doc: dict, node: dict) -> int:
    return sum(doc["accessors"][p["indices"]]["count"] // 3
               for p in doc["meshes"][node["mesh"]]["primitives"])


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("lod_files")
    out = {}
    for mode, formats in (("one", "glb"), ("per-level", "glb,fbx")):
        folder = tmp / mode
        proc = treegen("generate", *TREE, "--lod-files", mode, "--format", formats,
                       "--name", "tree", "--out", folder, "--manifest",
                       folder / "manifest.json", "--quiet")
        assert proc.returncode == 0, proc.stderr
        out[mode] = folder
    return out


def test_one_file_carries_the_levels_as_msft_lod_and_validates(runs):
    path = runs["one"] / "tree.glb"
    report = validate(path)[0]
    assert (report["errors"], report["warnings"]) == (0, 0), report["messages"]
    assert {m["code"] for m in report["messages"]} <= INFOS
    doc = Glb(path).json
    by_name = {n.get("name"): i for i, n in enumerate(doc["nodes"])}
    lod0 = doc["nodes"][by_name["Tree_LOD0"]]
    assert lod0["extensions"]["MSFT_lod"]["ids"] == [by_name["Tree_LOD1"], by_name["Tree_LOD2"]]
    coverage = lod0["extras"]["MSFT_screencoverage"]
    assert len(coverage) == 3 and coverage == sorted(coverage, reverse=True)
    roots = doc["scenes"][doc["scene"]]["nodes"]
    assert by_name["Tree_LOD0"] in roots
    assert by_name["Tree_LOD1"] not in roots and by_name["Tree_LOD2"] not in roots
    assert "MSFT_lod" in doc["extensionsUsed"]
    assert "MSFT_lod" not in doc.get("extensionsRequired", [])
    # every level keeps the one skin, so one clip still animates each
    assert {doc["nodes"][by_name[n]]["skin"] for n in LEVELS} == {0}


def test_per_level_files_hold_one_level_each_with_skin_and_clip(runs):
    folder = runs["per-level"]
    manifest = json.loads((folder / "manifest.json").read_text())
    (tree,) = manifest["trees"]
    counts = {lod["object"]: lod["triangles"] for lod in tree["counts"]["lods"]}
    assert sorted(counts) == LEVELS
    listed = sorted(Path(f["path"]).name for f in tree["files"])
    assert listed == sorted([f"tree_LOD{i}.{fmt}" for i in range(3) for fmt in ("glb", "fbx")])
    assert not (folder / "tree.glb").exists() and not (folder / "tree.fbx").exists()
    reports = validate(*(folder / f"tree_LOD{i}.glb" for i in range(3)))
    for level, report in enumerate(reports):
        assert (report["errors"], report["warnings"]) == (0, 0), report["messages"]
        doc = Glb(folder / f"tree_LOD{level}.glb").json
        meshes = [n for n in doc["nodes"] if "mesh" in n]
        assert [n["name"] for n in meshes] == [f"Tree_LOD{level}"]
        assert triangles(doc, meshes[0]) == counts[f"Tree_LOD{level}"]
        assert "skin" in meshes[0] and len(doc["skins"]) == 1
        assert [a["name"] for a in doc["animations"]] == ["Wind"]
        assert "MSFT_lod" not in doc.get("extensionsUsed", [])


FBX_MESHES = r'''
    import json, os, sys
    import bpy
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_scene.fbx(filepath=sys.argv[1])
    out = {"meshes": sorted(o.name for o in bpy.data.objects if o.type == 'MESH'),
           "armatures": sum(o.type == 'ARMATURE' for o in bpy.data.objects),
           "actions": len(bpy.data.actions)}
    print("TREEGEN_RESULT " + json.dumps(out), flush=True)
    os._exit(0)
'''


def test_per_level_fbx_files_hold_one_level_each(runs):
    for level in (1, 2):
        got = blender_child(FBX_MESHES, runs["per-level"] / f"tree_LOD{level}.fbx")
        assert got["meshes"] == [f"Tree_LOD{level}"]
        assert got["armatures"] == 1 and got["actions"] >= 1


@pytest.mark.parametrize("args, message", [
    (["--lod", "0"], "one level of detail"),
    (["--lod", "1", "--format", "usd,blend"], "none of the formats"),
    (["--lod", "1", "--set", "grove_columns=2", "--set", "grove_files=per_tree"],
     "grove_files"),
])
def test_bad_lod_files_combinations_are_refused_before_anything_is_written(
        tmp_path, args, message):
    out = tmp_path / "out"
    proc = treegen("generate", *args, "--lod-files", "per-level", "--out", out)
    assert proc.returncode == 2, proc.stderr
    assert "--lod-files" in proc.stderr and message in proc.stderr
    assert not out.exists()
