"""The four conifers read as their species (issue 29): each preset's traits, measured on the
grown tree over seeds 1-3 (``tests/helpers/traits.py``), against the species card
(../shared/notes/species.md, docs/species.md), plus the needles they carry and where.

Ranges are the card's where it gives one (W/H, where the crown starts); the placement
measures (inner share, two-rank flatness, J-shaped limbs, needles near shoot ends) have no
published figure, so each is asserted against a bound that tells the species from its
look-alikes, as the card's "Telling the look-alikes apart" does.
"""

from __future__ import annotations

import numpy as np
import pytest

from tests.helpers import traits
from treegen_addon.core import FROND, build_tree
from treegen_addon.core.textures import leaf_texture
from treegen_addon.formats import presets

CARD = {
    # Scots pine, mature: long bare bole, rounded crown, W/H 0.5-1.0, crown from 0.45-0.65.
    "pine": {"wh": (0.5, 1.0), "crown_base": (0.45, 0.65)},
    # Norway spruce: a cone, W/H 0.5-0.6, foliage to near the ground (open-grown).
    "spruce": {"wh": (0.5, 0.6), "crown_base": (0.0, 0.2)},
    # Fir: a long narrow cone ending in a spike, W/H 0.25-0.4, crown from 0-0.2.
    "fir": {"wh": (0.25, 0.4), "crown_base": (0.0, 0.2)},
    # The Douglas-fir look ("conifer"): a pyramid, W/H 0.35-0.5, crown from 0.1-0.4.
    "conifer": {"wh": (0.35, 0.5), "crown_base": (0.1, 0.4)},
}
NEEDLES = {"pine": "tufts", "spruce": "spruce", "fir": "fir", "conifer": "douglas"}
BARK = {"pine": "scots", "spruce": "plated", "fir": "fir", "conifer": "douglas"}
_medians: dict = {}


def medians(preset_id: str) -> dict:
    if preset_id not in _medians:
        _medians[preset_id] = traits.median_traits(preset_id)
    return _medians[preset_id]


@pytest.mark.parametrize("preset_id", sorted(CARD))
def test_each_conifer_has_its_cards_crown(preset_id):
    m = medians(preset_id)
    assert traits.out_of_range(m, CARD[preset_id]) == [], [t.row() for t in m["each"]]


@pytest.mark.parametrize("preset_id", ["spruce", "fir", "conifer"])
def test_spruce_fir_and_douglas_keep_a_leader_to_the_tip_and_are_widest_low(preset_id):
    for t in medians(preset_id)["each"]:
        assert t.leader_reaches_top, t.row()
        assert t.widest_at < 0.4, t.row()


@pytest.mark.parametrize("preset_id", sorted(CARD))
def test_each_conifer_wears_its_own_needles_and_bark(preset_id):
    params = presets.load_preset(preset_id)
    assert params.leaf_kind == NEEDLES[preset_id]
    assert params.bark_kind == BARK[preset_id]


def test_needle_cards_are_made_of_needles():
    """A needle card is mostly thin strokes: few of its opaque pixels lie deep inside
    opaque areas (a broad leaf's do), measured on the material's 512 px image as opaque
    pixels whose 5x5 neighbourhood is all opaque; fewer than on the old ``pine`` brush,
    whose dense rows read as one lobed leaf in a close render (issue 29)."""
    def solid_share(kind):
        opaque = leaf_texture(kind, 512)[..., 3] > 0.5
        deep = np.ones_like(opaque)
        for dy in range(-2, 3):
            for dx in range(-2, 3):
                deep &= np.roll(np.roll(opaque, dy, 0), dx, 1)
        return deep.sum() / opaque.sum()
    broad, old_brush = solid_share("broad"), solid_share("pine")
    for kind in set(NEEDLES.values()):
        assert solid_share(kind) < min(0.5 * broad, 0.6 * old_brush), kind


def test_pine_needles_sit_in_tufts_at_the_shoot_ends_and_leave_the_inner_crown_bare():
    pine, spruce = medians("pine"), medians("spruce")
    params = presets.load_preset("pine")
    years = params.frond_tip_iterations
    assert 2 <= years <= 4                 # the last 2-4 years of each shoot
    for seed in (1, 2, 3):
        n = build_tree(params.replace(seed=seed)).nodes
        wood = n.type != FROND
        last = np.full(int(n.branch.max()) + 1, -1)
        np.maximum.at(last, n.branch[wood], n.iteration[wood])
        on = n.parent[n.type == FROND]
        # Every frond is on its branch's last years (budgets and the bone budget included).
        assert (last[n.branch[on]] - n.iteration[on] <= years).all()
    assert pine["inner_share"] < spruce["inner_share"] - 0.05, (pine["inner_share"],
                                                                spruce["inner_share"])


def test_spruce_and_douglas_carry_needles_along_the_whole_branch():
    """More of their fronds sit further back from the shoot ends than a pine's (their
    trunks keep needles only on the young leader: frond_tip_iterations is longer than any
    of their branches, so it bares only the trunk between the whorls)."""
    pine = medians("pine")["near_end_share"]
    for preset_id in ("spruce", "conifer"):
        m = medians(preset_id)
        assert m["near_end_share"] < pine - 0.1, (preset_id, m["near_end_share"], pine)


def test_spruce_branchlets_hang_in_curtains():
    assert presets.load_preset("spruce").leaf_orientation == "hanging"
    assert medians("spruce")["flat_share"] < 0.1


def test_fir_sprays_lie_flat_in_two_ranks():
    fir = medians("fir")["flat_share"]
    assert presets.load_preset("fir").leaf_orientation == "upward"
    assert fir > 0.4
    assert fir > medians("spruce")["flat_share"] + 0.3


def test_douglas_limbs_are_j_shaped_and_the_others_are_not():
    assert medians("conifer")["j_share"] > 0.5
    for preset_id in ("spruce", "fir"):
        assert medians(preset_id)["j_share"] < 0.2, preset_id


@pytest.mark.parametrize("preset_id", sorted(CARD))
def test_each_conifer_stays_within_its_budgets(preset_id):
    for seed in (1, 2, 3):
        model = build_tree(presets.load_preset(preset_id).replace(seed=seed))
        assert model.stats["bones"] <= 400
        assert len(model.mesh.triangles) < 60_000
