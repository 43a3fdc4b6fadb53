"""Light as vigour (issue 32): with light and light_vigour on, the light each bud receives is
allocated through the tree (Borchert-Honda, core/growth/vigour.py) and sets how its shoot
grows, so a tree grows toward the open side, a grove grows tall and narrow, and a tree
under a taller neighbour leans away from it (the diffuse sky, core/growth/light.py); and
shading sheds the fronds of a bare trunk (core/growth/surroundings.py)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tests.helpers.surroundings import box
from treegen_addon.core import BEGIN, FROND, SEGMENT, TreeGrowthProperties, build_tree
from treegen_addon.core.grove import build_grove
from treegen_addon.core.growth.light import SKY_DIRECTIONS, SKY_WEIGHTS, ShadeGrid
from treegen_addon.core.growth.surroundings import Placed, settle
from treegen_addon.core.growth.vigour import Vigour
from treegen_addon.core.growth.virtual_tree import grow
from treegen_addon.formats.presets import load_preset

SEEDS = (1, 2, 3)
# A wall 1.0-1.6 m from the trunk, on +X (side +1) or on -X (side -1): averaging both sides
# takes out a tree's own lean, so alone the open side carries half of it.
WALLS = {+1: box((1.0, -15.0, -1.0), (1.6, 15.0, 25.0)),
         -1: box((-1.6, -15.0, -1.0), (-1.0, 15.0, 25.0))}


def _oak(**changes):
    return load_preset("oak").replace(light=True, **changes)


def _wood_on_side(model, side) -> tuple[float, float]:
    """(branch length whose segment's middle lies on the side away from the wall at
    ``side``, all branch length), from the nodes' own lengths."""
    n = model.nodes
    wood = (n.type != FROND) & (n.parent >= 0)
    length = n.dimensions[wood, 2]
    middle = n.position[wood, 0] + n.direction[wood, 0] * length / 2.0
    return float(length[middle * side < 0.0].sum()), float(length.sum())


def test_vigour_needs_light():
    p = TreeGrowthProperties()
    assert not p.light_vigour
    plain = build_tree(p)
    alone = build_tree(p.replace(light_vigour=True))     # without light: the chapter's tree
    assert alone.mesh.positions.tobytes() == plain.mesh.positions.tobytes()
    lit = build_tree(p.replace(light=True))
    vigorous = build_tree(p.replace(light=True, light_vigour=True))
    assert vigorous.nodes.dimensions.tobytes() != lit.nodes.dimensions.tobytes()


def test_beside_a_wall_the_open_side_carries_most_of_the_wood():
    shares = {}
    for vigour in (False, True):
        open_wood = total = 0.0
        for seed in SEEDS:
            for side, wall in WALLS.items():
                o, t = _wood_on_side(build_tree(_oak(seed=seed, light_vigour=vigour),
                                                obstacles=wall), side)
                open_wood, total = open_wood + o, total + t
        shares[vigour] = open_wood / total
    assert shares[True] >= 0.7
    assert shares[True] > shares[False] + 0.05     # vigour, not only the cut, moves it


def _form(model):
    """(height, crown base: the 10th percentile of leaf heights, width / height)."""
    pos = model.nodes.position
    height = float(pos[:, 2].max())
    base = float(np.percentile(pos[model.nodes.type == FROND, 2], 10))
    width = float(np.ptp(pos[:, 0]) + np.ptp(pos[:, 1])) / 2.0
    return np.array([height, base, width / height])


def test_a_grove_grows_taller_and_narrower_than_its_trees_alone():
    p = _oak(seed=1, light_vigour=True, grove_columns=3, grove_rows=3, grove_spacing=3.0)
    grove = build_grove(p)
    together = np.mean([_form(m) for m, _ in grove], axis=0)
    alone = np.mean([_form(build_tree(p.replace(grove_columns=1, grove_rows=1,
                                                seed=m.params.seed))) for m, _ in grove], axis=0)
    assert together[0] > alone[0]        # taller
    assert together[1] > alone[1]        # a higher crown base
    assert together[2] < alone[2]        # narrower for its height


