"""Animation clips without Blender (issue 22): the wind clips Calm / Breeze / Storm, their
gusts, the animation_clips list, and the Grow clip's scale keys."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.helpers import trees as tg
from treegen_addon.core import TreeGrowthProperties, build_tree
from treegen_addon.core.clip_list import export_names, parse_clip_list
from treegen_addon.core.motion.grow_clip import EPSILON, FRONT_SHARE
from treegen_addon.core.model import GrowKeys, WindKeys
from treegen_addon.core.params import ParameterError
from treegen_addon.core.motion.wind import GUST_SWAYS, gust_envelope

SMALL = dict(seed=3, max_iteration_count=12)
ALL = "calm,breeze,storm,grow"


def angles_deg(clip, m):
    """(B, K) signed sway angles about each bone's local sway axis."""
    local = np.einsum("bji,j->bi", m.bones.matrix[:, :3, :3], clip.axis)
    local /= np.linalg.norm(local, axis=1, keepdims=True)
    along = np.einsum("bkj,bj->bk", clip.quaternions[..., 1:], local)
    return np.degrees(2.0 * np.arctan2(along, clip.quaternions[..., 0]))


@pytest.fixture(scope="module")
def every_clip():
    return build_tree(TreeGrowthProperties(animation_clips=ALL, **SMALL))


def test_the_default_tree_has_only_todays_loop():
    m = tg.grow(**SMALL)
    assert [c.name for c in m.clips] == ["breeze"] and m.wind is m.clips[0]


def test_breeze_among_other_clips_is_todays_loop_bit_for_bit(every_clip):
    today = tg.grow(**SMALL).wind
    breeze = every_clip.clips[1]
    assert breeze.name == "breeze"
    for field in ("times", "quaternions", "axis"):
        assert np.array_equal(getattr(breeze, field), getattr(today, field)), field
    assert every_clip.wind is every_clip.clips[0]           # the first wind clip: Calm


def test_clips_come_in_the_order_asked(every_clip):
    assert [c.name for c in every_clip.clips] == ["calm", "breeze", "storm", "grow"]
    assert [type(c) for c in every_clip.clips] == [WindKeys] * 3 + [GrowKeys]
    m = build_tree(TreeGrowthProperties(animation_clips="grow, storm", **SMALL))
    assert [c.name for c in m.clips] == ["grow", "storm"]


def test_calm_follows_the_seed_formula_with_its_own_strength_and_period(every_clip):
    m = every_clip
    p, calm, breeze = m.params, m.clips[0], m.clips[1]
    assert calm.period == p.calm_period and calm.times[-1] == p.calm_period
    assert len(calm.times) == p.wind_keys
    # the same cycle as Breeze, scaled by the strengths
    np.testing.assert_allclose(angles_deg(calm, m) * p.wind_strength,
                               angles_deg(breeze, m) * p.calm_strength, atol=1e-9)
    assert np.abs(angles_deg(calm, m)).max() < np.abs(angles_deg(breeze, m)).max() / 2


def test_storm_surges_and_settles_within_a_loop_that_closes_exactly(every_clip):
    m = every_clip
    p, storm = m.params, m.clips[2]
    keys = (p.wind_keys - 1) * GUST_SWAYS + 1
    assert storm.quaternions.shape == (len(m.bones), keys, 4)
    assert storm.period == pytest.approx(GUST_SWAYS * p.storm_period)
    np.testing.assert_allclose(np.diff(storm.times), storm.period / (keys - 1), rtol=1e-12)
    assert np.array_equal(storm.quaternions[:, 0], storm.quaternions[:, -1])
    deepest = angles_deg(storm, m)[np.argmax(m.bones.iteration)]
    per_sway = np.abs(deepest[:-1]).reshape(GUST_SWAYS, -1).max(axis=1)
    assert per_sway[1] > 1.3 * per_sway[0] and per_sway[1] > 1.3 * per_sway[2]
    # under the envelope every sway is the same sway
    t = np.arange(keys) / (keys - 1)
    envelope = np.array([gust_envelope(tk, p.storm_gustiness) for tk in t])
    even = (angles_deg(storm, m) / envelope)[:, :-1].reshape(len(m.bones), GUST_SWAYS, -1)
    np.testing.assert_allclose(even, np.repeat(even[:, :1], GUST_SWAYS, axis=1), atol=1e-6)
    # stronger than Breeze at a gust's peak
    assert per_sway.max() > np.abs(angles_deg(m.clips[1], m)).max() * 1.5


def test_gust_envelope_loops_and_spans_the_gustiness():
    for g in (0.0, 0.3, 1.0):
        assert gust_envelope(0.0, g) == pytest.approx(1.0 - g)
        assert gust_envelope(1.0, g) == pytest.approx(1.0 - g)
        assert gust_envelope(0.5, g) == pytest.approx(1.0)
        ts = np.linspace(0, 0.5, 50)
        assert np.all(np.diff([gust_envelope(t, g) for t in ts]) >= 0)


def test_a_gusty_breeze_is_no_longer_todays_loop():
    m = build_tree(TreeGrowthProperties(wind_gustiness=0.5, **SMALL))
    assert len(m.wind.times) == (m.params.wind_keys - 1) * GUST_SWAYS + 1


