"""Engine data through the command: the shader-wind channels reach the glb (TEXCOORD_1..3,
no COLOR_0 to tint it) and the FBX (UV sets 1..3, no vertex colours) with their values,
and the files stay validator-clean."""

from __future__ import annotations

import numpy as np
import pytest

from tests.helpers.cli import SMALL, blender_child, treegen
from tests.helpers.gltf import Glb, validate
from treegen_addon.core import TreeGrowthProperties, build_tree
from treegen_addon.core.motion.vertex_wind import UV_MAPS, uv_map_arrays

WIND_ATTRIBUTES = [attribute for _, attribute, _ in UV_MAPS]


@pytest.fixture(scope="module")
def engine_files(tmp_path_factory):
    out = tmp_path_factory.mktemp("engine")
    proc = treegen("generate", "--seed", 4, "--shader-wind", "--format", "glb,fbx", "--out",
                   out, *SMALL)
    assert proc.returncode == 0, proc.stderr
    return out


def _primitive_arrays(glb):
    """Per primitive (bark, leaves): the attribute arrays by name."""
    (mesh,) = glb.json["meshes"]
    return [{k: glb.accessor(i) for k, i in prim["attributes"].items()}
            for prim in mesh["primitives"]]


def _model_rows():
    """The model's six channels per vertex, as the glTF carries them (v flipped)."""
    model = build_tree(TreeGrowthProperties(seed=4, wind_period=2.0, shader_wind=True))
    maps = uv_map_arrays(model.mesh.wind_color, model.mesh.wind_uv)
    return np.concatenate([np.stack([m[:, 0], 1.0 - m[:, 1]], axis=1) for m in maps], axis=1)


def test_glb_carries_the_wind_uv_maps_no_colour_and_validates(engine_files):
    path = engine_files / "default_4.glb"
    (report,) = validate(path)
    assert (report["errors"], report["warnings"]) == (0, 0), report["messages"]
    rows = _model_rows()
    for attrs in _primitive_arrays(Glb(path)):
        assert not any(name.startswith("COLOR_") for name in attrs)   # nothing to tint with
        assert set(WIND_ATTRIBUTES) <= set(attrs)
        got = np.concatenate([attrs[name] for name in WIND_ATTRIBUTES], axis=1)
        assert got.shape[1] == 6 and got.min() >= 0 and got.max() <= 1
        # every exported row of six is one of the model's vertex rows (float UVs)
        sample = got[:: max(1, len(got) // 200)]
        d = np.abs(sample[:, None, :] - rows[None, :, :]).max(axis=2).min(axis=1)
        assert d.max() < 1e-5


def test_without_shader_wind_the_attributes_are_left_out(tmp_path):
    """Off in the chapter's defaults: the bark's UVs only."""
    proc = treegen("generate", "--seed", 4, "--out", tmp_path, *SMALL)
    assert proc.returncode == 0, proc.stderr
    for attrs in _primitive_arrays(Glb(tmp_path / "default_4.glb")):
        assert "TEXCOORD_0" in attrs
        assert not any(name in attrs for name in WIND_ATTRIBUTES + ["COLOR_0"])


FBX_UVS = r'''
    import json, os, sys
    import bpy
    import numpy as np
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_scene.fbx(filepath=sys.argv[1])
    me = bpy.data.objects["Tree_Mesh"].data
    ranges = {}
    for uv in me.uv_layers:
        arr = np.zeros(len(uv.data) * 2, np.float32)
        uv.data.foreach_get("uv", arr)
        arr = arr.reshape(-1, 2)
        ranges[uv.name] = [arr.min(0).tolist(), arr.max(0).tolist()]
    facts = {"colours": [a.name for a in me.color_attributes],
             "uvs": [u.name for u in me.uv_layers], "ranges": ranges}
    print("TREEGEN_RESULT " + json.dumps(facts), flush=True)
    os._exit(0)
'''


def test_fbx_reimports_with_the_wind_uv_sets_and_no_colours(engine_files):
    facts = blender_child(FBX_UVS, engine_files / "default_4.fbx")
    assert facts["colours"] == []
    assert facts["uvs"] == ["UVMap"] + [name for name, _, _ in UV_MAPS]
    model = build_tree(TreeGrowthProperties(seed=4, wind_period=2.0, shader_wind=True))
    # FBX keeps Blender's UV convention: the channels come back as they are
    for (name, _, _), want in zip(UV_MAPS, uv_map_arrays(model.mesh.wind_color,
                                                         model.mesh.wind_uv)):
        lo, hi = facts["ranges"][name]
        assert np.allclose(lo, want.min(0), atol=1e-5), name
        assert np.allclose(hi, want.max(0), atol=1e-5), name


def test_smooth_joints_reach_the_glb_as_blended_weights(tmp_path):
    proc = treegen("generate", "--seed", 4, "--set", "smooth_joints=0.5", "--out", tmp_path,
                   *SMALL)
    assert proc.returncode == 0, proc.stderr
    path = tmp_path / "default_4.glb"
    (report,) = validate(path)
    assert (report["errors"], report["warnings"]) == (0, 0), report["messages"]
    for attrs in _primitive_arrays(Glb(path)):
        w = attrs["WEIGHTS_0"].astype(np.float64)
        assert np.allclose(w.sum(axis=1), 1.0, atol=2e-3)
        assert np.all(np.diff(w, axis=1) <= 1e-6)          # largest first
        assert ((w > 0).sum(axis=1) == 2).mean() > 0.2     # many vertices blend two bones
