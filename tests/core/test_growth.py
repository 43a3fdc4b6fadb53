"""Phase one (seed GenerateBranches / BuildBranchNodes / DeviateNode, fronds of 12.7).

Every rule is recomputed from the node arrays of real trees, over many seeds and parameter
variants; line numbers refer to shared/seed/000_4b479c3d74bed904.txt.
"""

from __future__ import annotations

import sys

import numpy as np
import pytest

from tests.helpers import trees as tg
from treegen_addon.core import BEGIN, END, FROND, SEGMENT, TreeGrowthProperties, build_tree
from treegen_addon.core.growth.virtual_tree import TreeTooLargeError

NO_SPLITS = dict(two_split_chance=0.0, three_split_chance=0.0, four_split_chance=0.0)


def _is_root(nodes, uid):
    return nodes.parent[uid] < 0


# --- UIDs, order and structure -------------------------------------------------------------

def test_uids_are_creation_order_and_children_match_parents(trees):
    for label, m in trees:
        n = m.nodes
        N = len(n)
        assert N == len(n.position) == len(n.direction) == len(n.right) == len(n.iteration)
        nonroot = n.parent >= 0
        assert np.all(n.parent[nonroot] < np.flatnonzero(nonroot)), label
        roots = np.flatnonzero(~nonroot)
        assert roots.tolist() == [i for i in range(N) if n.parent[i] == -1], label
        assert np.all(n.type[roots] == BEGIN), label
        for uid, kids in enumerate(n.children):
            assert sorted(kids) == np.flatnonzero(n.parent == uid).tolist(), (label, uid)


def test_continuation_child_is_next_uid(trees):
    """The recursion creates a node's continuation right after the node itself (seed lines
    1314-1360): every non-END, non-FROND node has exactly one continuation, uid + 1."""
    for label, m in trees:
        n = m.nodes
        cont = tg.continuation(n)
        grows = (n.type == BEGIN) | (n.type == SEGMENT)
        uids = np.flatnonzero(grows)
        assert np.array_equal(cont[uids], uids + 1), label
        assert np.all(cont[~grows] == -1), label
        assert all(len(n.children[u]) == 0 for u in np.flatnonzero(~grows)), label


def test_uids_follow_the_seed_recursion_order(trees):
    """Pre-order walk of the seed's recursion: a node, then its continuation subtree, then
    each new branch subtree (in child-list order), then its frond (made last, line 3020)."""
    for label, m in trees:
        n = m.nodes
        cont = tg.continuation(n)
        walk = []
        for root in np.flatnonzero(n.parent < 0).tolist():
            stack = [root]
            while stack:
                u = stack.pop()
                walk.append(u)
                kids = n.children[u]
                seq = (([int(cont[u])] if cont[u] >= 0 else [])
                       + [c for c in kids if n.type[c] == BEGIN]
                       + [c for c in kids if n.type[c] == FROND])
                stack.extend(reversed(seq))
        assert walk == list(range(len(n))), label


def test_child_list_order(trees):
    """Continuation first, then the new branch starts; a frond goes right before an END
    child (seed lines 3020-3060), otherwise last."""
    for label, m in trees:
        n = m.nodes
        for uid, kids in enumerate(n.children):
            if not kids:
                continue
            fronds = [c for c in kids if n.type[c] == FROND]
            assert len(fronds) <= 1, (label, uid)
            rest = [c for c in kids if n.type[c] != FROND]
            assert n.type[rest[0]] in (SEGMENT, END), (label, uid)
            assert all(n.type[c] == BEGIN for c in rest[1:]), (label, uid)
            assert rest[1:] == sorted(rest[1:]), (label, uid)
            if fronds:
                if n.type[rest[0]] == END:
                    assert kids.index(fronds[0]) == kids.index(rest[0]) - 1 == 0, (label, uid)
                else:
                    assert kids[-1] == fronds[0], (label, uid)
            else:
                assert kids == rest, (label, uid)


