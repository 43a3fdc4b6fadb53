"""The growth and mesh rules beyond the chapter (core/growth/shape.py, core/geometry/foliage.py), each
recomputed from the node and mesh arrays as docs/algorithm.md "Beyond the chapter" states it.
That every one of them is a no-op at its default is test_chapter_fingerprint.py's job."""

from __future__ import annotations

import math

import numpy as np
import pytest

from treegen_addon.core import BEGIN, END, FROND, SEGMENT, TreeGrowthProperties, build_tree
from treegen_addon.core.geometry.mesh import FROND_VERTS

SEEDS = (1, 2, 3, 4, 5)
BUSHY = dict(max_iteration_count=18, two_split_chance=45.0, three_split_chance=10.0,
             min_split_size=0.0, frond_create_chance=40.0)


def tree(seed=1, **changes):
    return build_tree(TreeGrowthProperties(seed=seed, **{**BUSHY, **changes}))


def unit(v):
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def angle(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return np.degrees(np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), (a * b).sum(-1)))


def continuations(nodes):
    """(parent, child) uid pairs where the child continues the parent's branch."""
    kind = nodes.type
    child = np.flatnonzero((kind == SEGMENT) | (kind == END))
    return nodes.parent[child], child


def ends_at_split(nodes, uid) -> bool:
    """Whether node ``uid``'s continuation is an END while it also starts branches."""
    kids = nodes.children[uid]
    return (any(nodes.type[k] == END for k in kids)
            and any(nodes.type[k] == BEGIN for k in kids))


# --- branch order ----------------------------------------------------------------------------

@pytest.mark.parametrize("seed", SEEDS)
def test_branch_order(seed):
    n = tree(seed, split_end_chance=30.0).nodes
    assert (n.order[n.parent < 0] == 0).all()
    parent, child = continuations(n)
    assert (n.order[child] == n.order[parent]).all()
    fronds = np.flatnonzero(n.type == FROND)
    assert (n.order[fronds] == n.order[n.parent[fronds]]).all()
    forks = 0
    for b in np.flatnonzero((n.type == BEGIN) & (n.parent >= 0)):
        up = n.parent[b]
        # A branch is one order above its parent, unless the parent ends at this split:
        # then it carries the parent on (a fork).
        if ends_at_split(n, up):
            forks += 1
            assert n.order[b] == n.order[up]
        else:
            assert n.order[b] == n.order[up] + 1
    assert n.order.max() >= 1


# --- gravity ---------------------------------------------------------------------------------

@pytest.mark.parametrize("gravity", [25.0, -25.0])
def test_gravity_bends_continuations_by_the_stated_angle(gravity):
    """Without random bends, a continuation is its parent's direction turned toward the
    ground (the sky) by gravity x parent segment length x (1 - radius / root radius)."""
    for seed in SEEDS:
        m = tree(seed, gravity=gravity, segment_deviation_chance=0.0)
        n = m.nodes
        parent, child = continuations(n)
        target = np.array([0.0, 0.0, -1.0 if gravity > 0 else 1.0])
        thin = np.clip(1.0 - n.dimensions[child, 0] / m.params.root_dimensions[0], 0, None)
        want = np.abs(gravity) * n.dimensions[parent, 2] * thin
        to_target = angle(n.direction[parent], np.broadcast_to(target, (len(parent), 3)))
        want = np.minimum(want, to_target)
        want[n.order[child] == 0] = 0.0
        got = angle(n.direction[parent], n.direction[child])
        assert np.allclose(got, want, atol=1e-6)
        # ... and the turn is toward the target: the angle to it shrinks by as much.
        after = angle(n.direction[child], np.broadcast_to(target, (len(child), 3)))
        assert np.allclose(to_target - after, want, atol=1e-6)
        assert (want > 0.5).sum() > 20


def test_gravity_leaves_the_trunk_and_the_draws_alone():
    a, b = tree(3), tree(3, gravity=60.0)
    assert len(a.nodes) == len(b.nodes)   # the same random draws, so the same topology
    trunk = a.nodes.order == 0
    assert np.array_equal(a.nodes.position[trunk], b.nodes.position[trunk])
    branch_tip_z = lambda m: m.nodes.position[(m.nodes.type == END) & (m.nodes.order > 0), 2]
    assert branch_tip_z(b).mean() < branch_tip_z(a).mean() - 0.2


