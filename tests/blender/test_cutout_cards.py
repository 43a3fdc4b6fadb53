"""A preset with cut-out leaf cards (leaf_card_cutout) as Blender data and as a glb: the
leaf faces are the kind's outline in UV, the mesh is the model's, and the export is clean
under the Khronos validator, its leaves alpha-masked."""

import bpy
import numpy as np

from treegen_addon.blender import build, export
from treegen_addon.core import build_tree
from treegen_addon.core.geometry.leaf_outline import LEAF_OUTLINES
from treegen_addon.formats import gltf_json, presets

from tests.helpers.gltf import validate_one

PRESET = "birch"   # small (about 31,000 triangles), generated oval leaves on twigs, cut out


def test_cut_out_preset_builds_and_exports_a_valid_gltf(scene, tmp_path):
    params = presets.load_preset(PRESET)
    assert params.leaf_card_cutout and not params.leaf_image
    assert bpy.ops.object.treegen_add(preset=PRESET) == {'FINISHED'}
    arm_ob = bpy.context.active_object
    assert build.is_tree(arm_ob)
    (part,) = build.tree_parts(arm_ob)
    me = part.data

    model = build_tree(params)
    assert len(me.vertices) == model.mesh.vertex_count
    assert len(me.polygons) == model.mesh.triangle_count
    assert not me.copy().validate(verbose=False), "the mesh needed fixing"

    # The leaf faces' corners carry the outline's UVs, and nothing else.
    mat_index = np.empty(len(me.polygons), np.int32)
    me.polygons.foreach_get("material_index", mat_index)
    uv = np.empty(2 * len(me.loops), np.float32)
    me.uv_layers["UVMap"].data.foreach_get("uv", uv)
    uv = uv.reshape(-1, 3, 2)[mat_index == 1].reshape(-1, 2)
    outline = np.asarray(LEAF_OUTLINES[params.leaf_kind], np.float32)
    assert len(uv) and {tuple(c) for c in uv} == {tuple(c) for c in outline}

    path = tmp_path / "cutout.glb"
    with export.captured_output():
        export.write_gltf(path, "glb", arm_ob)
    report = validate_one(path)
    assert report["errors"] == 0 and report["warnings"] == 0, report["messages"][:5]
    doc, _ = gltf_json.read(path, "glb")
    assert doc["materials"] and any(m.get("alphaMode") == "MASK" for m in doc["materials"])
