"""Nothing grows through an obstacle (issue 32): no bark vertex and at most 1 % of the leaf
vertices of the built mesh lie inside or beyond an obstacle, for every built-in preset,
beside a wall and under a roof, with every obstacle_response (core/growth/obstacles.py,
core/geometry/clearance.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tests.helpers.surroundings import box
from treegen_addon.core import build_tree
from treegen_addon.core.geometry import clearance
from treegen_addon.core.geometry.mesh import FrondBlocks
from treegen_addon.core.grove import build_grove
from treegen_addon.core.growth.obstacles import Obstacles
from treegen_addon.core.params import OBSTACLE_RESPONSES
from treegen_addon.formats.presets import load_preset

PRESETS = sorted(p.stem for p in (Path(__file__).resolve().parents[2] / "treegen_addon"
                                  / "presets").glob("*.json"))
# (triangles, axis, face): the obstacle, and the coordinate beyond which a vertex is in or
# past it. The wall stands 1.0-1.6 m from the trunk on +X (the issue's); the roof 5 m up.
# Both reach well past every preset's crown, so nothing can grow around them.
SURROUNDINGS = {
    "wall": (box((1.0, -15.0, -1.0), (1.6, 15.0, 25.0)), 0, 1.0),
    "roof": (box((-15.0, -15.0, 5.0), (15.0, 15.0, 5.5)), 2, 5.0),
}


def _beyond(model, axis, face, offset=0.0):
    """(bark vertices, leaf vertices) at or past ``face`` along ``axis``, and the leaf
    vertex count."""
    mesh = model.mesh
    leaf = np.zeros(mesh.vertex_count, bool)
    leaf[mesh.triangles[mesh.material_index == 1].ravel()] = True
    past = mesh.positions[:, axis].astype(np.float64) + offset >= face
    return int((past & ~leaf).sum()), int((past & leaf).sum()), int(leaf.sum())


@pytest.mark.parametrize("where", sorted(SURROUNDINGS))
@pytest.mark.parametrize("response", OBSTACLE_RESPONSES)
@pytest.mark.parametrize("preset", PRESETS)
def test_no_preset_grows_through_a_wall_or_a_roof(preset, response, where):
    tris, axis, face = SURROUNDINGS[where]
    p = load_preset(preset).replace(seed=1, obstacle_response=response)
    model = build_tree(p, obstacles=tris)
    bark, leaves, leaf_total = _beyond(model, axis, face)
    assert bark == 0, f"{preset}: {bark} bark vertices in or past the {where}"
    assert leaves <= 0.01 * leaf_total, f"{preset}: {leaves} of {leaf_total} leaf vertices"


def test_the_measure_sees_a_tree_that_would_cross():
    """Without the obstacle the same trees reach past both faces (so the test above asks
    something of every mode)."""
    p = load_preset("oak").replace(seed=1)
    free = build_tree(p)
    for _, axis, face in SURROUNDINGS.values():
        bark, leaves, _ = _beyond(free, axis, face)
        assert bark > 0 and leaves > 0


def test_with_light_and_levels_of_detail_nothing_crosses_either():
    tris, axis, face = SURROUNDINGS["wall"]
    for light_vigour in (False, True):
        p = load_preset("weeping_willow").replace(seed=1, light=True, lod=2,
                                                  light_vigour=light_vigour)
        model = build_tree(p, obstacles=tris)
        assert len(model.lods) == 2
        for level in [model] + [type("Level", (), {"mesh": m}) for m in model.lods]:
            bark, leaves, total = _beyond(level, axis, face)
            assert bark == 0 and leaves <= 0.01 * total


def test_a_grove_beside_a_wall_stays_out_of_it():
    tris, axis, face = SURROUNDINGS["wall"]
    p = load_preset("oak").replace(seed=2, grove_columns=2, grove_spacing=3.0, light=True)
    moved = box((2.5, -15.0, -1.0), (3.1, 15.0, 25.0))    # 1 m beside the tree at x = +1.5
    for model, place in build_grove(p, obstacles=moved):
        bark, leaves, total = _beyond(model, 0, 2.5, offset=place[0])
        assert bark == 0 and leaves <= 0.01 * total


def test_an_obstacle_out_of_reach_changes_no_vertex():
    far = box((40.0, -1.0, 0.0), (41.0, 1.0, 2.0))
    for preset in ("lab_tree", "oak"):     # the chapter's cards, and twigs
        p = load_preset(preset).replace(seed=1)
        alone, beside = build_tree(p), build_tree(p, obstacles=far)
        assert beside.mesh.positions.tobytes() == alone.mesh.positions.tobytes()
        assert beside.mesh.triangles.tobytes() == alone.mesh.triangles.tobytes()


# --- the pieces ---------------------------------------------------------------------------

def test_first_hit_is_where_a_segment_meets_a_face():
    wall = Obstacles(box((1.0, -1.0, -1.0), (2.0, 1.0, 1.0)))
    starts = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 5.0, 0.0], [1.5, 0.0, 0.0]])
    ends = np.array([[4.0, 0.0, 0.0], [0.5, 0.0, 0.0], [4.0, 5.0, 0.0], [1.5, 0.0, 0.5]])
    t = wall.first_hit(starts, ends)
    assert t[0] == 0.25                      # the near face, a quarter of the way
    assert t[1] > 1.0 and t[2] > 1.0         # short of it; beside it
    assert t[3] > 1.0                        # inside, not reaching a face
    assert wall.crosses(starts, ends).tolist() == [True, False, False, False]
    assert wall.moved((-1.0, 0.0, 0.0)).first_hit(starts[:1], ends[:1])[0] == 0.5


def _fronds(reach):
    """Two fronds at the origin whose blocks reach ``reach`` metres along +X."""
    positions = np.zeros((2, 4, 3))
    positions[:, :, 0] = np.linspace(0.0, 1.0, 4)[None, :] * np.array(reach)[:, None]
    return FrondBlocks(np.array([0, 1]), positions, np.zeros((2, 3), np.int32),
                       np.zeros((1, 2, 3, 2), np.float32), np.zeros(2, bool))


class _AtOrigin:
    position = np.zeros((2, 3))


@pytest.mark.parametrize("response", OBSTACLE_RESPONSES)
def test_a_frond_that_would_cross_is_shrunk_or_dropped(response):
    wall = Obstacles(box((1.0, -1.0, -1.0), (2.0, 1.0, 1.0)))
    kept = clearance.fit_fronds(_fronds([2.0, 0.5]), _AtOrigin, wall, response)
    if response == "stop":
        assert kept.uids.tolist() == [1]                       # the crossing one dropped
    else:
        assert kept.uids.tolist() == [0, 1]
        assert kept.positions[0, :, 0].max() == pytest.approx(clearance.CLEARANCE)
    assert kept.positions[-1, :, 0].max() == 0.5               # the free one as it was
    # So far past the face that shrinking would leave too little: dropped in both modes.
    too_far = 2.0 * clearance.CLEARANCE / clearance.MIN_FROND_SCALE
    far = clearance.fit_fronds(_fronds([too_far, 0.5]), _AtOrigin, wall, response)
    assert far.uids.tolist() == [1]