def test_vigour_is_deterministic():
    p = _oak(seed=2, light_vigour=True)
    a, b = build_tree(p, obstacles=WALLS[1]), build_tree(p, obstacles=WALLS[1])
    for x, y in ((a.nodes.position, b.nodes.position), (a.nodes.dimensions, b.nodes.dimensions),
                 (a.mesh.positions, b.mesh.positions)):
        assert x.tobytes() == y.tobytes()


# --- under a taller neighbour ----------------------------------------------------------------

# The neighbour: an oak grown 1.6 times as large (root_dimensions: its segments and radii),
# from another seed, its trunk 6 m from the oak's (inside the oak's crown radius), once on
# +X and once on -X; grown together with the oak in one stand (core.growth.surroundings).
NEIGHBOUR_SCALE, NEIGHBOUR_DISTANCE = 1.6, 6.0


def _grown(p):
    p.validate()
    used = dataclasses.replace(p.single_precision(), seed=p.seed)
    return Placed(used, grow(used, used.seed)[0])


def _crown_centre(p, neighbour_side=None) -> float:
    """The oak's crown centre (the mean X of its leaves) as a share of its crown width (the
    leaves' extent in X), grown alone or beside the taller neighbour on ``neighbour_side``."""
    stand = [_grown(p)]
    if neighbour_side is not None:
        big = _grown(p.replace(seed=p.seed + 100, root_dimensions=tuple(
            NEIGHBOUR_SCALE * v for v in p.root_dimensions)))
        stand.append(Placed(big.params, big.nodes, (neighbour_side * NEIGHBOUR_DISTANCE, 0, 0)))
    nodes = settle(stand)[0][0][0]
    x = nodes.position[nodes.type == FROND, 0]
    return float(x.mean() / np.ptp(x))


def _leans(**changes) -> list[tuple[float, float, list]]:
    """Per seed: (the crown's lean toward the open side with the neighbour, averaged over
    the neighbour on either side, which takes out the oak's own lean; the crown centre
    alone; the lean toward the open side against the oak alone, per side)."""
    out = []
    for seed in SEEDS:
        p = _oak(seed=seed, light_vigour=True, **changes)
        alone = _crown_centre(p)
        beside = {side: _crown_centre(p, side) for side in (+1, -1)}
        away = [-side * (c - alone) for side, c in beside.items()]
        out.append((sum(-side * c for side, c in beside.items()) / 2.0, alone, away))
    return out


def test_under_a_taller_neighbour_the_crown_leans_away_from_it():
    leans = _leans()
    for lean, alone, away in leans:
        assert lean >= 0.10                  # issue 32: by at least 10 % of the crown width
        assert min(away) > 0.0               # and the neighbour never draws the crown in
    # A lone oak's crown is off its trunk by chance (seed 1: 11 % of its width), less than
    # the neighbour moves it, on average over the seeds.
    assert np.mean([abs(x[1]) for x in leans]) < 0.6 * np.mean([x[0] for x in leans])
    # The diffuse sky does it: with the light from straight above alone the lean is less.
    above = _leans(light_diffuse=0.0, light_diffuse_tropism=0.0)
    assert np.mean([x[0] for x in leans]) > np.mean([x[0] for x in above]) + 0.05


def test_the_diffuse_sky_is_hidden_by_what_stands_beside_a_bud():
    assert SKY_WEIGHTS.sum() == pytest.approx(1.0)
    assert (SKY_DIRECTIONS[:, 2] > 0.0).all()                   # the sky is above
    grid = ShadeGrid((-5.0, -5.0, 0.0), (5.0, 5.0, 10.0), 0.5, 8, 0.01, 1.4)
    grid.enable_sky(1.0, 12.0)
    bud = np.array([[0.0, 0.0, 2.0]])
    light, push = grid.sky(bud)
    assert light[0] == pytest.approx(1.0) and not push.any()    # open sky: no turn
    # A screen of leaves 3 m away on +X, up to 10 m: it hides the low sky on that side.
    y, z = np.meshgrid(np.arange(-4.0, 4.01, 0.5), np.arange(0.25, 10.0, 0.5))
    grid.cast(np.stack([np.full(y.size, 3.1), y.ravel(), z.ravel()], axis=1))
    light, push = grid.sky(bud)
    assert 0.5 < light[0] < 0.9
    assert push[0, 0] < -0.1 and abs(push[0, 1]) < 1e-9 and push[0, 2] == 0.0   # turn to -X