def test_wind_clips_need_wind_enabled_and_grow_does_not():
    m = build_tree(TreeGrowthProperties(wind_enabled=False, animation_clips=ALL, **SMALL))
    assert [c.name for c in m.clips] == ["grow"] and m.wind is None


@pytest.mark.parametrize("text, message", [
    ("", "names no clip"), ("breeze,,storm", "'' is not a clip"),
    ("hurricane", "'hurricane' is not a clip"), ("storm, Storm", "storm named more than once")])
def test_a_bad_clip_list_names_the_field_and_the_entry(text, message):
    with pytest.raises(ParameterError, match="animation_clips") as error:
        TreeGrowthProperties(animation_clips=text).validate()
    assert message in str(error.value)


@pytest.mark.parametrize("field, value", [
    ("storm_gustiness", -0.1), ("calm_period", 0.0), ("storm_strength", math.nan),
    ("grow_duration", -1.0), ("grow_keys", 1)])
def test_bad_clip_settings_are_refused_by_name(field, value):
    with pytest.raises(ParameterError, match=field):
        TreeGrowthProperties(**{field: value}).validate()


def test_names_parse_and_export_names():
    assert parse_clip_list(" Storm ,grow") == ("storm", "grow")
    assert export_names(["breeze"]) == ["Wind"]
    assert export_names(["breeze", "storm"]) == ["Breeze", "Storm"]
    assert export_names(["grow"]) == ["Grow"]


# --- Grow ----------------------------------------------------------------------------------

def test_grow_keys_world_targets_and_inherited_scale(every_clip):
    m = every_clip
    grow = m.clips[3]
    p, bones = m.params, m.bones
    assert grow.times[0] == 0.0 and grow.times[-1] == p.grow_duration
    assert grow.scales.shape == (len(bones), p.grow_keys)
    assert np.all(grow.scales[:, -1] == 1.0) and np.all(grow.world[:, -1] == 1.0)
    roots = bones.parent < 0
    assert np.all(grow.world[roots, 0] == EPSILON) and np.all(grow.world[:, 0] <= EPSILON)
    assert np.all(np.diff(grow.world, axis=1) >= 0)           # nothing shrinks
    # nor between keys: each local key only grows, so their linear blends' product does
    assert np.all(np.diff(grow.scales, axis=1) >= -1e-15)
    # the product of the local keys down each bone's chain is its world target
    world = grow.scales.copy()
    for b in range(len(bones)):                               # parents precede children
        if bones.parent[b] >= 0:
            world[b] *= world[bones.parent[b]]
    np.testing.assert_allclose(world, grow.world, rtol=1e-12)
    # a bone waits at EPSILON of its parent until the growth front reaches the iteration
    # it was born at
    last = m.nodes.iteration.max()
    reached = np.minimum(np.arange(p.grow_keys) / (p.grow_keys - 1) / FRONT_SHARE, 1) * last
    waiting = reached[None, :] <= bones.iteration[:, None]
    assert waiting[:, 0].all() and not waiting[:, -1].any()
    np.testing.assert_allclose(grow.scales[waiting], EPSILON, rtol=1e-12)
    assert np.all(grow.scales[~waiting] > EPSILON * (1 + 1e-9))


def posed(m, world_at_key):
    """Vertex positions with bone b scaled by world (B,) about its posed head (the rigid
    skin: each vertex on its one bone; a child's head rides on its parent's scale)."""
    b = m.bones
    head = np.empty_like(b.head)
    for i in range(len(b)):
        j = b.parent[i]
        head[i] = b.head[i] if j < 0 else head[j] + world_at_key[j] * (b.head[i] - b.head[j])
    vb = m.mesh.vertex_bone
    return head[vb] + world_at_key[vb, None] * (m.mesh.positions - b.head[vb])


def test_grow_starts_at_the_root_ends_at_rest_and_only_gets_taller(every_clip):
    m = every_clip
    grow = m.clips[3]
    first = posed(m, grow.world[:, 0])
    roots = m.bones.head[m.bones.parent < 0]
    assert np.linalg.norm(first - roots[0], axis=1).max() < 3e-3          # 3 mm
    np.testing.assert_allclose(posed(m, grow.world[:, -1]), m.mesh.positions, atol=1e-12)
    heights = [np.ptp(posed(m, grow.world[:, k])[:, 2]) for k in range(len(grow.times))]
    assert np.all(np.diff(heights) > 0)


# --- the same keys under every Blender line ----------------------------------------------------

CLIP_DIGEST = r"""
import hashlib, bpy
from tests.helpers.lines import print_digest
from treegen_addon.core import TreeGrowthProperties, build_tree
h = hashlib.sha256()
m = build_tree(TreeGrowthProperties(seed=5, max_iteration_count=16, two_split_chance=30,
                                    animation_clips="calm,breeze,storm,grow",
                                    wind_gustiness=0.3))
for clip in m.clips:
    for a in ((clip.times, clip.scales, clip.world) if clip.name == "grow"
              else (clip.times, clip.quaternions)):
        h.update(a.tobytes())
print_digest(h)
"""


def test_every_clips_keys_are_identical_under_every_blender_line():
    from tests.helpers.lines import digests_under_every_line
    digests = digests_under_every_line(CLIP_DIGEST)
    assert len(set(digests.values())) == 1, f"clip keys differ between lines: {digests}"