def test_every_branch_is_a_chain_ending_in_one_end(trees):
    for label, m in trees:
        n = m.nodes
        cont = tg.continuation(n)
        begins = np.flatnonzero(n.type == BEGIN)
        assert np.array_equal(m.branches.begin, begins), label
        assert np.array_equal(m.branches.parent_node, n.parent[begins]), label
        for b, start in enumerate(begins.tolist()):
            chain = [start]
            while cont[chain[-1]] >= 0:
                chain.append(int(cont[chain[-1]]))
            assert n.type[chain[-1]] == END, (label, b)
            assert all(n.type[u] == SEGMENT for u in chain[1:-1]), (label, b)
            members = np.flatnonzero((n.branch == b) & (n.type != FROND)).tolist()
            assert members == chain, (label, b)
            assert np.count_nonzero((n.branch == b) & (n.type == END)) == 1, (label, b)
            assert n.branch_segment[chain].tolist() == list(range(len(chain))), (label, b)
        fr = np.flatnonzero(n.type == FROND)
        assert np.array_equal(n.branch[fr], n.branch[n.parent[fr]]), label
        assert np.all(n.branch_segment[fr] == 0), label


# --- iterations --------------------------------------------------------------------------

def test_iterations(trees):
    """The first two nodes of a trunk share iteration 0 (seed lines 1232-1236); after that
    a continuation has its parent's + 1; a new branch start has the iteration passed to its
    parent's call, i.e. that of its continuation sibling; a frond has Iteration + 1."""
    for label, m in trees:
        n, p = m.nodes, m.params
        cont = tg.continuation(n)
        assert n.iteration[0] == 0 and n.iteration[1] == 0, label
        assert np.all(n.iteration[n.parent < 0] == 0), label
        for u in np.flatnonzero(cont >= 0).tolist():
            c = int(cont[u])
            expected = 0 if _is_root(n, u) else n.iteration[u] + 1
            assert n.iteration[c] == expected, (label, u)
            for k in n.children[u]:
                if n.type[k] == BEGIN:
                    assert n.iteration[k] == n.iteration[c], (label, k)
                elif n.type[k] == FROND:
                    assert n.iteration[k] == n.iteration[c] + 1, (label, k)
        branchy = n.type != FROND
        assert n.iteration[branchy].max() <= p.max_iteration_count, label
        if np.any(~branchy):
            # A frond beside an END at Max_Iteration_Count gets Max + 1 (seed line 3010).
            assert n.iteration[~branchy].max() <= p.max_iteration_count + 1, label


# --- END rule, dimensions, positions -----------------------------------------------------

def test_segment_and_end_conditions(trees):
    """A continuation is a SEGMENT only below Max_Iteration_Count and when the parent can
    step down once more; it is an END when Iteration == Max, when the parent is thinner or
    shorter than one step, or when a split decided to end it (seed lines 1240-1300)."""
    for label, m in trees:
        n, p = m.nodes, m.params
        st = tg.step(p)
        cont = tg.continuation(n)
        for u in np.flatnonzero(cont >= 0).tolist():
            c = int(cont[u])
            it = int(n.iteration[c])
            too_thin = not tg.can_step(n.dimensions[u], st, 1)
            if n.type[c] == SEGMENT:
                assert it < p.max_iteration_count and not too_thin, (label, u)
            else:
                split_end = p.split_end_chance > 0 and _split_test(n, p, u, it)
                assert it == p.max_iteration_count or too_thin or split_end, (label, u)


def _split_test(n, p, uid, it):
    d = n.dimensions[uid]
    return (it < p.max_iteration_count
            and p.min_split_iteration <= it <= p.max_split_iteration
            and p.min_split_size <= d[0] <= p.max_split_size
            and p.min_split_size <= d[1] <= p.max_split_size)


def test_without_split_end_chance_ends_only_at_cap_or_taper():
    for seed in range(1, 16):
        m = tg.grow(seed, split_end_chance=0.0, two_split_chance=40.0, max_iteration_count=14)
        n, p = m.nodes, m.params
        st = tg.step(p)
        cont = tg.continuation(n)
        for u in np.flatnonzero(cont >= 0).tolist():
            c = int(cont[u])
            if n.type[c] == END:
                assert (n.iteration[c] == p.max_iteration_count
                        or not tg.can_step(n.dimensions[u], st, 1)), (seed, u)


def test_split_end_leaves_the_new_branches():
    """A split that ends the branch still starts its new branches (the chance is "that a
    branch will terminate at a node where new child branches are spawned", line 1290)."""
    found = 0
    for seed in range(1, 30):
        n = tg.grow(seed, split_end_chance=100.0, two_split_chance=100.0,
                    max_iteration_count=10, min_split_size=0.0, include_fronds=False).nodes
        for kids in n.children:
            if any(n.type[c] == BEGIN for c in kids):
                assert n.type[kids[0]] == END
                found += 1
    assert found > 0