def test_the_diffuse_sky_changes_nothing_without_light_vigour():
    p = _oak(seed=1)
    plain = build_tree(p, obstacles=WALLS[1])
    other = build_tree(p.replace(light_diffuse=0.3, light_diffuse_opacity=0.2,
                                 light_diffuse_tropism=9.0), obstacles=WALLS[1])
    for x, y in ((plain.nodes.position, other.nodes.position),
                 (plain.mesh.positions, other.mesh.positions)):
        assert x.tobytes() == y.tobytes()


# --- the allocation itself ------------------------------------------------------------------

def _split():
    """A root (0) with a continuation (1) and a new branch (2), each carrying one bud:
    1 -> 3 (continuation), 2 -> 4 (continuation)."""
    parent = np.array([-1, 0, 0, 1, 2])
    types = np.array([BEGIN, SEGMENT, BEGIN, SEGMENT, SEGMENT], dtype=np.int8)
    return parent, types


@pytest.mark.parametrize("apical", [0.3, 0.5, 0.8])
def test_the_allocation_follows_the_light_and_keeps_the_total(apical):
    parent, types = _split()
    v = Vigour(parent, types, apical)
    buds = np.array([3, 4])
    assert v.allocate(buds, np.array([0.7, 0.7])).tolist() == [1.0, 1.0]   # even light
    f = v.allocate(buds, np.array([1.0, 0.5]))          # the new branch in half the light
    assert f[0] > 1.0 > f[1]
    # What the split hands on is what it had: the weighted shares sum to the whole.
    assert apical * f[0] + (1.0 - apical) * f[1] == pytest.approx(1.0)
    assert v.allocate(buds, np.array([0.0, 0.0])).tolist() == [0.0, 0.0]  # all dark


def test_more_apical_control_leaves_the_main_axis_more_of_its_share():
    parent, types = _split()
    light = np.array([0.5, 1.0])                        # the main axis in the shade
    main = [Vigour(parent, types, a).allocate(np.array([3, 4]), light)[0] for a in (0.3, 0.8)]
    assert main[1] > main[0]


# --- no stray low fronds ----------------------------------------------------------------------

def _bare_trunk_fronds(model) -> int:
    n = model.nodes
    starts = (n.type == BEGIN) & (n.parent >= 0)
    base = n.position[starts, 2].min()
    return int(((n.type == FROND) & (n.order == 0) & (n.position[:, 2] < base)).sum())


def test_shade_sheds_the_fronds_of_a_bare_trunk_in_a_grove():
    # The spruce with fronds all along its trunk (the preset keeps them to the branches'
    # tips, frond_tip_iterations): in a grove, those below the lowest limb are shaded off.
    p = load_preset("spruce").replace(seed=1, grove_columns=3, grove_rows=3,
                                      grove_spacing=3.0, frond_tip_iterations=0)
    unlit = build_grove(p)
    assert sum(_bare_trunk_fronds(m) for m, _ in unlit) > 0     # unlit, they have some
    lit = build_grove(p.replace(light=True))
    assert [_bare_trunk_fronds(m) for m, _ in lit] == [0] * 9
    assert sum(m.stats["shed_trunk_fronds"] for m, _ in lit[:1]) > 0


def test_a_palm_keeps_its_crown_of_trunk_fronds_in_light():
    p = load_preset("palm").replace(seed=1)
    lit = build_tree(p.replace(light=True))
    assert (lit.nodes.type == FROND).sum() == (build_tree(p).nodes.type == FROND).sum()
