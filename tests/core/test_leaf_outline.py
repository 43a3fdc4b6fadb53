"""Cut-out leaf cards (core/geometry/leaf_outline.py, leaf_card_cutout): the polygon per leaf kind
encloses every pixel the leaf material keeps, is convex with at most 8 corners, agrees with
the textures it was computed from, and leaves less transparent card area; a cut-out card's
corners sit where the full quad shows those texels, skinned and weighted as the quad was."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from treegen_addon.core import FROND, TreeGrowthProperties, build_tree, textures
from treegen_addon.core.geometry import leaf_outline
from treegen_addon.core.geometry.leaf_outline import (ALPHA_CUTOFF, LEAF_OUTLINES,
                                                      MAX_VERTICES, QUAD, TEXTURE_SIZE,
                                                      outline_from_alpha, polygon_area)

KINDS = sorted(textures.LEAF_KINDS)
PIXEL = 1.0 / TEXTURE_SIZE


@functools.lru_cache(maxsize=None)
def _alpha(kind):
    return textures.leaf_texture(kind, TEXTURE_SIZE, 0)[..., 3]


def _kept_pixel_corners(alpha):
    """The four UV corners of every pixel square the material keeps (rows bottom first)."""
    rows, cols = np.nonzero(alpha >= ALPHA_CUTOFF)
    h, w = alpha.shape
    return np.concatenate([np.stack([(cols + dc) / w, (rows + dr) / h], axis=1)
                           for dc in (0, 1) for dr in (0, 1)])


def _inside_distance(poly, points, border_margin=None):
    """Per point, its smallest distance inside the polygon's edges (negative: outside one).
    Edges on the texture's border (the stalk reaches the bottom edge) count as
    ``border_margin`` further out: nothing lies beyond them."""
    poly = np.asarray(poly, np.float64)
    a, b = poly, np.roll(poly, -1, axis=0)
    edge = b - a
    length = np.linalg.norm(edge, axis=1)
    rel = points[:, None, :] - a[None]
    cross = edge[None, :, 0] * rel[..., 1] - edge[None, :, 1] * rel[..., 0]
    dist = cross / length[None]
    if border_margin is not None:
        on_border = np.any(((a == 0.0) & (b == 0.0)) | ((a == 1.0) & (b == 1.0)), axis=1)
        dist = dist + np.where(on_border, border_margin, 0.0)[None]
    return dist.min(axis=1)


def _transparent_share(kind, poly):
    opaque = float((_alpha(kind) >= ALPHA_CUTOFF).mean())   # of the whole (unit) card
    return 1.0 - opaque / polygon_area(poly)


def test_every_leaf_kind_has_an_outline():
    assert sorted(LEAF_OUTLINES) == KINDS


@pytest.mark.parametrize("kind", KINDS)
def test_outline_encloses_every_kept_pixel_with_a_margin(kind):
    """Every kept pixel square lies inside, at least one pixel clear of every edge (the
    margin is two; bilinear filtering reaches at most one pixel out) but those on the
    texture's border (where the twig is cut by the image itself)."""
    corners = _kept_pixel_corners(_alpha(kind))
    assert len(corners)
    assert _inside_distance(LEAF_OUTLINES[kind], corners).min() >= 0.0
    assert _inside_distance(LEAF_OUTLINES[kind], corners, border_margin=PIXEL).min() >= PIXEL