def test_dimensions_taper(trees):
    """Continuation dims = parent - one step, clamped at 0; a new branch starts exactly four
    steps thinner and shorter than its parent (fStepScale, seed lines 1384-1420)."""
    for label, m in trees:
        n, p = m.nodes, m.params
        st = tg.step(p)
        assert np.array_equal(n.dimensions[n.parent < 0],
                              np.tile(np.array(p.root_dimensions, float), (m.params.initial_branch_count, 1)))
        cont = tg.continuation(n)
        u = np.flatnonzero(cont >= 0)
        expected = np.maximum(n.dimensions[u] - st, 0.0)
        np.testing.assert_allclose(n.dimensions[cont[u]], expected, rtol=0, atol=1e-12,
                                   err_msg=label)
        b = np.flatnonzero((n.type == BEGIN) & (n.parent >= 0))
        np.testing.assert_allclose(n.dimensions[b], n.dimensions[n.parent[b]] - 4.0 * st,
                                   rtol=0, atol=1e-12, err_msg=label)
        assert np.all(n.dimensions >= 0.0), label


def test_positions(trees):
    """Child position = parent position + parent direction x parent dims.z (continuations
    and branch starts alike); roots at the origin; fronds copy the parent's position and
    dims (seed line 3005)."""
    for label, m in trees:
        n = m.nodes
        roots = n.parent < 0
        assert np.all(n.position[roots] == 0.0), label
        kids = np.flatnonzero(~roots & (n.type != FROND))
        par = n.parent[kids]
        expected = n.position[par] + n.direction[par] * n.dimensions[par, 2:3]
        np.testing.assert_allclose(n.position[kids], expected, rtol=0, atol=1e-9,
                                   err_msg=label)
        cont = tg.continuation(n)
        b = np.flatnonzero((n.type == BEGIN) & ~roots)
        assert np.array_equal(n.position[b], n.position[cont[n.parent[b]]]), label
        fr = np.flatnonzero(n.type == FROND)
        assert np.array_equal(n.position[fr], n.position[n.parent[fr]]), label
        assert np.array_equal(n.dimensions[fr], n.dimensions[n.parent[fr]]), label


def test_frames_are_orthonormal(trees):
    for label, m in trees:
        n = m.nodes
        np.testing.assert_allclose(np.linalg.norm(n.direction, axis=1), 1.0, atol=1e-9,
                                   err_msg=label)
        np.testing.assert_allclose(np.linalg.norm(n.right, axis=1), 1.0, atol=1e-9,
                                   err_msg=label)
        np.testing.assert_allclose(np.sum(n.direction * n.right, axis=1), 0.0, atol=1e-9,
                                   err_msg=label)
        assert np.all(np.isfinite(n.position)), label


# --- splitting ------------------------------------------------------------------------------

def test_splits_respect_the_window(trees):
    """New branches only where the seed's split test passes for the PARENT with the
    iteration passed to its call, and where the parent has room for four steps; at most
    three new branches per node (seed lines 1262-1280, 1384-1395)."""
    for label, m in trees:
        n, p = m.nodes, m.params
        cont = tg.continuation(n)
        for u, kids in enumerate(n.children):
            nb = sum(1 for c in kids if n.type[c] == BEGIN)
            assert nb <= 3, (label, u)
            if nb:
                assert tg.split_eligible(n, p, u, int(n.iteration[cont[u]])), (label, u)


@pytest.mark.parametrize("window", [(3, 6), (0, 2), (5, 5), (6, 9)])
def test_certain_split_happens_exactly_in_the_window(window):
    """With Two_Split_Chance 100 every eligible node splits and no other does. The window
    is tested on the iteration PASSED to the call (= the continuation's iteration), which
    differs from the parent's own iteration by one except at the trunk root."""
    lo, hi = window
    for seed in range(1, 5):
        m = tg.grow(seed, max_iteration_count=12, min_split_iteration=lo, max_split_iteration=hi,
                    two_split_chance=100.0, three_split_chance=0.0, four_split_chance=0.0,
                    split_end_chance=0.0, min_split_size=0.0, include_fronds=False)
        _assert_one_new_branch_exactly_where_eligible(m, (window, seed))


