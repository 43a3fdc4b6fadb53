"""Impostor far LOD: the atlas has the tree where the tree is and nothing elsewhere, the
cards' outline matches the tree's within a few percent, the card mesh is tiny, on the root
bone, and exports (glTF with MASK alpha, validator-clean; FBX) as the last Tree_LOD<n>."""

from __future__ import annotations

import bpy
import numpy as np
import pytest

from tests.helpers.gltf import glb_json, validate_one
from treegen_addon.blender import export
from treegen_addon.blender import build
from treegen_addon.core import TreeGrowthProperties
from treegen_addon.core.geometry import impostor

VIEWS, RES = 4, 128


@pytest.fixture(scope="module")
def tree():
    p = TreeGrowthProperties(seed=2, impostor=True, impostor_views=VIEWS,
                             impostor_resolution=RES, lod=1, wind_period=2.0)
    arm_ob, model = export.build(p)
    return arm_ob, model


def _atlas():
    image = bpy.data.images[export_image_name()]
    w, h = image.size
    px = np.empty(w * h * 4, np.float32)
    image.pixels.foreach_get(px)
    return px.reshape(h, w, 4)


def export_image_name():
    from treegen_addon.blender.impostor import IMAGE_NAME
    return IMAGE_NAME


def test_cards_are_the_last_lod_tiny_and_on_the_root_bone(tree):
    arm_ob, model = tree
    names = sorted(ob.name for ob in build.tree_parts(arm_ob))
    assert names == ["Tree_LOD0", "Tree_LOD1", "Tree_LOD2"]
    cards = bpy.data.objects["Tree_LOD2"]
    assert sum(len(p.vertices) - 2 for p in cards.data.polygons) == 2 * VIEWS
    assert [g.name for g in cards.vertex_groups] == [model.bones.names[0]]
    assert any(m.type == 'ARMATURE' and m.object == arm_ob for m in cards.modifiers)
    assert [m.name for m in cards.data.materials] == ["Impostor"]
    assert model.stats["impostor_render_seconds"] < 30


def test_atlas_has_the_tree_where_it_is_and_is_clear_elsewhere(tree):
    arm_ob, model = tree
    atlas = _atlas()
    cols, rows = impostor.atlas_grid(VIEWS)
    assert atlas.shape == (rows * RES, cols * RES, 4)
    pos = model.mesh.positions.astype(np.float64)
    for k, view in enumerate(impostor.plan_views(pos, VIEWS)):
        col, row = k % cols, k // cols
        alpha = atlas[row * RES:(row + 1) * RES, col * RES:(col + 1) * RES, 3]
        # the tree's projection in pixels, one pixel of slack
        px = view.size / RES
        s = (pos @ view.right - (view.centre[0] - view.size / 2)) / px
        z = (pos[:, 2] - (view.centre[1] - view.size / 2)) / px
        x0, x1 = int(np.floor(s.min())) - 1, int(np.ceil(s.max())) + 1
        y0, y1 = int(np.floor(z.min())) - 1, int(np.ceil(z.max())) + 1
        outside = np.ones_like(alpha, bool)
        outside[max(y0, 0):y1, max(x0, 0):x1] = False
        assert alpha[outside].max(initial=0.0) == 0.0, k
        assert (alpha > 0.5).mean() > 0.05, k
        # and the trunk's foot is drawn: opaque pixels in the bottom rows near the centre
        foot = alpha[max(y0, 0):max(y0, 0) + 4]
        assert (foot > 0.5).any(), k


def visible_points(model) -> np.ndarray:
    """The tree's points that can be seen: bark vertices, and of every leaf quad the
    corners of the opaque part of its texture (a leaf card's own corners are transparent)."""
    me = model.mesh
    leaves_image = bpy.data.materials["Leaves"].node_tree.nodes["TreeGen Image"].image
    w, h = leaves_image.size
    px = np.empty(w * h * 4, np.float32)
    leaves_image.pixels.foreach_get(px)
    # the opaque texels on a 32 x 32 grid (the extremes of a linear map are among them)
    opaque = px.reshape(h, w, 4)[:, :, 3] > 160 / 255
    grid = opaque[: h // 32 * 32, : w // 32 * 32].reshape(32, h // 32, 32, w // 32)
    ys, xs = np.nonzero(grid.any(axis=(1, 3)))
    samples = np.stack([(xs + 0.5) / 32, (ys + 0.5) / 32], axis=1)
    vert_uv = np.zeros((me.vertex_count, 2))
    vert_uv[me.triangles.ravel()] = me.corner_uv
    leaf = np.zeros(me.vertex_count, bool)
    leaf[me.triangles[me.material_index == 1].ravel()] = True
    pos = me.positions.astype(np.float64)
    q = np.flatnonzero(leaf)[::4][:, None] + np.arange(4)   # four vertices per leaf quad
    qu, qv = vert_uv[q, 0][:, None, :], vert_uv[q, 1][:, None, :]
    u, v = samples[None, :, 0:1], samples[None, :, 1:2]
    weight = np.where(qu > 0.5, u, 1 - u) * np.where(qv > 0.5, v, 1 - v)   # (Q, S, 4)
    points = np.einsum("qsc,qcd->qsd", weight, pos[q]).reshape(-1, 3)
    return np.concatenate([pos[~leaf], points])


def test_card_outline_matches_the_tree_within_a_few_percent(tree):
    arm_ob, model = tree
    cards = bpy.data.objects["Tree_LOD2"].data
    co = np.empty(len(cards.vertices) * 3)
    cards.vertices.foreach_get("co", co)
    co = co.reshape(-1, 4, 3)                      # one quad per view
    pos = visible_points(model)
    height = pos[:, 2].max() - pos[:, 2].min()
    views = impostor.plan_views(model.mesh.positions, VIEWS)
    for view, quad in zip(views, co):
        s, t = pos @ view.right, quad @ view.right
        tol = 0.04 * height
        assert abs(t.min() - s.min()) < tol and abs(t.max() - s.max()) < tol
        assert abs(quad[:, 2].min() - pos[:, 2].min()) < tol
        assert abs(quad[:, 2].max() - pos[:, 2].max()) < tol
        assert np.allclose(quad @ view.normal, 0.0, atol=1e-5)   # through the trunk


def test_exports_with_engine_lod_names_and_mask_alpha(tree, tmp_path):
    arm_ob, model = tree
    glb = tmp_path / "tree.glb"
    export.write_gltf(glb, "glb", arm_ob)
    doc = glb_json(glb)
    assert {m["name"] for m in doc["meshes"]} == {"Tree_LOD0", "Tree_LOD1", "Tree_LOD2"}
    mat = next(m for m in doc["materials"] if m["name"] == "Impostor")
    assert mat["alphaMode"] == "MASK" and mat.get("doubleSided")
    report = validate_one(glb)
    assert (report["errors"], report["warnings"]) == (0, 0), report["messages"]
    fbx = tmp_path / "tree.fbx"
    export.write_fbx(fbx, "fbx", arm_ob)
    assert b"Tree_LOD2" in fbx.read_bytes()
