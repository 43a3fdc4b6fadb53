"""core.build.regrow_tree: a tree regrown after an edit of its wind or materials alone takes
its nodes, bones and meshes from the last build, and is still the tree a fresh build grows,
bit for bit; any other edit grows it anew."""

import dataclasses

import numpy as np
import pytest

from tests.core.test_determinism import assert_same_tree
from treegen_addon.core import TreeGrowthProperties, build_tree
from treegen_addon.core.build import CLIP_FIELDS, MATERIAL_FIELDS, regrow_tree

BASE = TreeGrowthProperties(seed=3, max_iteration_count=14, shader_wind=True,
                            animation_clips="breeze, calm, grow")


def _same_clips(a, b):
    assert [c.name for c in a.clips] == [c.name for c in b.clips]
    for x, y in zip(a.clips, b.clips):
        for f in dataclasses.fields(x):
            u, v = getattr(x, f.name), getattr(y, f.name)
            assert np.array_equal(u, v) if isinstance(u, np.ndarray) else u == v, f.name


@pytest.mark.parametrize("edit", [
    {"wind_strength": 0.7},
    {"wind_direction": (1.0, 0.5, 0.0), "wind_period": 3.0},
    {"grow_duration": 2.0},
    {"animation_clips": "storm"},
    {"leaf_tint": "autumn", "bark_kind": "birch"},
    {"leaf_color": (0.5, 0.2, 0.1), "leaf_tint": "custom", "wind_gustiness": 0.2},
])
def test_a_wind_or_material_edit_reuses_the_geometry(edit):
    previous = build_tree(BASE)
    edited = BASE.replace(**edit)
    model, changed = regrow_tree(previous, edited)
    assert changed == frozenset(edit)
    assert changed <= CLIP_FIELDS | MATERIAL_FIELDS
    assert model.nodes is previous.nodes and model.mesh is previous.mesh   # not regrown
    fresh = build_tree(edited)
    assert_same_tree(model, fresh)
    _same_clips(model, fresh)


@pytest.mark.parametrize("edit", [
    {"seed": 4}, {"leaf_kind": "needles"}, {"leaf_scale": 1.3}, {"shader_wind": False},
    {"wind_strength": 0.7, "branch_resolution": 5},   # one shape edit among wind edits
])
def test_any_other_edit_grows_the_tree_anew(edit):
    previous = build_tree(BASE)
    edited = BASE.replace(**edit)
    model, changed = regrow_tree(previous, edited)
    assert changed is None and model.nodes is not previous.nodes
    assert_same_tree(model, build_tree(edited))


def test_nothing_changed_is_the_same_tree():
    previous = build_tree(BASE)
    model, changed = regrow_tree(previous, BASE)
    assert changed == frozenset()
    assert_same_tree(model, previous)
    _same_clips(model, previous)


def test_without_a_last_build_or_with_obstacles_it_grows():
    model, changed = regrow_tree(None, BASE)
    assert changed is None
    assert_same_tree(model, build_tree(BASE))
    wall = np.array([[[1.0, -5, 0], [1.0, 5, 0], [1.0, 0, 9]]])
    near = BASE.replace(wind_strength=0.7)
    model, changed = regrow_tree(build_tree(BASE, wall), near, wall)
    assert changed is None   # obstacles may have moved: grown anew
    assert_same_tree(model, build_tree(near, wall))


def test_a_bad_edit_is_refused_before_anything():
    from treegen_addon.core import ParameterError
    with pytest.raises(ParameterError):
        regrow_tree(build_tree(BASE), BASE.replace(wind_period=-1.0))