@pytest.mark.parametrize("kind", KINDS)
def test_outline_is_a_small_convex_polygon_in_the_texture(kind):
    poly = np.asarray(LEAF_OUTLINES[kind], np.float64)
    assert 3 <= len(poly) <= MAX_VERTICES
    assert poly.min() >= 0.0 and poly.max() <= 1.0
    a, b, c = poly, np.roll(poly, -1, axis=0), np.roll(poly, -2, axis=0)
    turn = (b[:, 0] - a[:, 0]) * (c[:, 1] - b[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - b[:, 0])
    assert np.all(turn > 0.0), "every corner turns left: convex, counter-clockwise"


@pytest.mark.parametrize("kind", KINDS)
def test_table_agrees_with_the_textures(kind):
    """The table is what tools/gen_leaf_outlines.py computes from today's textures."""
    computed = outline_from_alpha(_alpha(kind))
    assert len(computed) == len(LEAF_OUTLINES[kind])
    assert np.allclose(computed, LEAF_OUTLINES[kind], atol=1e-4)


@pytest.mark.parametrize("kind", KINDS)
def test_cut_out_card_leaves_less_transparent_area(kind):
    before = _transparent_share(kind, QUAD)
    after = _transparent_share(kind, LEAF_OUTLINES[kind])
    assert 0.0 < after < 0.8 * before, (before, after)


def test_outline_of_a_disc_hugs_it():
    """A disc of radius 0.3: an enclosing octagon-ish polygon, not much larger than it; a
    corner less when that costs under SLACK more area."""
    n = 256
    c = (np.arange(n) + 0.5) / n
    alpha = ((c[None, :] - 0.5) ** 2 + (c[:, None] - 0.45) ** 2 <= 0.3 ** 2).astype(np.float32)
    eight = outline_from_alpha(alpha, slack=0.0)
    assert len(eight) == MAX_VERTICES
    assert _inside_distance(eight, _kept_pixel_corners(alpha)).min() >= 1.0 / n
    assert polygon_area(eight) < 1.15 * np.pi * 0.3 ** 2
    fewer = outline_from_alpha(alpha)
    assert len(fewer) < MAX_VERTICES
    assert _inside_distance(fewer, _kept_pixel_corners(alpha)).min() >= 1.0 / n
    assert polygon_area(fewer) <= (1.0 + leaf_outline.SLACK) * polygon_area(eight)


def test_outline_of_nothing_is_the_quad_and_bad_input_is_named():
    assert outline_from_alpha(np.zeros((8, 8))) == QUAD
    with pytest.raises(ValueError, match="alpha"):
        outline_from_alpha(np.zeros((8, 8, 4)))
    with pytest.raises(ValueError, match="max_vertices"):
        outline_from_alpha(np.ones((8, 8)), max_vertices=3)


def test_user_leaf_image_keeps_the_quad():
    assert leaf_outline.card_outline("palm", True, "/some/leaves.png") == QUAD
    assert leaf_outline.card_outline("palm", False) == QUAD
    assert leaf_outline.card_outline("palm", True) == LEAF_OUTLINES["palm"]


def test_bad_cutout_value_names_the_field():
    with pytest.raises(ValueError, match="leaf_card_cutout"):
        TreeGrowthProperties.from_dict({"leaf_card_cutout": "yes please"})


# --- the mesh -------------------------------------------------------------------------------

CASE = dict(seed=3, max_iteration_count=14, two_split_chance=40.0, frond_create_chance=50.0,
            min_frond_create_iteration=4, leaf_cards=2)


@functools.lru_cache(maxsize=None)
def _pair(kind, **extra):
    """The same tree with full and with cut-out cards."""
    p = TreeGrowthProperties(leaf_kind=kind, **CASE, **extra)
    return build_tree(p), build_tree(p.replace(leaf_card_cutout=True))


def _cards(mesh, nodes, per_card):
    """Frond vertex indices as (cards, per_card) blocks, in mesh order."""
    leaf = np.flatnonzero(nodes.type[mesh.vertex_node] == FROND)
    assert len(leaf) % per_card == 0
    return leaf.reshape(-1, per_card)


def _vertex_uv(mesh):
    uv = np.full((mesh.vertex_count, 2), np.nan)
    uv[mesh.triangles.ravel()] = mesh.corner_uv
    return uv


@pytest.mark.parametrize("kind", ["broad", "palm", "strap"])
def test_cut_out_card_corners_sit_where_the_quad_shows_their_texels(kind):
    full, cut = _pair(kind)
    k = len(LEAF_OUTLINES[kind])
    quads = _cards(full.mesh, full.nodes, 4)      # one block per face: 4 per card
    polys = _cards(cut.mesh, cut.nodes, k)
    assert len(quads) == len(polys) > 0
    uv_full, uv_cut = _vertex_uv(full.mesh), _vertex_uv(cut.mesh)
    pos_full = full.mesh.positions.astype(np.float64)
    pos_cut = cut.mesh.positions.astype(np.float64)
    outline = {tuple(np.float32(c)) for c in np.asarray(LEAF_OUTLINES[kind])}
    for quad, poly in zip(quads, polys):
        assert {tuple(c) for c in uv_cut[poly]} == outline
        corner = {tuple(uv_full[i]): pos_full[i] for i in quad}
        o, du, dv = corner[0, 0], corner[1, 0] - corner[0, 0], corner[0, 1] - corner[0, 0]
        want = o + uv_cut[poly, :1] * du + uv_cut[poly, 1:] * dv
        np.testing.assert_allclose(pos_cut[poly], want, atol=2e-5)
        assert np.all(cut.mesh.vertex_node[poly] == full.mesh.vertex_node[quad[0]])
        assert np.all(cut.mesh.vertex_bone[poly] == full.mesh.vertex_bone[quad[0]])


@pytest.mark.parametrize("kind", ["broad", "needles"])
def test_cut_out_faces_face_as_the_quads_did(kind):
    """Each fan triangle's normal points as its quad's (fronts and backs kept apart), and
    the fan covers the outline exactly: its triangles' UV area is the polygon's."""
    full, cut = _pair(kind)
    k = len(LEAF_OUTLINES[kind])

    def face_normals(m):
        leaf = m.mesh.material_index == 1
        t = m.mesh.positions[m.mesh.triangles[leaf]].astype(np.float64)
        n = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
        return n / np.linalg.norm(n, axis=1, keepdims=True), leaf

    n_full, _ = face_normals(full)
    n_cut, leaf = face_normals(cut)
    faces = len(n_full) // 2
    assert len(n_cut) == faces * (k - 2)
    np.testing.assert_allclose(np.repeat(n_full[::2], k - 2, axis=0), n_cut, atol=1e-3)
    uv = cut.mesh.corner_uv.reshape(-1, 3, 2)[leaf].astype(np.float64)
    e1, e2 = uv[:, 1] - uv[:, 0], uv[:, 2] - uv[:, 0]
    # The 2-D cross product spelled out: numpy 2 took np.cross of 2-vectors away.
    area = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    np.testing.assert_allclose(area.reshape(faces, k - 2).sum(axis=1),
                               polygon_area(LEAF_OUTLINES[kind]), rtol=1e-5)


def test_cut_out_cards_keep_skin_wind_and_levels_of_detail():
    full, cut = _pair("oval", lod=2, shader_wind=True, smooth_joints=0.3)
    k = len(LEAF_OUTLINES["oval"])
    for m in (full, cut):
        assert m.mesh.skin_weights is not None and m.mesh.wind_color is not None
    # Bark untouched: the same vertices, bones, weights and wind data.
    bark_f = full.nodes.type[full.mesh.vertex_node] != FROND
    bark_c = cut.nodes.type[cut.mesh.vertex_node] != FROND
    np.testing.assert_array_equal(full.mesh.positions[bark_f], cut.mesh.positions[bark_c])
    np.testing.assert_array_equal(full.mesh.skin_weights[bark_f], cut.mesh.skin_weights[bark_c])
    np.testing.assert_array_equal(full.mesh.wind_color[bark_f, 1:3],
                                  cut.mesh.wind_color[bark_c, 1:3])
    # Leaves: every card vertex carries its quad's skin and wind (per frond they agree).
    for m in (full, cut):
        leaf = ~(m.nodes.type[m.mesh.vertex_node] != FROND)
        node = m.mesh.vertex_node[leaf]
        for data in (m.mesh.skin_bones, m.mesh.skin_weights, m.mesh.wind_color[:, 1:3]):
            first = {}
            for u, row in zip(node, data[leaf]):
                assert np.array_equal(first.setdefault(u, row), row)
        assert 0.0 <= m.mesh.wind_color[leaf, 0].min() and m.mesh.wind_color[leaf, 0].max() <= 1
    # Levels of detail: the same cut cards, fewer of them, each level about half the last.
    assert len(cut.lods) == 2
    for level in cut.lods:
        per_node = np.bincount(level.vertex_node, minlength=len(cut.nodes))
        fronds = per_node[cut.nodes.type == FROND]
        assert set(fronds[fronds > 0]) == {4 * k * CASE["leaf_cards"]}
    assert cut.lods[1].triangle_count <= 0.5 * cut.lods[0].triangle_count
