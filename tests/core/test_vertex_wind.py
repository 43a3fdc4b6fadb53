"""Shader-wind vertex data (core/motion/vertex_wind.py): every channel in [0, 1], and each rule
recomputed from the node arrays - flutter 0 on bark rising with the distance from a card's
stalk to 1 at its far corners, branch bend 0 at a branch's base rising to 1 at its tip, the
phase one value per branch, main bend 0 at the ground growing with height."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from tests.helpers.trees import grow as _grow
from treegen_addon.core import BEGIN, END, FROND, TreeGrowthProperties, build_tree
from treegen_addon.core.motion import vertex_wind

DOCS = Path(__file__).resolve().parents[2] / "docs" / "export.md"
CASES = {"default": {}, "bushy": dict(max_iteration_count=14, min_split_iteration=1,
                                       two_split_chance=40.0, frond_create_chance=60.0,
                                       min_frond_create_iteration=3, min_split_size=0.02),
         "cards": dict(leaf_cards=3, leaf_orientation="hanging", lod=2)}


def grow(seed, **changes):
    """A tree with the shader-wind data on (it is off by default)."""
    return _grow(seed, **{"shader_wind": True, **changes})


@pytest.fixture(scope="module", params=sorted(CASES))
def tree(request):
    return grow(3, **CASES[request.param])


def test_channels_have_their_shapes_and_ranges(tree):
    for mesh in [tree.mesh] + tree.lods:
        c, uv = mesh.wind_color, mesh.wind_uv
        assert c.shape == (mesh.vertex_count, 4) and c.dtype == np.float32
        assert uv.shape == (mesh.vertex_count, 2) and uv.dtype == np.float32
        assert np.all(np.isfinite(c)) and np.all(np.isfinite(uv))
        assert c.min() >= 0.0 and c.max() <= 1.0 and uv.min() >= 0.0 and uv.max() <= 1.0


def test_flutter_is_zero_on_bark_and_rises_from_the_stalk_to_one(tree):
    n, me = tree.nodes, tree.mesh
    flutter = me.wind_color[:, 0].astype(np.float64)
    leaf = n.type[me.vertex_node] == FROND
    assert np.all(flutter[~leaf] == 0.0)
    fronds = np.flatnonzero(n.type == FROND)
    assert fronds.size, "a case without leaves checks no flutter"
    for u in fronds[:50]:
        v = np.flatnonzero(me.vertex_node == u)
        d = np.linalg.norm(me.positions[v] - n.position[u], axis=1)
        assert np.allclose(flutter[v], d / d.max(), atol=1e-5)
        assert flutter[v].max() == pytest.approx(1.0)
        order = np.argsort(d, kind="stable")          # monotone in the stalk distance
        assert np.all(np.diff(flutter[v][order]) >= -1e-6)


def test_branch_bend_rises_from_base_to_tip_and_trunk_is_still(tree):
    """0 at a branch's BEGIN, rising along it, 1 at its END; t ** (base radius / trunk
    radius) with t the arc length so far over the branch's, recomputed here."""
    n, me = tree.nodes, tree.mesh
    bend = me.wind_color[:, 2].astype(np.float64)
    node = me.vertex_node
    assert np.all(bend[n.order[node] == 0] == 0.0)
    begins = np.flatnonzero((n.type == BEGIN) & (n.order > 0))
    assert len(begins)
    root = n.dimensions[0, :2].mean()
    for b in begins[:40]:
        chain = np.flatnonzero((n.branch == n.branch[b]) & (n.type != FROND))
        values = np.array([bend[node == u][0] for u in chain])  # UID order: along the branch
        steps = np.linalg.norm(np.diff(n.position[chain], axis=0), axis=1)
        arc = np.concatenate([[0.0], np.cumsum(steps)])
        s = n.dimensions[b, :2].mean() / root
        if arc[-1] > 0:
            assert np.allclose(values, (arc / arc[-1]) ** s, atol=1e-5)
        assert values[0] == 0.0
        assert np.all(np.diff(values) >= -1e-6)
        if n.type[chain[-1]] == END and arc[-1] > 0:
            assert values[-1] == pytest.approx(1.0)


def test_leaves_take_the_bend_and_phase_of_their_branch_point(tree):
    n, me = tree.nodes, tree.mesh
    node = me.vertex_node
    leaf = np.flatnonzero(n.type[node] == FROND)
    assert leaf.size, "a case without leaves checks nothing"
    host = n.parent[node[leaf]]
    bark_of = {}
    bark = np.flatnonzero(n.type[node] != FROND)
    bark_of = dict(zip(node[bark].tolist(), bark.tolist()))
    rows = np.array([bark_of[h] for h in host.tolist()])
    assert np.array_equal(me.wind_color[leaf, 2], me.wind_color[rows, 2])
    assert np.array_equal(me.wind_color[leaf, 1], me.wind_color[rows, 1])


