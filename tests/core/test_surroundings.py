"""Trees that grow into their surroundings (issue 21): light and shade, obstacles, groves
and pruning (core/growth/light.py, core/growth/surroundings.py, core/grove.py).

The chapter's tree with everything here off is held by test_chapter_fingerprint.py; these
tests switch the features on and measure what they do, over several seeds."""

from __future__ import annotations

import numpy as np
import pytest

from tests.helpers.surroundings import box, leaf_share, lowest_limb, occupied_cells
from treegen_addon.core import BEGIN, END, TreeGrowthProperties, build_tree
from treegen_addon.core.grove import build_grove, grove_places
from treegen_addon.core.growth.light import MAX_CELLS, ShadeGrid
from treegen_addon.core.params import ParameterError
from treegen_addon.formats.presets import load_preset

SEEDS = (1, 2, 3)


def _arrays(model):
    n = model.nodes
    return [n.position, n.direction, n.right, n.dimensions, n.type, n.parent, model.mesh.positions]


def test_everything_is_off_by_default():
    p = TreeGrowthProperties()
    assert not p.light and p.pruned_branches == "" and p.grove_columns * p.grove_rows == 1
    assert "light_cell_size" not in build_tree(p).stats


@pytest.mark.parametrize("seed", SEEDS)
def test_light_is_deterministic(seed):
    p = load_preset("broadleaf").replace(seed=seed, light=True)
    a, b = build_tree(p), build_tree(p)
    for x, y in zip(_arrays(a), _arrays(b)):
        assert x.tobytes() == y.tobytes()
    assert a.bones.names == b.bones.names


def test_light_changes_a_dense_tree_and_reports_its_grid():
    p = load_preset("maple").replace(seed=1)
    plain, lit = build_tree(p), build_tree(p.replace(light=True))
    assert len(lit.nodes) < len(plain.nodes)     # shaded branches were shed
    assert lit.stats["shed_branches"] > 0
    assert lit.stats["light_grid_bytes"] == lit.stats["light_grid_cells"] * 9
    # Surviving nodes keep their chapter UIDs in the bone names.
    assert set(lit.bones.names) <= {f"Branch_{u}" for u in range(len(plain.nodes))}


def test_grid_memory_is_bounded():
    grid = ShadeGrid((0, 0, 0), (500, 500, 100), 0.01, 8, 0.01, 1.4)
    assert np.prod(grid.shape) <= MAX_CELLS and grid.cell > 0.01


# --- pruning --------------------------------------------------------------------------

@pytest.mark.parametrize("seed", SEEDS)
def test_pruned_bones_are_absent_and_every_other_node_is_as_before(seed):
    p = load_preset("broadleaf").replace(seed=seed)
    full = build_tree(p)
    n = full.nodes
    # One whole branch (a BEGIN bone) and one bone in the middle of another branch.
    begin = int(np.flatnonzero((n.type == BEGIN) & (n.order == 2))[0])
    segment_bones = [int(b[len("Branch_"):]) for b in full.bones.names]
    middle = next(u for u in segment_bones if n.type[u] != BEGIN and n.order[u] == 1)
    cut = build_tree(p.replace(pruned_branches=f"{begin}, {middle}"))
    names = set(cut.bones.names)
    gone = _subtree(n, begin) | (_subtree(n, middle) - {middle})
    assert f"Branch_{begin}" not in names and f"Branch_{middle}" not in names
    assert not any(f"Branch_{u}" in names for u in gone)
    kept_uid = cut.nodes.uid
    assert set(kept_uid.tolist()) == set(range(len(n))) - gone
    for name in ("position", "direction", "right", "dimensions"):
        assert getattr(cut.nodes, name).tobytes() == getattr(n, name)[kept_uid].tobytes()
    same_type = kept_uid != middle
    assert np.array_equal(cut.nodes.type[same_type], n.type[kept_uid][same_type])
    assert cut.nodes.type[kept_uid == middle][0] == END   # the cut ends its branch there
    assert len(cut.bones) == len(full.bones) - len([u for u in segment_bones
                                                      if u in gone or u == middle])


def _subtree(nodes, root) -> set:
    out, stack = set(), [root]
    while stack:
        u = stack.pop()
        out.add(u)
        stack.extend(nodes.children[u])
    return out


def test_pruning_with_light_lets_the_rest_regrow_into_the_gap():
    p = load_preset("maple").replace(seed=2, light=True)
    full = build_tree(p)
    limbs = np.flatnonzero((full.nodes.type == BEGIN) & (full.nodes.order == 1))
    cut = build_tree(p.replace(pruned_branches=",".join(str(int(full.nodes.uid[u]))
                                                        for u in limbs[-6:])))
    # Branches that the pruned ones shaded are no longer shed.
    assert cut.stats["shed_branches"] < full.stats["shed_branches"]


@pytest.mark.parametrize("field, value", [("pruned_branches", "12, x"),
                                          ("grove_positions", "0,0; 3"),
                                          ("grove_positions", "nan,0")])
def test_bad_surroundings_input_names_the_field(field, value):
    with pytest.raises(ParameterError, match=field):
        TreeGrowthProperties(**{field: value}).validate()
    with pytest.raises(ParameterError, match="light_sky_direction"):
        TreeGrowthProperties(light=True, light_sky_weight=1.0,
                             light_sky_direction=(0.0, 0.0, 0.0)).validate()


# --- obstacles --------------------------------------------------------------------------

WALL = box((-1.2, -8.0, 0.0), (-1.0, 8.0, 12.0))   # 1 m from the trunk, on its -X side


