"""Every built-in species goes all the way to an engine: grown in Blender (this line of the
test matrix), exported as glb and FBX with a level of detail, the glb clean under the
Khronos validator, the bone budget and the rigid skin kept, and the FBX read back by
Blender's own importer with the same skeleton."""

from __future__ import annotations

import json

import pytest

from tests.helpers.cli import blender_child
from tests.helpers.gltf import Glb, validate
from treegen_addon.formats import presets

SPECIES = sorted(i.id for i in presets.list_presets(user_dir="/nonexistent-treegen-dir")
                 if i.builtin)

EXPORT_ALL = r'''
import json, sys
from pathlib import Path
import bpy
from treegen_addon.blender import export
from treegen_addon.formats import presets
out = Path(sys.argv[1])
result = {}
for preset_id in json.loads(sys.argv[2]):
    params = presets.load_preset(preset_id).replace(lod=1, wind_period=2.0)
    arm_ob, model = export.build(params)
    export.write_gltf(out / f"{preset_id}.glb", "glb", arm_ob)
    export.write_fbx(out / f"{preset_id}.fbx", "fbx", arm_ob)
    parts = [ob for ob in bpy.data.objects if ob.type == 'MESH']
    groups_per_vertex = max(len(v.groups) for ob in parts for v in ob.data.vertices)
    result[preset_id] = {"bones": len(arm_ob.data.bones), "max_bones": params.max_bones,
                         "model_bones": len(model.bones), "lods": sorted(ob.name for ob in parts),
                         "groups_per_vertex": groups_per_vertex}
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_scene.fbx(filepath=str(out / f"{preset_id}.fbx"))
    arms = [ob for ob in bpy.data.objects if ob.type == 'ARMATURE']
    result[preset_id]["fbx_bones"] = len(arms[0].data.bones) if len(arms) == 1 else -1
print("TREEGEN_RESULT " + json.dumps(result))
export.exit_now(0)   # bpy 4.2 crashes at exit after building a tree, 4.5 can hang there
'''


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    out = tmp_path_factory.mktemp("species")
    return out, blender_child(EXPORT_ALL, out, json.dumps(SPECIES))


def test_every_species_exports_clean_gltf(exported):
    out, _ = exported
    reports = validate(*[out / f"{p}.glb" for p in SPECIES])
    for report in reports:
        assert (report["errors"], report["warnings"]) == (0, 0), report
    for preset_id in SPECIES:
        doc = Glb(out / f"{preset_id}.glb").json
        assert [a["name"] for a in doc["animations"]] == ["Wind"], preset_id
        assert len(doc["skins"]) == 1, preset_id


@pytest.mark.parametrize("preset_id", SPECIES)
def test_species_keep_budget_skin_and_lods(exported, preset_id):
    _, result = exported
    r = result[preset_id]
    assert r["bones"] == r["model_bones"]
    if r["max_bones"]:
        assert r["bones"] <= r["max_bones"]
    assert r["groups_per_vertex"] == 1              # rigid skin, one bone per vertex
    assert r["lods"] == ["Tree_LOD0", "Tree_LOD1"]
    assert r["fbx_bones"] == r["bones"]             # the FBX carries the whole skeleton