def _assert_one_new_branch_exactly_where_eligible(m, label):
    """With a certain two-split (and no other split or split end), a node starts exactly one
    new branch when the seed's split test passes for it, and none otherwise."""
    n, p = m.nodes, m.params
    cont = tg.continuation(n)
    checked = 0
    for u in np.flatnonzero(cont >= 0).tolist():
        new_branches = sum(1 for c in n.children[u] if n.type[c] == BEGIN)
        eligible = tg.split_eligible(n, p, u, int(n.iteration[cont[u]]))
        assert new_branches == (1 if eligible else 0), (label, u, n.iteration[u],
                                                        n.dimensions[u])
        checked += eligible
    assert checked > 0, label


@pytest.mark.parametrize("chances,new", [((100, 0, 0), 1), ((100, 100, 0), 2),
                                          ((0, 100, 0), 2), ((100, 0, 100), 3),
                                          ((0, 0, 100), 3), ((100, 100, 100), 3)])
def test_last_successful_split_draw_wins(chances, new):
    """Three independent draws, 2 then 3 then 4 (seed lines 1262-1280): the last success
    sets the node count, so 2- and 3-split both certain gives two new branches."""
    two, three, four = chances
    m = tg.grow(3, max_iteration_count=9, min_split_iteration=2, max_split_iteration=3,
                two_split_chance=float(two), three_split_chance=float(three),
                four_split_chance=float(four), split_end_chance=0.0, min_split_size=0.0,
                include_fronds=False)
    n, p = m.nodes, m.params
    cont = tg.continuation(n)
    seen = 0
    for u in np.flatnonzero(cont >= 0).tolist():
        if tg.split_eligible(n, p, u, int(n.iteration[cont[u]])):
            assert sum(1 for c in n.children[u] if n.type[c] == BEGIN) == new
            seen += 1
    assert seen > 0


@pytest.mark.parametrize("root,size", [((0.2, 0.2, 0.26), (0.05, 0.15)),
                                       ((0.2, 0.1, 0.26), (0.05, 0.15)),
                                       ((0.12, 0.3, 0.3), (0.06, 0.2))])
def test_certain_split_happens_exactly_in_the_size_window(root, size):
    """Both radii of the PARENT node must lie in [Min_Split_Size, Max_Split_Size]."""
    for seed in range(1, 4):
        m = tg.grow(seed, max_iteration_count=12, min_split_iteration=0, max_split_iteration=12,
                    two_split_chance=100.0, three_split_chance=0.0, four_split_chance=0.0,
                    split_end_chance=0.0, min_split_size=size[0], max_split_size=size[1],
                    root_dimensions=root, include_fronds=False)
        _assert_one_new_branch_exactly_where_eligible(m, (root, size, seed))


def test_split_size_window_uses_parent_radii():
    """Max_Split_Size below the trunk radius keeps the trunk base from splitting."""
    for seed in range(1, 6):
        m = tg.grow(seed, max_iteration_count=12, min_split_iteration=0, max_split_iteration=12,
                    two_split_chance=100.0, three_split_chance=0.0, four_split_chance=0.0,
                    split_end_chance=0.0, min_split_size=0.05, max_split_size=0.15,
                    include_fronds=False)
        n, p = m.nodes, m.params   # params as used: reals rounded to float32
        lo, hi = p.min_split_size, p.max_split_size
        for u, kids in enumerate(n.children):
            if any(n.type[c] == BEGIN for c in kids):
                assert lo <= n.dimensions[u, 0] <= hi and lo <= n.dimensions[u, 1] <= hi
        trunk_base = [u for u in range(len(n)) if n.branch[u] == 0 and n.type[u] != FROND
                      and n.dimensions[u, 0] > hi]
        assert trunk_base and all(
            not any(n.type[c] == BEGIN for c in n.children[u]) for u in trunk_base)


# --- deviation ----------------------------------------------------------------------------

CONES = dict(split_deviation_min_cone=20.0, split_deviation_max_cone=50.0,
             split_deviation_rotate=60.0, segment_deviation_min_cone=5.0,
             segment_deviation_max_cone=15.0, segment_deviation_rotate=30.0,
             segdev_parent_weight=0.0, segdev_growth_dir_weight=0.0,
             segment_deviation_chance=100.0, two_split_chance=40.0, min_split_size=0.02,
             frond_create_chance=50.0, min_frond_create_iteration=2, initial_branch_count=2)


