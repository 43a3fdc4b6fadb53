"""Twigs (core/geometry/twigs.py): each frond card becomes a thin twig carrying small leaf cards,
skinned to the frond's branch with no bone of its own. The geometry is checked against the
rules of the module's docstring, recomputed here from the mesh and the node arrays."""

from __future__ import annotations

import numpy as np
import pytest

from tests.helpers.trees import fresh, grow
from treegen_addon.core import FROND, ParameterError, TreeGrowthProperties
from treegen_addon.core.geometry.mesh import card_layout

TWIGGED = dict(twig_leaves=5, leaf_cards=2, max_iteration_count=16, two_split_chance=30.0,
               min_split_size=0.02, frond_create_chance=60.0, min_frond_create_iteration=6)
TWIG_VERTS, TWIG_TRIS = 7, 9      # a three-sided tube of two rings and a tip


def _blocks(model, p):
    """Per frond (in mesh order), its block of vertices split by card: (frond uid,
    [(tube (7, 3), leaves (n, k, 3)) per card])."""
    mesh, nodes = model.mesh, model.nodes
    layout = card_layout(p)
    k = layout.verts // 2
    per_card = TWIG_VERTS + p.twig_leaves * k
    out = []
    frond_vertex = nodes.type[mesh.vertex_node] == FROND
    starts = np.flatnonzero(frond_vertex & (np.diff(mesh.vertex_node, prepend=-1) != 0))
    for s in starts:
        uid = mesh.vertex_node[s]
        cards = []
        for c in range(p.leaf_cards):
            block = mesh.positions[s + c * per_card: s + (c + 1) * per_card].astype(np.float64)
            cards.append((block[:TWIG_VERTS], block[TWIG_VERTS:].reshape(p.twig_leaves, k, 3)))
        out.append((uid, cards))
    return out


@pytest.mark.parametrize("seed", (1, 2, 3))
def test_twigs_add_geometry_but_no_bones(seed):
    plain = grow(seed, **{**TWIGGED, "twig_leaves": 0})
    twigged = grow(seed, **TWIGGED)
    p = TreeGrowthProperties(seed=seed, **TWIGGED)
    np.testing.assert_array_equal(plain.bones.node, twigged.bones.node)
    np.testing.assert_array_equal(plain.nodes.position, twigged.nodes.position)
    fronds = int((twigged.nodes.type == FROND).sum())
    layout = card_layout(p)
    leaf_v, leaf_t = layout.verts // 2, layout.tri_count // 2
    bark_plain = int((plain.mesh.material_index == 0).sum())
    extra_v = fronds * p.leaf_cards * (TWIG_VERTS + p.twig_leaves * leaf_v)
    extra_t = fronds * p.leaf_cards * (TWIG_TRIS + p.twig_leaves * leaf_t)
    frond_v_plain = int((plain.nodes.type[plain.mesh.vertex_node] == FROND).sum())
    assert twigged.mesh.vertex_count == plain.mesh.vertex_count - frond_v_plain + extra_v
    assert len(twigged.mesh.triangles) == bark_plain + extra_t
    # The twigs' tubes are bark (smooth), the leaves the leaf material (flat).
    assert int((twigged.mesh.material_index == 0).sum()) == bark_plain + (
        fronds * p.leaf_cards * TWIG_TRIS)
    np.testing.assert_array_equal(twigged.mesh.smooth, twigged.mesh.material_index == 0)


def test_twig_vertices_move_with_their_frond():
    """Every twig vertex belongs to a frond node and is bound to that node's bone, as the
    frond's cards were: the bone budget holds whatever the leaf count."""
    m = grow(4, **TWIGGED)
    plain = grow(4, **{**TWIGGED, "twig_leaves": 0})
    node = m.mesh.vertex_node
    frond = m.nodes.type[node] == FROND
    bone_of = dict(zip(plain.mesh.vertex_node.tolist(), plain.mesh.vertex_bone.tolist()))
    assert all(bone_of[n] == b for n, b in zip(node[frond].tolist(),
                                                 m.mesh.vertex_bone[frond].tolist()))
    assert m.stats["bones"] == plain.stats["bones"]