# --- branch length budgets and crown envelopes -------------------------------------------------

def _branch_spans(n):
    """Per branch: BEGIN uid, start iteration, last iteration reached, order, parent branch
    uid's end iteration... computed from the arrays."""
    spans = {}
    for bi, b in enumerate(np.flatnonzero(n.type == BEGIN)):
        members = (n.branch == bi) & (n.type != FROND)
        spans[int(b)] = int(n.iteration[members].max())
    return spans


@pytest.mark.parametrize("ratio", [0.2, 0.5])
def test_length_ratio_caps_first_order_branches(ratio):
    checked = 0
    for seed in SEEDS:
        m = tree(seed, length_ratio_1=ratio)
        n, p = m.nodes, m.params
        spans = _branch_spans(n)
        for b, last in spans.items():
            if n.order[b] != 1 or ends_at_split(n, n.parent[b]):
                continue
            start = n.iteration[b]
            remaining = p.max_iteration_count - start   # the trunk's budget is the chapter's
            budget = max(1, math.floor(ratio * remaining + 0.5))
            assert last <= start + budget, (seed, b)
            checked += 1
    assert checked > 10


def test_shorter_budgets_give_shorter_branches():
    def mean_order1_span(**kw):
        spans = []
        for seed in SEEDS:
            n = tree(seed, **kw).nodes
            for b, last in _branch_spans(n).items():
                if n.order[b] == 1:
                    spans.append(last - n.iteration[b])
        return np.mean(spans)
    assert mean_order1_span(length_ratio_1=0.3) < 0.7 * mean_order1_span()


def test_budgeted_branches_taper_to_their_tip():
    """A shortened branch reaches its END on the taper, not by being cut off thick."""
    for seed in SEEDS:
        n = tree(seed, length_ratio_1=0.4, length_ratio_2=0.5).nodes
        ends = np.flatnonzero(n.type == END)
        before = n.parent[ends]
        root_step = n.dimensions[0, 0] / BUSHY["max_iteration_count"]
        # The node before a tip is at most a couple of the branch's own steps thick.
        assert np.median(n.dimensions[before, 0]) < 3 * root_step


ENVELOPE = dict(dominant_trunk=True, max_iteration_count=26, two_split_chance=60.0,
                split_chance_by_order=0.0)


@pytest.mark.parametrize("shape", ["conical", "spherical", "flame", "inverse_conical"])
def test_crown_envelope_budget_rule(shape):
    """An order-1 branch's budget is floor(ratio x E(h) x remaining + 0.5) iterations, E the
    Weber-Penn ratio of its start height h on the crown between the straight trunk's first
    split height and its top."""
    from treegen_addon.core.growth.shape import SHAPE_RATIOS
    checked = 0
    for seed in SEEDS:
        m = tree(seed, crown_shape=shape, length_ratio_1=0.9, **ENVELOPE)
        n, p = m.nodes, m.params
        lengths = [max(0.0, p.root_dimensions[2] - i * p.root_dimensions[2]
                       / p.max_iteration_count * p.length_falloff_scale)
                   for i in range(p.max_iteration_count + 1)]
        top, base = sum(lengths), sum(lengths[:p.min_split_iteration + 1])
        for b, last in _branch_spans(n).items():
            if n.order[b] != 1:
                continue
            ratio = min(1.0, max(0.0, (top - n.position[b, 2]) / (top - base)))
            remaining = p.max_iteration_count - n.iteration[b]
            budget = max(1, math.floor(0.9 * SHAPE_RATIOS[shape](ratio) * remaining + 0.5))
            assert last <= n.iteration[b] + budget
            checked += 1
    assert checked > 30


def test_conical_crown_is_wide_at_the_bottom():
    """Conical against inverse conical: the low branches are the long ones."""
    def low_span(shape):
        spans = []
        for seed in SEEDS:
            n = tree(seed, crown_shape=shape, **ENVELOPE).nodes
            for b, last in _branch_spans(n).items():
                if n.order[b] == 1 and n.iteration[b] < 12:
                    spans.append(last - n.iteration[b])
        return np.mean(spans)
    assert low_span("conical") > 1.5 * low_span("inverse_conical")