def _signed_azimuth_and_polar(parent_dir, parent_right, d, r):
    """Undo DeviateNode: polar = signed angle parent_right -> r about parent_dir, azimuth =
    signed angle of the un-turned direction about parent_right."""
    pd = parent_dir / np.linalg.norm(parent_dir)
    polar = np.degrees(np.arctan2(np.dot(np.cross(parent_right, r), pd), np.dot(parent_right, r)))
    t = -np.radians(polar)
    c, s = np.cos(t), np.sin(t)
    un = d * c + np.cross(pd, d) * s + pd * np.dot(pd, d) * (1 - c)
    az = np.degrees(np.arctan2(np.dot(np.cross(pd, un), parent_right), np.dot(pd, un)))
    return az, polar


def test_deviation_cones():
    """DeviateNode (seed lines 1160-1215): the direction leans from the parent's by an angle
    in [min, max] cone, either way; the turn about the parent direction lies in
    [-rotate/2, rotate/2]. New branches, fronds and extra trunks use the split cone,
    continuations the segment cone, and new branches are NOT pulled toward parent or
    growth direction."""
    az_split, az_seg, pol_split, pol_seg = [], [], [], []
    for seed in range(1, 7):
        m = tg.grow(seed, **CONES)
        n, p = m.nodes, m.params
        init = np.array(p.initial_direction, float) / np.linalg.norm(p.initial_direction)
        for u in range(len(n)):
            par = int(n.parent[u])
            if par < 0:
                ang = tg.angle_deg(n.direction[u], init)
                assert 20.0 - 1e-6 <= ang <= 50.0 + 1e-6, (seed, u, ang)
                continue
            pd, pr = n.direction[par], n.right[par]
            if n.type[u] in (BEGIN, FROND):
                lo, hi, rot, bucket_a, bucket_p = 20.0, 50.0, 60.0, az_split, pol_split
            else:
                lo, hi, rot, bucket_a, bucket_p = 5.0, 15.0, 30.0, az_seg, pol_seg
            ang = float(tg.angle_deg(n.direction[u], pd))
            assert lo - 1e-6 <= ang <= hi + 1e-6, (seed, u, int(n.type[u]), ang)
            az, pol = _signed_azimuth_and_polar(pd, pr, n.direction[u], n.right[u])
            assert abs(pol) <= rot / 2 + 1e-6, (seed, u, pol)
            assert abs(abs(az) - ang) < 1e-6, (seed, u, az, ang)
            bucket_a.append(az)
            bucket_p.append(pol)
    for az, pol in ((az_split, pol_split), (az_seg, pol_seg)):
        az, pol = np.array(az), np.array(pol)
        assert len(az) > 100
        assert 0.3 < np.mean(az < 0) < 0.7      # azimuth sign flipped with 50 %
        assert 0.3 < np.mean(pol < 0) < 0.7     # polar centred on 0


def test_new_branches_ignore_the_growth_pull():
    """Only continuations are weighted toward the parent and growth directions (seed lines
    1430-1436): with a huge pull, branch starts and fronds still lean from their parent by
    exactly a split-cone angle, while continuations line up with Growth_Dir."""
    g = np.array([0.0, 1.0, 0.0])
    seen = 0
    for seed in range(1, 6):
        n = tg.grow(seed, segdev_growth_dir_weight=50.0, segdev_parent_weight=20.0,
                    growth_dir=(0.0, 1.0, 0.0), segment_deviation_chance=100.0,
                    split_deviation_min_cone=30.0, split_deviation_max_cone=40.0,
                    two_split_chance=50.0, min_split_size=0.02, max_iteration_count=14).nodes
        kids = np.flatnonzero((n.parent >= 0) & np.isin(n.type, [BEGIN, FROND]))
        ang = tg.angle_deg(n.direction[kids], n.direction[n.parent[kids]])
        assert np.all((ang >= 30.0 - 1e-6) & (ang <= 40.0 + 1e-6)), seed
        seen += len(kids)
        cont = tg.continuation(n)
        u = np.flatnonzero(cont >= 0)
        pulled = tg.normalized(20.0 * n.direction[u] + 50.0 * g)
        assert np.all(np.sum(n.direction[cont[u]] * pulled, axis=1) > 0.97), seed
    assert seen > 20