def _card_height(m, p, uid):
    """The frond card's height fZ (the seed's frond size rule), which is the twig's length."""
    root = m.nodes.dimensions[0]
    r = (m.nodes.dimensions[uid, 0] / root[0] + m.nodes.dimensions[uid, 1] / root[1]) / 2.0
    return (p.frond_min_size[2] + (p.frond_max_size[2] - p.frond_min_size[2]) * r) * p.leaf_scale


@pytest.mark.parametrize("droop", (0.0, 0.25, -0.2))
def test_twig_starts_at_its_frond_as_long_as_its_card_and_sags_by_droop(droop):
    """(Unless the ground is nearer: then its tip stops just above it.)"""
    changes = {**TWIGGED, "twig_droop": droop}
    p = TreeGrowthProperties(seed=5, **changes)
    m = grow(5, **changes)
    checked = 0
    for uid, cards in _blocks(m, p):
        base = m.nodes.position[uid]
        host_radius = m.nodes.dimensions[m.nodes.parent[uid], :2].mean()
        for tube, _ in cards:
            np.testing.assert_allclose(tube[:3].mean(axis=0), base, atol=1e-5)
            radius = np.linalg.norm(tube[:3] - base, axis=1)
            assert np.all(radius <= min(p.twig_radius, host_radius) * (1 + 1e-5) + 1e-7)
            # The centre line is base + a L t - z droop L t^2: its midpoint sits
            # z droop L / 4 above the chord's, and tip - base + z droop L = a L.
            tip, mid = tube[-1], tube[3:6].mean(axis=0)
            lift = mid - (base + tip) / 2.0
            length = np.linalg.norm(tip - base + 4.0 * lift)
            card = _card_height(m, p, uid)
            assert length <= card * (1 + 1e-4)
            if length < card * (1 - 1e-4):       # shortened: its tip stops above the ground
                assert tip[2] == pytest.approx(0.05 * base[2], abs=1e-4)
            else:
                assert length == pytest.approx(card, rel=1e-4)
            np.testing.assert_allclose(lift, [0.0, 0.0, droop * length / 4.0], atol=2e-5)
            checked += 1
    assert checked > 20


def _card_axes(leaves):
    """Per leaf card (n, k, 3): its base (the outline's bottom centre, on the twig), its
    axis (unit, base to top), its height and its width."""
    layout = card_layout(TreeGrowthProperties(**TWIGGED))
    k = layout.verts // 2
    side, up = layout.side[:k], layout.up[:k]
    # Solve corner = base + right * half * side + axis * height * up by least squares.
    design = np.stack([np.ones(k), side, up], axis=1)
    coef = np.linalg.lstsq(design, leaves.reshape(-1, k, 3).transpose(1, 0, 2).reshape(k, -1),
                           rcond=None)[0].reshape(3, -1, 3)
    base, half_right, tall_axis = coef
    height = np.linalg.norm(tall_axis, axis=1)
    return base, tall_axis / height[:, None], height, 2.0 * np.linalg.norm(half_right, axis=1)


@pytest.mark.parametrize("angle", (20.0, 50.0, 80.0))
def test_leaves_sit_on_the_twig_lean_by_the_angle_and_keep_their_size(angle):
    changes = {**TWIGGED, "twig_leaf_angle": angle, "twig_droop": 0.0, "twig_leaf_start": 0.2}
    p = TreeGrowthProperties(seed=6, **changes)
    m = grow(6, **changes)
    leaning, heights = [], []
    for uid, cards in _blocks(m, p):
        for tube, leaves in cards:
            base, tip = tube[:3].mean(axis=0), tube[-1]
            twig = (tip - base) / np.linalg.norm(tip - base)
            at, axis, height, width = _card_axes(leaves)
            # Each leaf's base on the straight twig, from 0.2 of its length to the tip.
            t = (at - base) @ twig / np.linalg.norm(tip - base)
            np.testing.assert_allclose(t, 0.2 + 0.8 * np.arange(1, 6) / 5, atol=1e-4)
            off = at - (base + np.outer(t, tip - base))
            assert np.abs(off).max() < 1e-4
            cos = np.clip(axis @ twig, -1, 1)
            leaning.append(np.degrees(np.arccos(cos)))
            np.testing.assert_allclose(width, height, rtol=1e-4)     # square cards
            heights.append(height)
    leaning = np.array(leaning)
    np.testing.assert_allclose(leaning[:, :-1], angle, atol=0.05)   # fronds' twigs
    np.testing.assert_allclose(leaning[:, -1], 0.0, atol=0.05)      # the tip leaf
    heights = np.concatenate(heights) / p.twig_leaf_size
    assert heights.min() >= 0.8 - 1e-5 and heights.max() <= 1.2 + 1e-5
    assert heights.max() - heights.min() > 0.2        # the per-twig spread is used


