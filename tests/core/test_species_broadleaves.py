"""Every broadleaf preset reads as its species: the traits of the species card
(../shared/notes/species.md, docs/species.md) measured on the grown trees (seeds 1-3, the
median of each trait; tests/helpers/traits.py says how each is measured) and held to the
card's ranges. The conifers are in test_species_conifers.py."""

import numpy as np
import pytest

from tests.helpers import traits
from treegen_addon.core import build_tree
from treegen_addon.formats import presets

# preset -> {trait: (lo, hi)}: the card's ranges (W/H, where the crown starts as a share of
# the height, ...); "est." rows of the card are estimates, the others have a source.
RANGES = {
    # broad dome, strands of leaves falling to near the ground, plumb
    "weeping_willow": {"wh": (1.0, 1.3), "crown_base": (0.0, 0.15),
                       "hanging_share": (0.6, 1.0), "strand_verticality": (0.9, 1.0)},
    # Japanese maple: a low dome wider than tall, foliage from low down
    "maple": {"wh": (0.8, 1.3), "crown_base": (0.05, 0.2)},
    # open-grown oak: wider than tall, a short bole
    "oak": {"wh": (0.9, 1.3), "crown_base": (0.1, 0.25)},
    # generic broadleaf (est.): ovoid, widest about mid-height
    "broadleaf": {"wh": (0.6, 0.9), "crown_base": (0.2, 0.4), "widest_at": (0.4, 0.6)},
    "cherry_blossom": {"wh": (0.9, 1.4), "crown_base": (0.1, 0.3)},
    # silver birch: slender, crown from a third of the height, twigs hanging
    "birch": {"wh": (0.25, 0.5), "crown_base": (0.3, 0.5), "drooping_share": (0.6, 1.0)},
    "aspen": {"wh": (0.4, 0.75), "crown_base": (0.3, 0.6), "drooping_share": (0.0, 0.5)},
    # Lombardy poplar: a column leafy from near the ground
    "poplar": {"wh": (0.15, 0.25), "crown_base": (0.0, 0.15)},
    # weeping beech: a tent wider than tall, its foliage hanging in curtains to the ground
    "weeping": {"wh": (1.0, 1.5), "crown_base": (0.0, 0.1), "hanging_share": (0.55, 1.0)},
    # bush (est.): a low dense dome, foliage to the ground, 0.5-2.5 m
    "bush": {"wh": (1.0, 1.6), "crown_base": (0.0, 0.1), "height": (0.5, 2.5)},
    # shrub (est.): an upright vase, 1.5-5 m
    "shrub": {"wh": (0.6, 1.0), "crown_base": (0.05, 0.25), "height": (1.5, 5.0)},
    # coconut palm: fronds in the top 10-30 %
    "palm": {"crown_base": (0.7, 0.9)},
}
# Trunks that vanish into their limbs (no leader to the top) and trunks that lead to it.
NO_LEADER = ("oak", "maple", "cherry_blossom", "broadleaf", "weeping")
LEADER = ("birch", "aspen", "poplar")

_measured: dict = {}


def measured(preset_id: str) -> dict:
    if preset_id not in _measured:
        _measured[preset_id] = traits.median_traits(preset_id)
    return _measured[preset_id]


@pytest.mark.parametrize("preset_id", sorted(RANGES))
def test_the_preset_has_its_species_traits(preset_id):
    m = measured(preset_id)
    assert traits.out_of_range(m, RANGES[preset_id]) == [], \
        "\n".join(t.row() for t in m["each"])


@pytest.mark.parametrize("preset_id", NO_LEADER + LEADER)
def test_the_trunk_leads_to_the_top_or_vanishes_into_the_limbs(preset_id):
    leads = [t.leader_reaches_top for t in measured(preset_id)["each"]]
    assert all(leads) if preset_id in LEADER else not any(leads), leads


def test_bush_and_shrub_are_two_plants():
    """A low dome of many stems against a taller upright vase of a few: the bush is wider
    for its height, the shrub taller and widest near its top."""
    bush, shrub = measured("bush"), measured("shrub")
    assert bush["wh"] > shrub["wh"] + 0.3
    assert shrub["height"] > 1.2 * bush["height"]
    assert shrub["widest_at"] > bush["widest_at"]
    assert bush["stems_at_base"] >= 8 and 3 <= shrub["stems_at_base"] <= 10


def test_oak_and_broadleaf_are_two_trees():
    """The oak wider than tall on a short bole; the broadleaf taller than wide."""
    oak, broadleaf = measured("oak"), measured("broadleaf")
    assert oak["wh"] > broadleaf["wh"] + 0.25
    assert oak["crown_base"] < broadleaf["crown_base"]


def test_the_willow_hangs_its_leaves_on_strands_and_the_beech_in_a_shell():
    """Willow strands are thin twigs falling plumb; the weeping beech's foliage hangs from
    its bowed limbs without strands: its cards themselves hang (a measure without twigs,
    where strand_verticality is 0 by definition)."""
    assert measured("weeping_willow")["strand_verticality"] > 0.9
    assert presets.load_preset("weeping").twig_leaves == 0
    assert measured("weeping")["hanging_share"] >= 0.55


OPEN_CROWNS = ("oak", "maple", "broadleaf", "birch", "aspen", "cherry_blossom")


def test_broadleaf_crowns_show_sky_between_their_clumps_and_the_beech_is_a_shell():
    """Porosity from the side (traits.porosity, a lower bound of what a render shows),
    median of seeds 1-3: every open crown lets sky through (Sapling's presets: 0.05-0.27 in
    renders), the weeping beech's dense shell does not."""
    def median_porosity(preset_id):
        params = presets.load_preset(preset_id)
        return float(np.median([traits.porosity(build_tree(params.replace(seed=s)))
                                for s in (1, 2, 3)]))
    open_ = {p: median_porosity(p) for p in OPEN_CROWNS}
    assert min(open_.values()) >= 0.08, open_
    assert np.median(list(open_.values())) >= 0.12, open_
    beech = median_porosity("weeping")
    assert beech <= 0.06 and beech < min(open_.values()), (beech, open_)


def test_the_birch_is_white_with_a_black_rough_foot():
    """The birch bark's image spans the tree (texture_scale_v 1: V from the root up): its
    foot is black and rougher, the trunk above white."""
    from treegen_addon.core import textures
    assert presets.load_preset("birch").texture_scale_v == 1.0
    surface = textures.bark_surface(128, seed=0, kind="birch")
    luma = surface.color[..., :3].mean(axis=2)        # rows bottom first: row 0 is V = 0
    foot, trunk = luma[:6].mean(), luma[40:90].mean()
    assert trunk > 0.6 and foot < 0.35 * trunk, (foot, trunk)
    assert surface.roughness[:6].mean() > surface.roughness[40:90].mean() + 0.1
