"""Collision capsules through the command, read back: the glb carries them as
OMI_physics_shape capsules under one OMI_physics_body static body (no capsule meshes) and
stays validator-clean; the FBX carries UCP_<mesh>_NN capsule meshes under their bones."""

from __future__ import annotations

import numpy as np
import pytest

from tests.helpers.cli import SMALL, blender_child, treegen
from tests.helpers.gltf import Glb, validate
from treegen_addon.core import TreeGrowthProperties, build_tree
from treegen_addon.core.geometry.colliders import tree_capsules
from treegen_addon.formats import gltf_physics

SEED = 2


@pytest.fixture(scope="module")
def collision_files(tmp_path_factory):
    out = tmp_path_factory.mktemp("collision")
    proc = treegen("generate", "--seed", SEED, "--collision", "--format",
                   "glb,fbx,usda", "--out", out, *SMALL)
    assert proc.returncode == 0, proc.stderr
    return out


def core_capsules():
    p = TreeGrowthProperties(seed=SEED, collision=True)
    return tree_capsules(build_tree(p), p.collision_radius, p.collision_max)


def bone_names():
    return build_tree(TreeGrowthProperties(seed=SEED)).bones.names


def test_glb_carries_the_capsules_as_omi_physics_and_validates(collision_files):
    path = collision_files / f"default_{SEED}.glb"
    (report,) = validate(path)
    assert (report["errors"], report["warnings"]) == (0, 0), report["messages"]
    # the validator knows no OMI extension: it says so as information, nothing more
    assert {m["code"] for m in report["messages"]} <= {"UNSUPPORTED_EXTENSION"}
    doc = Glb(path).json
    assert {"OMI_physics_body", "OMI_physics_shape"} <= set(doc["extensionsUsed"])
    assert [m["name"] for m in doc["meshes"]] == ["Tree_Mesh"]      # no capsule meshes
    (body,) = [i for i, n in enumerate(doc["nodes"]) if n.get("name") == "Tree_Collision"]
    assert doc["nodes"][body]["extensions"]["OMI_physics_body"] == {
        "motion": {"type": "static"}}
    assert body in doc["scenes"][doc["scene"]]["nodes"]
    got = gltf_physics.read_capsules(doc)
    want = core_capsules()
    assert len(got) == len(want) > 0
    assert sorted(doc["nodes"][body]["children"]) == [
        i for i, n in enumerate(doc["nodes"]) if n.get("name", "").startswith("UCP_")]
    for (name, start, end, radius), c in zip(got, want):
        assert np.allclose(start, gltf_physics.to_gltf_axes(c.start), atol=1e-6), name
        assert np.allclose(end, gltf_physics.to_gltf_axes(c.end), atol=1e-6), name
        assert radius == pytest.approx(c.radius)


FBX_CAPSULES = r'''
    import json, os, sys
    import bpy
    import numpy as np
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_scene.fbx(filepath=sys.argv[1])
    arm = next(o for o in bpy.data.objects if o.type == 'ARMATURE')
    arm.data.pose_position = 'REST'
    bpy.context.view_layer.update()
    out = {}
    for ob in bpy.data.objects:
        if ob.name.startswith("UCP_"):
            m = ob.matrix_world
            out[ob.name] = {"parent": ob.parent.name if ob.parent else None,
                            "parent_type": ob.parent_type, "bone": ob.parent_bone,
                            "verts": [list(m @ v.co) for v in ob.data.vertices]}
    print("TREEGEN_RESULT " + json.dumps(out), flush=True)
    os._exit(0)
'''


def test_fbx_carries_ucp_capsule_meshes_on_the_capsules(collision_files):
    facts = blender_child(FBX_CAPSULES, collision_files / f"default_{SEED}.fbx")
    want, names = core_capsules(), bone_names()
    assert sorted(facts) == [f"UCP_Tree_Mesh_{k:02d}" for k in range(len(want))]
    for k, c in enumerate(want):
        got = facts[f"UCP_Tree_Mesh_{k:02d}"]
        assert got["parent_type"] == 'BONE' and got["bone"] == names[c.bone]
        v = np.array(got["verts"])
        ab = c.end - c.start
        t = np.clip(((v - c.start) @ ab) / (ab @ ab), 0.0, 1.0)
        d = np.linalg.norm(v - (c.start + t[:, None] * ab), axis=1)
        assert np.abs(d - c.radius).max() < 1e-4, k        # every vertex on the capsule


def test_usd_leaves_the_capsules_out(collision_files):
    text = (collision_files / f"default_{SEED}.usda").read_text()
    assert "Tree_Mesh" in text and "UCP_" not in text and "Tree_Collision" not in text