def test_leaf_faces_turn_toward_the_sky():
    """A leaf card's face is as skyward as its axis allows, tilted toward its side:
    on a level twig no card stands edge-on to the sky."""
    changes = {**TWIGGED, "leaf_orientation": "upward", "twig_droop": 0.0}
    p = TreeGrowthProperties(seed=3, **changes)
    m = grow(3, **changes)
    ups = []
    for _, cards in _blocks(m, p):
        for _, leaves in cards:
            a, b, c = leaves[:, 0], leaves[:, 1], leaves[:, 2]
            normal = np.cross(b - a, c - a)
            normal /= np.linalg.norm(normal, axis=1, keepdims=True)
            ups.append(np.abs(normal[:, 2]))
    ups = np.concatenate(ups)
    assert np.median(ups) > 0.6 and ups.min() > 0.2


@pytest.mark.parametrize("orientation,droop", [("hanging", 0.3), ("grown", 2.0),
                                               ("upward", 1.0)])
def test_twigs_stop_above_the_ground(orientation, droop):
    """A twig that would reach below the ground is shortened until its tip stays above
    it, not flattened on it; leaf corners that still reach lower rest on it."""
    changes = {**TWIGGED, "leaf_orientation": orientation, "twig_droop": droop}
    p = TreeGrowthProperties(seed=2, **changes)
    m = grow(2, **changes)
    assert m.mesh.positions[:, 2].min() >= 0.0
    tips = [tube[-1] for _, cards in _blocks(m, p) for tube, _ in cards]
    assert min(t[2] for t in tips) > 0.0


def test_twigs_are_deterministic_and_vary_with_the_seed():
    a = fresh(9, **TWIGGED)
    b = fresh(9, **TWIGGED)
    np.testing.assert_array_equal(a.mesh.positions, b.mesh.positions)
    np.testing.assert_array_equal(a.mesh.corner_uv, b.mesh.corner_uv)
    assert not np.array_equal(fresh(10, **TWIGGED).mesh.positions, a.mesh.positions)


def test_leaf_uvs_are_the_card_outline():
    p = TreeGrowthProperties(seed=1, **{**TWIGGED, "leaf_card_cutout": True})
    m = grow(1, **{**TWIGGED, "leaf_card_cutout": True})
    layout = card_layout(p)
    leaf_uv = m.mesh.corner_uv.reshape(-1, 3, 2)[m.mesh.material_index == 1]
    expected = layout.uv[layout.tris[: layout.tri_count // 2]]
    tiled = np.tile(expected, (len(leaf_uv) // len(expected), 1, 1))
    np.testing.assert_array_equal(leaf_uv, tiled)


@pytest.mark.parametrize("field,value", [("twig_leaves", -1), ("twig_leaf_size", 0.0),
                                         ("twig_droop", float("nan")),
                                         ("twig_leaf_angle", 120.0)])
def test_bad_twig_values_are_refused_by_name(field, value):
    with pytest.raises(ParameterError, match=field):
        TreeGrowthProperties(**{field: value}).validate()


def test_distant_levels_of_detail_use_cluster_cards():
    """LOD 1.. turn twigs back into the cards they replaced: each kept frond has its
    leaf_cards whole cards and no twig tube, and each level halves the one before."""
    p = TreeGrowthProperties(seed=3, lod=2, **TWIGGED)
    m = fresh(3, lod=2, **TWIGGED)
    layout = card_layout(p)
    previous = m.mesh.triangle_count
    for level in m.lods:
        frond = m.nodes.type[level.vertex_node] == FROND
        _, per_frond = np.unique(level.vertex_node[frond], return_counts=True)
        assert len(per_frond) and np.all(per_frond == p.leaf_cards * layout.verts)
        face_node = level.vertex_node[level.triangles[:, 0]]
        assert not np.any((m.nodes.type[face_node] == FROND) & (level.material_index == 0))
        assert level.triangle_count <= 0.5 * previous
        previous = level.triangle_count