def test_shape_ratios_follow_weber_penn():
    from treegen_addon.core.growth.shape import SHAPE_RATIOS
    r = SHAPE_RATIOS
    assert r["conical"](1.0) == pytest.approx(1.0) and r["conical"](0.0) == pytest.approx(0.2)
    assert r["spherical"](0.5) == pytest.approx(1.0) and r["spherical"](0.0) == pytest.approx(0.2)
    assert r["hemispherical"](1.0) == pytest.approx(1.0)
    assert r["cylindrical"](0.3) == 1.0
    assert r["tapered_cylindrical"](0.0) == pytest.approx(0.5)
    assert r["flame"](0.7) == pytest.approx(1.0) and r["flame"](1.0) == pytest.approx(0.0)
    assert r["inverse_conical"](0.0) == pytest.approx(1.0)
    assert r["tend_flame"](0.7) == pytest.approx(1.0) and r["tend_flame"](1.0) == pytest.approx(0.5)
    from treegen_addon.core.params import CROWN_SHAPES
    assert set(CROWN_SHAPES) == set(r) | {"none"}


# --- placement and the dominant trunk ------------------------------------------------------

def _azimuths(n, begins):
    """Turn of each new branch about its parent node's direction, from the parent's right."""
    out = []
    for b in begins:
        up = n.parent[b]
        d, r = n.direction[up], n.right[up]
        o = np.cross(d, r)
        v = n.direction[b] - d * (n.direction[b] @ d)
        out.append(math.degrees(math.atan2(v @ o, v @ r)) % 360.0)
    return np.array(out)


def _circular_diff(a, b):
    return (a - b + 180.0) % 360.0 - 180.0


def test_spiral_placement_turns_by_the_divergence_angle():
    for seed in SEEDS:
        n = tree(seed, branch_placement="spiral", divergence_angle=137.5,
                 split_deviation_rotate=0.0, dominant_trunk=True).nodes
        trunk_kids = [b for b in np.flatnonzero(n.type == BEGIN)
                      if n.parent[b] >= 0 and n.order[n.parent[b]] == 0 and n.branch[n.parent[b]] == 0]
        az = _azimuths(n, trunk_kids)
        assert len(az) >= 3
        # A straight trunk keeps its frame, so the k-th branch turns k x divergence from
        # the first.
        want = (np.arange(len(az)) * 137.5) % 360.0
        assert np.allclose(_circular_diff(az - az[0], want), 0.0, atol=1e-6)


def test_whorl_placement_spaces_branches_evenly():
    whorls = 0
    for seed in SEEDS:
        n = tree(seed, branch_placement="whorl", whorl_branches=5, divergence_angle=30.0,
                 split_deviation_rotate=0.0, dominant_trunk=True).nodes
        trunk = np.flatnonzero((n.order == 0) & (n.branch == 0))
        for k, uid in enumerate(u for u in trunk if any(n.type[c] == BEGIN for c in n.children[u])):
            kids = [c for c in n.children[uid] if n.type[c] == BEGIN]
            assert len(kids) == 5
            az = np.sort(_azimuths(n, kids))
            gaps = np.diff(np.append(az, az[0] + 360.0))
            assert np.allclose(gaps, 72.0, atol=1e-6)
            # Each whorl turns by the divergence angle against the first.
            if k == 0:
                first = az[0]
            offset = (az[0] - first - k * 30.0) % 72.0
            assert min(offset, 72.0 - offset) < 1e-6
            whorls += 1
    assert whorls > 10


def test_placement_jitter_is_split_deviation_rotate():
    n = tree(2, branch_placement="spiral", split_deviation_rotate=20.0, dominant_trunk=True).nodes
    kids = [b for b in np.flatnonzero(n.type == BEGIN) if n.branch[n.parent[b]] == 0]
    az = _azimuths(n, kids)
    off = _circular_diff(az - az[0], (np.arange(len(az)) * 137.5) % 360.0)
    off = _circular_diff(off, np.median(off))   # the first branch's own jitter
    assert np.abs(off).max() <= 10.0 + 1e-6 and np.abs(off).max() > 0.5