@pytest.mark.parametrize("response, share", [("stop", 0.75), ("deflect", 0.45)])
def test_beside_a_wall_the_leaves_are_on_the_open_side(response, share):
    for seed in SEEDS:
        p = load_preset("broadleaf").replace(seed=seed, light=True, obstacle_response=response)
        alone, walled = build_tree(p), build_tree(p, obstacles=WALL)
        assert (walled.nodes.position[:, 0] < -1.0).sum() == 0        # nothing in or past it
        assert leaf_share(walled, lambda x: x[:, 0] > 0.0) >= share
        assert leaf_share(walled, lambda x: x[:, 0] > 0.0) >= leaf_share(alone, lambda x: x[:, 0] > 0.0)


def test_under_a_roof_the_crown_spreads_below_it():
    roof = box((-6.0, -6.0, 6.0), (6.0, 6.0, 6.3))
    for seed in SEEDS:
        p = load_preset("broadleaf").replace(seed=seed, light=True)
        free, roofed = build_tree(p), build_tree(p, obstacles=roof)
        pos = roofed.nodes.position
        under = (np.abs(pos[:, 0]) < 6.0) & (np.abs(pos[:, 1]) < 6.0)
        assert free.nodes.position[:, 2].max() > 6.3                  # it would grow through
        assert pos[under, 2].max() < 6.0                               # nothing in or on it
        assert len(roofed.nodes) > len(free.nodes) / 4                 # a crown, not a stump


# --- groves ---------------------------------------------------------------------------------

def _spruce(**changes):
    return load_preset("spruce").replace(light=True, **changes)


@pytest.mark.parametrize("seed", SEEDS)
def test_in_a_3x3_grove_the_middle_tree_has_a_higher_crown_base(seed):
    grove = build_grove(_spruce(seed=seed, grove_columns=3, grove_rows=3, grove_spacing=3.0))
    middle, place = grove[4]
    assert place == (0.0, 0.0, 0.0) and len(grove) == 9
    alone = build_tree(_spruce(seed=middle.params.seed))
    assert lowest_limb(middle) > lowest_limb(alone) + 2.0


def test_two_trees_grown_together_overlap_far_less():
    together, alone = 0, 0
    for seed in SEEDS:
        pair = build_grove(_spruce(seed=seed, grove_columns=2, grove_spacing=3.0))
        single = [build_tree(_spruce(seed=m.params.seed)) for m, _ in pair]
        together += len(occupied_cells(pair[0][0], pair[0][1])
                        & occupied_cells(pair[1][0], pair[1][1]))
        alone += len(occupied_cells(single[0], pair[0][1]) & occupied_cells(single[1], pair[1][1]))
    assert together * 2.5 <= alone


def test_grove_places_and_seeds():
    p = TreeGrowthProperties(seed=7, grove_columns=3, grove_rows=2, grove_spacing=4.0,
                             grove_jitter=0.5)
    places = grove_places(p)
    assert len(places) == 6 and places == grove_places(p)
    grid = [((c - 1) * 4.0, (r - 0.5) * 4.0) for r in range(2) for c in range(3)]
    assert all(abs(x - gx) <= 0.5 and abs(y - gy) <= 0.5 for (x, y, _), (gx, gy) in zip(places, grid))
    assert grove_places(p.replace(grove_positions="0,0; 3,1.5")) == [(0.0, 0.0, 0.0), (3.0, 1.5, 0.0)]
    trees = build_grove(p.replace(grove_columns=2, grove_rows=1))
    assert [m.params.seed for m, _ in trees] == [7, 8]


# --- the same on every Blender line --------------------------------------------------------

CROSS_VERSION = r"""
import hashlib, bpy
from tests.helpers.lines import print_digest
from tests.helpers.surroundings import box
from treegen_addon.core import build_tree
from treegen_addon.core.grove import build_grove
from treegen_addon.formats.presets import load_preset
h = hashlib.sha256()
p = load_preset("broadleaf").replace(seed=4, light=True, light_sky_weight=0.3,
                                     light_sky_direction=(0.5, 0.0, 1.0), pruned_branches="40")
models = [build_tree(p, obstacles=box((-1.2, -8, 0), (-1.0, 8, 12)))]
models += [m for m, _ in build_grove(load_preset("spruce").replace(
    seed=2, light=True, grove_columns=2, grove_rows=2, grove_jitter=0.7))]
models.append(build_tree(load_preset("oak").replace(seed=2, light=True, light_vigour=True),
                         obstacles=box((1.0, -15, -1), (1.6, 15, 25))))
models += [m for m, _ in build_grove(load_preset("oak").replace(
    seed=1, light=True, light_vigour=True, grove_positions="0,0; 5,1"))]
for m in models:
    for a in (m.nodes.position, m.nodes.direction, m.nodes.right, m.nodes.uid,
              m.bones.matrix, m.mesh.positions, m.wind.quaternions):
        h.update(a.tobytes())
print_digest(h)
"""


def test_surroundings_are_identical_under_every_blender_line():
    from tests.helpers.lines import digests_under_every_line
    digests = digests_under_every_line(CROSS_VERSION)
    assert len(set(digests.values())) == 1, f"surroundings differ between lines: {digests}"


@pytest.mark.parametrize("seed", SEEDS)
def test_edge_trees_of_a_grove_lean_outward(seed):
    grove = build_grove(_spruce(seed=seed, grove_columns=3, grove_rows=3, grove_spacing=3.0))
    for index in (1, 3, 5, 7):                  # the middle of each edge
        model, place = grove[index]
        alone = build_tree(_spruce(seed=model.params.seed))
        outward = np.sign(np.array(place[:2]))
        leaves = lambda m: m.nodes.position[m.nodes.type == 4, :2].mean(axis=0) @ outward
        assert leaves(model) > leaves(alone) + 0.25