def test_phase_is_one_stable_value_per_branch_and_neighbours_differ(tree):
    n, me = tree.nodes, tree.mesh
    phase = me.wind_color[:, 1]
    branch = n.branch[me.vertex_node]
    for b in np.unique(branch)[:50]:
        assert np.unique(phase[branch == b]).size == 1
    per_branch = vertex_wind.branch_phase(np.arange(int(branch.max()) + 1))
    if len(per_branch) > 2:
        assert np.abs(np.diff(per_branch)).min() > 0.05   # consecutive branches out of step
    again = build_tree(TreeGrowthProperties(**{**tree.params.to_dict()}))
    assert np.array_equal(again.mesh.wind_color, me.wind_color)


def test_main_bend_is_zero_at_the_ground_and_grows_with_height(tree):
    me = tree.mesh
    z = me.positions[:, 2].astype(np.float64)
    bend = me.wind_uv[:, 0].astype(np.float64)
    assert bend[np.argmin(np.abs(z))] == pytest.approx(0.0, abs=1e-6)
    order = np.argsort(z, kind="stable")
    assert np.all(np.diff(bend[order]) >= -1e-6)
    assert bend.max() == pytest.approx(1.0)


def test_movement_is_the_seeds_movement_factor(tree):
    n, me, p = tree.nodes, tree.mesh, tree.params
    want = np.clip(n.iteration[me.vertex_node] / p.max_iteration_count, 0, 1)
    assert np.allclose(me.wind_uv[:, 1], want, atol=1e-6)


def test_occlusion_is_darker_toward_the_crown_centre(tree):
    me = tree.mesh
    ao = me.wind_color[:, 3].astype(np.float64)
    frame = vertex_wind.frame_of(me, tree.nodes)
    d = np.linalg.norm((me.positions - frame.crown_centre) / frame.crown_half, axis=1)
    order = np.argsort(d, kind="stable")
    assert np.all(np.diff(ao[order]) >= -1e-6)
    assert ao.min() >= vertex_wind.AO_MIN - 1e-6 and ao.max() == pytest.approx(1.0)


def test_lods_carry_the_same_values_where_they_share_a_vertex():
    m = grow(5, lod=2)
    for lod in m.lods:
        for u in np.flatnonzero(m.nodes.type == END)[:20]:
            a = m.mesh.wind_color[m.mesh.vertex_node == u]
            b = lod.wind_color[lod.vertex_node == u]
            assert np.allclose(a[0], b[0])


def test_option_off_leaves_no_data_and_the_mesh_unchanged():
    on, off = grow(2), grow(2, shader_wind=False)
    assert off.mesh.wind_color is None and off.mesh.wind_uv is None
    assert np.array_equal(on.mesh.positions, off.mesh.positions)
    assert np.array_equal(on.mesh.corner_uv, off.mesh.corner_uv)


def test_docs_describe_every_channel():
    text = DOCS.read_text()
    for channel, name, _ in vertex_wind.COLOR_CHANNELS + vertex_wind.UV_CHANNELS:
        assert f"| {channel} | {name} |" in text, (channel, name)
    for name, attribute, (u, v) in vertex_wind.UV_MAPS:
        row = re.search(rf"^\| `{name}` \| `{attribute}` \|.*$", text, re.M)
        assert row, name
        meanings = dict((c, n) for c, n, _ in vertex_wind.COLOR_CHANNELS + vertex_wind.UV_CHANNELS)
        assert row.group(0).endswith(f"| {u} {meanings[u]} | {v} {meanings[v]} |"), row.group(0)
    for word in ("three.js", "Godot", "Unity", "Unreal", "CUSTOM0"):
        assert word in text


def test_uv_maps_carry_every_channel_once_in_order():
    """The three UV maps hold the six channels, each once: (U, V), (R, G), (B, A)."""
    me = grow(2).mesh
    maps = vertex_wind.uv_map_arrays(me.wind_color, me.wind_uv)
    assert [m.shape for m in maps] == [(me.vertex_count, 2)] * 3
    np.testing.assert_array_equal(np.concatenate(maps, axis=1),
                                  np.concatenate([me.wind_uv, me.wind_color], axis=1))
    carried = [c for _, _, pair in vertex_wind.UV_MAPS for c in pair]
    assert carried == ["U", "V", "R", "G", "B", "A"]


def test_built_in_species_carry_shader_wind_and_the_chapters_tree_does_not(tmp_path):
    """On for the presets now that the data tints nothing; the chapter's own tree (the
    defaults, lab_tree) stays as it was."""
    from treegen_addon.formats import presets
    builtins = [p.id for p in presets.list_presets(tmp_path) if p.builtin]
    assert "lab_tree" in builtins and len(builtins) > 5
    for preset_id in builtins:
        assert presets.load_preset(preset_id).shader_wind == (preset_id != "lab_tree"), preset_id
    assert TreeGrowthProperties().shader_wind is False