@pytest.mark.parametrize("seed", SEEDS)
def test_dominant_trunk_is_straight_and_reaches_the_apex(seed):
    m = tree(seed, dominant_trunk=True, split_end_chance=60.0, segment_deviation_max_cone=40.0)
    n = m.nodes
    trunk = (n.branch == 0) & (n.type != FROND)
    assert np.allclose(n.direction[trunk], [0.0, 0.0, 1.0])
    assert (n.type[trunk] == END).any()   # it ends on the taper, not at a split
    assert n.position[trunk, 2].max() == pytest.approx(n.position[:, 2][n.type != FROND].max())
    loose = tree(seed, split_end_chance=60.0, segment_deviation_max_cone=40.0).nodes
    assert not np.allclose(loose.direction[loose.branch == 0], [0.0, 0.0, 1.0])


def test_split_chance_by_order():
    def splits_on_branches(scale):
        count = 0
        for seed in SEEDS:
            n = tree(seed, split_chance_by_order=scale).nodes
            for b in np.flatnonzero((n.type == BEGIN) & (n.parent >= 0)):
                count += n.order[n.parent[b]] >= 1
        return count
    assert splits_on_branches(0.0) == 0
    assert 0 < splits_on_branches(0.5) < splits_on_branches(1.0)


# --- mesh: leaves and flare ------------------------------------------------------------------

def _frond_cards(m):
    """(F, cards, 16, 3) frond vertex positions and the frond uids, from the mesh arrays."""
    n, mesh = m.nodes, m.mesh
    is_frond_vertex = n.type[mesh.vertex_node] == FROND
    uids = np.unique(mesh.vertex_node[is_frond_vertex])
    cards = m.params.leaf_cards
    pos = np.stack([mesh.positions[mesh.vertex_node == u] for u in uids])
    return pos.reshape(len(uids), cards, FROND_VERTS, 3).astype(np.float64), uids


def _card_axis(card):
    """The card's up axis: its top edge's midpoint minus its attach point."""
    return unit(card[..., [1, 2], :].mean(-2) - card[..., [0, 3], :].mean(-2))


def test_leaf_cards_multiply_and_fan_out():
    one, three = tree(4), tree(4, leaf_cards=3, leaf_fan=40.0)
    fronds = one.stats["fronds"]
    assert three.stats["fronds"] == fronds
    assert three.mesh.vertex_count - one.mesh.vertex_count == fronds * 2 * FROND_VERTS
    cards, _ = _frond_cards(three)
    first, _ = _frond_cards(one)
    assert np.allclose(cards[:, 0], first[:, 0], atol=1e-6)   # card 0 is the chapter's
    tilt = angle(_card_axis(cards[:, 0]), _card_axis(cards[:, 1]))
    assert np.allclose(tilt, 40.0, atol=1e-3)
    spread = angle(_card_axis(cards[:, 1]), _card_axis(cards[:, 2]))
    assert (spread > 40.0).all()   # turned to opposite sides of card 0


def test_leaf_scale_scales_cards():
    plain = tree(2)
    (a, uids), (b, _) = _frond_cards(plain), _frond_cards(tree(2, leaf_scale=0.5))
    attach = plain.nodes.position[uids][:, None, None, :]
    assert np.allclose(b - attach, (a - attach) * 0.5, atol=1e-5)


@pytest.mark.parametrize("orientation", ["hanging", "upward", "along"])
def test_leaf_orientation(orientation):
    m = tree(3, leaf_orientation=orientation, frond_max_size=(1.0, 1.0, 6.0),
             frond_min_size=(0.5, 0.5, 4.0))
    cards, uids = _frond_cards(m)
    axis = _card_axis(cards[:, 0])
    n = m.nodes
    if orientation == "hanging":
        assert np.allclose(axis, [0.0, 0.0, -1.0], atol=1e-5)
        assert cards[..., 2].min() > -1e-5   # curtains stop at the ground
    elif orientation == "upward":
        assert np.allclose(axis[:, 2], 0.0, atol=1e-5)
        # The first quad (along right) lies flat: all four corners at one height.
        assert np.allclose(np.ptp(cards[:, 0, :4, 2], axis=1), 0.0, atol=1e-5)
    else:
        assert np.allclose(axis, n.direction[n.parent[uids]], atol=1e-5)