def test_segment_deviation_chance_zero_keeps_direction():
    for seed in range(1, 10):
        n = tg.grow(seed, segment_deviation_chance=0.0, two_split_chance=30.0).nodes
        cont = tg.continuation(n)
        u = np.flatnonzero(cont >= 0)
        assert np.array_equal(n.direction[cont[u]], n.direction[u]), seed
        assert np.array_equal(n.right[cont[u]], n.right[u]), seed


def test_straight_trunk():
    """No bending, no splits, one trunk: the trunk is a straight line along the initial
    direction, with the node spacing given by the tapering segment lengths."""
    for direction in [(0.0, 0.0, 1.0), (1.0, 2.0, -0.5), (0.0, -3.0, 0.0)]:
        m = tg.grow(5, segment_deviation_chance=0.0, initial_direction=direction,
                    include_fronds=False, **NO_SPLITS)
        n = m.nodes
        assert len(m.branches.begin) == 1
        d = np.array(direction) / np.linalg.norm(direction)
        assert np.allclose(n.direction, d, atol=1e-12)
        s = np.concatenate([[0.0], np.cumsum(n.dimensions[:-1, 2])])
        np.testing.assert_allclose(n.position, s[:, None] * d, atol=1e-9)
        assert n.type[-1] == END and np.all(n.type[1:-1] == SEGMENT)


def test_initial_right_is_direction_cross_least_aligned_axis():
    """Seed GenerateBranches (lines 1100-1125): right = direction x the world axis least
    aligned with it (ties keep the earlier axis)."""
    cases = {(0.0, 0.0, 1.0): (1.0, 0.0, 0.0), (1.0, 0.2, 0.5): (0.0, 1.0, 0.0),
             (0.1, 0.9, -0.05): (0.0, 0.0, 1.0), (2.0, 0.0, 1.0): (0.0, 1.0, 0.0)}
    for direction, axis in cases.items():
        n = tg.grow(1, initial_direction=direction, segment_deviation_chance=0.0,
                    include_fronds=False, **NO_SPLITS).nodes
        d = np.array(direction) / np.linalg.norm(direction)
        r = np.cross(d, axis)
        np.testing.assert_allclose(n.right[0], r / np.linalg.norm(r), atol=1e-12)


def test_growth_direction_pull():
    """A large SegDev_GrowthDir_Weight bends every deviated segment toward Growth_Dir."""
    g = np.array([1.0, 0.0, 0.0])
    for seed in range(1, 6):
        n = tg.grow(seed, segment_deviation_chance=100.0, segdev_growth_dir_weight=100.0,
                    growth_dir=(3.0, 0.0, 0.0), include_fronds=False, **NO_SPLITS).nodes
        seg = n.type != BEGIN
        assert np.all(n.direction[seg] @ g > 0.99), seed
    # and a moderate weight still tilts the tree on average
    tips = []
    for seed in range(1, 11):
        n = tg.grow(seed, segdev_growth_dir_weight=1.0, growth_dir=(0.0, 1.0, 0.0),
                    include_fronds=False).nodes
        tips.append(n.direction[n.type == END] @ np.array([0.0, 1.0, 0.0]))
    assert np.mean(np.concatenate(tips)) > 0.3


def test_parent_weight_pull():
    """SegDev_Parent_Weight pulls a bent segment back toward its parent's direction."""
    def mean_bend(weight):
        out = []
        for seed in range(1, 8):
            n = tg.grow(seed, segment_deviation_chance=100.0, segdev_growth_dir_weight=0.0,
                        segdev_parent_weight=weight, include_fronds=False, **NO_SPLITS).nodes
            cont = tg.continuation(n)
            u = np.flatnonzero(cont >= 0)
            out.append(tg.angle_deg(n.direction[cont[u]], n.direction[u]))
        return float(np.mean(np.concatenate(out)))
    assert mean_bend(5.0) < 0.3 * mean_bend(0.0)


