"""Collision capsules (core/geometry/colliders.py): each capsule's axis lies inside its branch and its
radius within the branch's, the capsules cover the trunk from the ground to its first split,
there are at most collision_max, and only branches thicker than collision_radius get one."""

from __future__ import annotations

import numpy as np
import pytest

from tests.helpers.trees import grow
from treegen_addon.core import FROND, TreeGrowthProperties, build_tree
from treegen_addon.core.geometry import colliders
from treegen_addon.core.geometry.colliders import node_bone, node_radius, tree_capsules
from treegen_addon.core.param_values import ParameterError

CASES = {"default": {}, "broad": dict(max_iteration_count=28, root_dimensions=(0.55, 0.55, 0.6),
                                      min_split_iteration=7, two_split_chance=45.0,
                                      three_split_chance=25.0, split_deviation_min_cone=45.0,
                                      split_deviation_max_cone=75.0)}


def _trees():
    return [(name, seed, grow(seed, **changes)) for name, changes in CASES.items()
            for seed in (1, 2, 3)]


def _distance_to_polyline(points: np.ndarray, line: np.ndarray) -> np.ndarray:
    """Per point, its distance to the polyline through ``line``'s rows."""
    best = np.full(len(points), np.inf)
    for a, b in zip(line[:-1], line[1:]):
        ab = b - a
        t = np.clip(((points - a) @ ab) / max(ab @ ab, 1e-18), 0.0, 1.0)
        best = np.minimum(best, np.linalg.norm(points - (a + t[:, None] * ab), axis=1))
    return best


def _inside_capsule(points: np.ndarray, c) -> np.ndarray:
    ab = c.end - c.start
    t = np.clip(((points - c.start) @ ab) / max(ab @ ab, 1e-18), 0.0, 1.0)
    return np.linalg.norm(points - (c.start + t[:, None] * ab), axis=1) <= c.radius + 1e-9


def _branch_line(model, c):
    """The branch's centre line over the capsule's run, and the radii of its nodes."""
    nodes = model.nodes
    run = np.flatnonzero((nodes.branch == c.branch) & (nodes.type != FROND))
    run = run[(run >= c.nodes[0]) & (run <= c.nodes[1])]
    return nodes.position[run], node_radius(model)[run]


@pytest.mark.parametrize("name, seed, model", _trees())
def test_each_axis_lies_inside_its_branch_and_each_radius_within_the_branchs(name, seed, model):
    capsules = tree_capsules(model, 0.05, 8)
    assert capsules
    for c in capsules:
        line, radii = _branch_line(model, c)
        assert len(line) >= 2
        assert c.radius <= radii.min() + 1e-12          # never fatter than the wood it covers
        samples = c.start + np.linspace(0.0, 1.0, 41)[:, None] * (c.end - c.start)
        off = _distance_to_polyline(samples, line)
        assert off.max() < c.radius, (name, seed, c.nodes, off.max(), c.radius)
        assert np.allclose(c.start, line[0]) and np.allclose(c.end, line[-1])


@pytest.mark.parametrize("name, seed, model", _trees())
def test_capsules_cover_the_trunk_from_the_ground_to_its_first_split(name, seed, model):
    nodes = model.nodes
    trunk = np.flatnonzero((nodes.branch == 0) & (nodes.type != FROND))
    splits = [i for i in trunk if any(nodes.branch[c] != 0 for c in nodes.children[i])]
    top = splits[0]
    line = nodes.position[trunk[trunk <= top]]
    assert line[0][2] == pytest.approx(0.0)             # the trunk starts on the ground
    samples = np.concatenate([a + np.linspace(0, 1, 20)[:, None] * (b - a)
                              for a, b in zip(line[:-1], line[1:])])
    covered = np.zeros(len(samples), bool)
    for c in tree_capsules(model, 0.05, 8):
        covered |= _inside_capsule(samples, c)
    assert covered.all(), (name, seed, np.flatnonzero(~covered))


def test_at_most_collision_max_the_thickest_kept_and_only_thick_branches():
    model = grow(3)
    every = tree_capsules(model, 0.05, 64)
    assert len(every) > 4
    for most in (1, 3, len(every)):
        kept = tree_capsules(model, 0.05, most)
        assert len(kept) == min(most, len(every))
        dropped = [c for c in every if all(c.nodes != k.nodes for k in kept)]
        if dropped:
            assert min(k.radius for k in kept) >= max(d.radius for d in dropped)
    assert tree_capsules(model, 0.05, 1)[0].nodes[0] == 0      # the trunk's base first
    radius = node_radius(model)
    thick = tree_capsules(model, 0.12, 64)
    assert 0 < len(thick) < len(every)
    assert all(radius[c.nodes[0]] >= 0.12 for c in thick)
    assert tree_capsules(model, 10.0, 64) == []                 # nothing that thick


def test_capsules_follow_the_bone_of_their_first_node():
    model = grow(2)
    bone_of = node_bone(model)
    bones = model.bones
    assert np.array_equal(bone_of[bones.node], np.arange(len(bones)))
    for c in tree_capsules(model, 0.05, 8):
        b = c.bone
        assert bones.branch[b] == c.branch and bones.node[b] <= c.nodes[0]
        later = (bones.branch == c.branch) & (bones.node > bones.node[b])
        assert not np.any(bones.node[later] <= c.nodes[0])


@pytest.mark.parametrize("bend, want", [(0.0, [[0, 3]]), (0.5, [[0, 2], [2, 3]])])
def test_a_short_run_merges_into_the_one_before_unless_that_bends_the_axis(bend, want):
    """Four nodes up Z tapering 1 -> 0.6: the taper ends the first run at the third node,
    leaving a 0.1 m run, shorter than its diameter; it joins the first run when the four
    are in line, and stays alone when its end is bent off the line."""
    pos = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 2.0], [bend, 0.0, 2.1]])
    radius = np.array([1.0, 0.9, 0.75, 0.6])
    assert colliders._runs(np.arange(4), pos, radius) == want


def test_same_parameters_same_capsules():
    a = tree_capsules(build_tree(TreeGrowthProperties(seed=5)), 0.05, 8)
    b = tree_capsules(build_tree(TreeGrowthProperties(seed=5)), 0.05, 8)
    assert [(c.nodes, c.radius, c.bone) for c in a] == [(c.nodes, c.radius, c.bone) for c in b]
    assert all(np.array_equal(x.start, y.start) and np.array_equal(x.end, y.end)
               for x, y in zip(a, b))


@pytest.mark.parametrize("field, value, words", [
    ("collision_radius", float("nan"), "must be finite"),
    ("collision_radius", -1.0, "outside the allowed range"),
    ("collision_max", 0, "outside the allowed range"),
    ("collision_max", 10**6, "outside the allowed range")])
def test_bad_collision_settings_name_the_field(field, value, words):
    with pytest.raises(ParameterError) as err:
        build_tree(TreeGrowthProperties(**{field: value}))
    assert field in str(err.value) and words in str(err.value)