@pytest.mark.parametrize("cards,droop", [(8, 30.0), (5, 0.0), (3, 60.0)])
def test_radial_fronds_spread_all_round_and_droop(cards, droop):
    """A radial frond's cards point evenly all round the vertical (a palm's crown), each
    leaf_fan below level, lying as flat as that allows (the first quad's right is level)."""
    m = tree(5, leaf_orientation="radial", leaf_cards=cards, leaf_fan=droop)
    frond_cards, uids = _frond_cards(m)
    axes = _card_axis(frond_cards)                              # (F, cards, 3)
    np.testing.assert_allclose(axes[..., 2], -np.sin(np.radians(droop)), atol=1e-5)
    heading = np.degrees(np.arctan2(axes[..., 1], axes[..., 0]))
    steps = (np.diff(heading, axis=1) % 360.0)
    np.testing.assert_allclose(steps, 360.0 / cards, atol=1e-3)
    right = frond_cards[:, :, 3] - frond_cards[:, :, 0]        # the first quad's bottom edge
    np.testing.assert_allclose(right[..., 2], 0.0, atol=1e-5)
    # Card 0 heads where the frond grows, seen from above.
    d = m.nodes.direction[uids][:, :2]
    cos = (axes[:, 0, :2] * d).sum(1) / np.linalg.norm(axes[:, 0, :2], axis=1)
    assert np.all(cos > 0)


def test_base_flare_widens_the_foot_over_the_first_metre():
    plain, flared = tree(1), tree(1, base_flare=1.0)
    n = plain.nodes
    def ring_radius(m, uid):
        verts = m.mesh.positions[m.mesh.vertex_node == uid].astype(np.float64)
        return np.linalg.norm((verts - n.position[uid])[:, :2], axis=1).max()
    trunk = np.flatnonzero((n.order == 0) & (n.type != FROND) & (n.type != END))
    for uid in trunk:
        h = n.position[uid, 2]
        factor = 1.0 + (1.0 - h) ** 2 if h < 1.0 else 1.0
        assert ring_radius(flared, uid) == pytest.approx(ring_radius(plain, uid) * factor, rel=1e-5)
    assert ring_radius(flared, 0) == pytest.approx(2.0 * ring_radius(plain, 0), rel=1e-5)


def test_shape_controls_are_deterministic():
    kw = dict(gravity=15.0, length_ratio_1=0.5, crown_shape="flame", branch_placement="whorl",
              whorl_branches=3, dominant_trunk=True, base_flare=0.5, leaf_cards=2)
    a, b = tree(9, **kw), tree(9, **kw)
    assert np.array_equal(a.mesh.positions, b.mesh.positions)
    assert np.array_equal(a.nodes.direction, b.nodes.direction)


@pytest.mark.parametrize("seed", SEEDS)
def test_branch_radius_scale_thins_new_branches(seed):
    m = tree(seed, branch_radius_scale=0.4)
    n, p = m.nodes, m.params
    s = np.array(p.root_dimensions[:2]) / p.max_iteration_count   # the chapter's one step
    begins = [b for b in np.flatnonzero((n.type == BEGIN) & (n.parent >= 0))
              if not ends_at_split(n, n.parent[b])]
    assert begins
    for b in begins:
        chapter = n.dimensions[n.parent[b], :2] - 4.0 * s
        assert np.allclose(n.dimensions[b, :2], 0.4 * chapter, rtol=1e-12)


@pytest.mark.parametrize("seed", SEEDS)
def test_gravity_keeps_wood_above_the_ground(seed):
    """Strong gravity on low branches: the wood levels out at the ground instead of
    growing into it (the chapter, without gravity, lets it go anywhere)."""
    m = tree(seed, gravity=80.0, min_split_iteration=1, split_deviation_min_cone=60.0,
             split_deviation_max_cone=100.0)
    n, mesh = m.nodes, m.mesh
    wood = n.type[mesh.vertex_node] != FROND
    # A segment may still end a little low where a bend after the check tilts it; a ring's
    # own radius is the most it may reach under.
    assert mesh.positions[wood, 2].min() > -0.02
    assert (n.position[n.type != FROND, 2] > -1e-9).all()