def test_multiple_trunks():
    """Initial_Branch_Count trunks, all BEGIN nodes at the origin with parent -1, each
    deviated from the initial direction with the split cone (seed lines 1100-1135)."""
    for seed in range(1, 8):
        m = tg.grow(seed, initial_branch_count=4, max_iteration_count=8,
                    initial_direction=(0.0, 0.3, 1.0))
        n, p = m.nodes, m.params
        roots = np.flatnonzero(n.parent < 0)
        assert len(roots) == 4
        assert np.all(n.type[roots] == BEGIN)
        assert np.all(n.position[roots] == 0.0)
        assert np.all(n.iteration[roots] == 0) and np.all(n.iteration[roots + 1] == 0)
        d0 = np.array(p.initial_direction) / np.linalg.norm(p.initial_direction)
        ang = tg.angle_deg(n.direction[roots], d0)
        assert np.all(ang >= p.split_deviation_min_cone - 1e-6)
        assert np.all(ang <= p.split_deviation_max_cone + 1e-6)
        assert len({tuple(np.round(v, 9)) for v in n.direction[roots]}) == 4
    single = tg.grow(3, initial_direction=(0.0, 0.3, 1.0)).nodes
    d0 = np.array([0.0, 0.3, 1.0]) / np.linalg.norm([0.0, 0.3, 1.0])
    np.testing.assert_allclose(single.direction[0], d0, atol=1e-12)


# --- fronds --------------------------------------------------------------------------------

def test_frond_rules(trees):
    """Seed 12.7 (lines 2985-3060): fronds only when Include_Fronds, only from
    Min_Frond_Create_Iteration on, at most one per node, never with children, and always
    beside an END child when the iteration allows."""
    for label, m in trees:
        n, p = m.nodes, m.params
        cont = tg.continuation(n)
        fr = np.flatnonzero(n.type == FROND)
        if not p.include_fronds:
            assert len(fr) == 0, label
            continue
        assert all(len(n.children[u]) == 0 for u in fr), label
        for u in np.flatnonzero(cont >= 0).tolist():
            it = int(n.iteration[cont[u]])
            has = [c for c in n.children[u] if n.type[c] == FROND]
            assert len(has) <= 1, (label, u)
            if it < p.min_frond_create_iteration:
                assert not has, (label, u)
            elif n.type[cont[u]] == END:
                assert has, (label, u)
        assert np.all(n.parent[fr] >= 0), label
        assert np.all(np.isin(n.type[n.parent[fr]], [BEGIN, SEGMENT])), label


def test_frond_chance_zero_and_hundred():
    for seed in range(1, 12):
        n = tg.grow(seed, frond_create_chance=0.0).nodes
        cont = tg.continuation(n)
        fr = np.flatnonzero(n.type == FROND)
        assert len(fr) > 0
        assert np.all(n.type[cont[n.parent[fr]]] == END), seed
        n = tg.grow(seed, frond_create_chance=100.0, min_frond_create_iteration=4,
                    max_iteration_count=12).nodes
        cont = tg.continuation(n)
        for u in np.flatnonzero(cont >= 0).tolist():
            has = any(n.type[c] == FROND for c in n.children[u])
            assert has == (n.iteration[cont[u]] >= 4), (seed, u)


def test_include_fronds_false_means_none():
    for seed in range(1, 12):
        m = tg.grow(seed, include_fronds=False, frond_create_chance=100.0)
        assert np.count_nonzero(m.nodes.type == FROND) == 0
        assert m.stats["fronds"] == 0


# --- limits --------------------------------------------------------------------------------

def test_max_nodes_budget_names_the_culprits():
    p = TreeGrowthProperties(seed=4, max_nodes=50, two_split_chance=80.0)
    with pytest.raises(TreeTooLargeError) as err:
        build_tree(p)
    msg = str(err.value)
    for word in ("max_nodes", "50", "two", "three", "four_split_chance", "max_iteration_count"):
        assert word in msg
    # the exact budget is allowed
    m = build_tree(TreeGrowthProperties(seed=4))
    build_tree(TreeGrowthProperties(seed=4, max_nodes=len(m.nodes)))
    with pytest.raises(TreeTooLargeError):
        build_tree(TreeGrowthProperties(seed=4, max_nodes=len(m.nodes) - 1))


def test_very_deep_tree_does_not_recurse():
    """Max_Iteration_Count 400 without splits: 400+ levels deep. Growth must not depend on
    Python recursion (the limit is lowered well below the depth for the build)."""
    import inspect
    p = TreeGrowthProperties(seed=2, max_iteration_count=400, include_fronds=False,
                             root_dimensions=(1.0, 1.0, 0.05), **NO_SPLITS)
    old = sys.getrecursionlimit()
    sys.setrecursionlimit(len(inspect.stack()) + 120)
    try:
        m = build_tree(p)
    finally:
        sys.setrecursionlimit(old)
    n = m.nodes
    assert len(n) > 390
    assert n.iteration.max() >= 395
    assert len(m.bones) > 100
