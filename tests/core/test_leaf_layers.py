"""leaf_layers: how many leaf cards a ray may cross, the Cycles transparent bounces a crown
needs (docstring of core/geometry/leaf_layers.py)."""

import math

import numpy as np

from treegen_addon.core import build_tree
from treegen_addon.core.geometry.leaf_layers import (MAX_LAYERS, MISS, leaf_layers,
                                                     opaque_share)
from treegen_addon.core.model import MeshArrays
from treegen_addon.core.params import TreeGrowthProperties


def cards(centres, size=0.2, material=1) -> MeshArrays:
    """One horizontal square card (two triangles) at each centre."""
    centres = np.asarray(centres, np.float32)
    h = size / 2
    corners = np.array([[-h, -h, 0], [h, -h, 0], [h, h, 0], [-h, h, 0]], np.float32)
    positions = (centres[:, None, :] + corners[None]).reshape(-1, 3)
    quads = np.arange(len(centres))[:, None] * 4
    triangles = np.concatenate([quads + [0, 1, 2], quads + [0, 2, 3]]).astype(np.int32)
    n = len(triangles)
    empty = np.zeros(0, np.int32)
    return MeshArrays(positions=positions, triangles=triangles,
                      corner_uv=np.zeros((n * 3, 2), np.float32),
                      material_index=np.full(n, material, np.int32),
                      smooth=np.zeros(n, bool), vertex_bone=np.zeros(len(positions), np.int32),
                      vertex_node=np.zeros(len(positions), np.int32),
                      branch_vertex_range=empty.reshape(0, 2),
                      branch_face_range=empty.reshape(0, 2))


def test_no_leaves_need_no_bounces():
    assert leaf_layers(cards([[0, 0, 0]], material=0)) == 0


def layers(n: int) -> MeshArrays:
    """``n`` layers 5 cm apart, each a 10 x 10 tiling of 20 cm cards: a ray straight down
    through the block crosses every layer."""
    grid = [(0.2 * i, 0.2 * j) for i in range(10) for j in range(10)]
    return cards([[x, y, 0.05 * k] for k in range(n) for x, y in grid])


def test_the_more_layers_of_cards_the_more_bounces():
    counts = [leaf_layers(layers(n)) for n in (4, 16, 64)]
    assert counts[0] < counts[1] < counts[2]
    # cards at random orientations are crossed half as often as these, face on: at least
    # that many, with the margin of a Poisson count on top
    assert all(c >= n / 2 + 3 * math.sqrt(n / 2) for c, n in zip(counts, (4, 16, 64)))


def test_cards_side_by_side_need_few_bounces():
    spread = leaf_layers(cards([[0.5 * i, 0.0, 0.0] for i in range(40)]))
    assert spread < 10 < leaf_layers(layers(16))


def test_opaque_cards_bound_the_count():
    block = layers(1000)
    assert leaf_layers(block) == MAX_LAYERS          # a thousand layers: capped
    assert leaf_layers(block, 0.5) == math.ceil(math.log(MISS) / math.log(0.5))
    assert leaf_layers(block, 1.0) == 0


def test_opaque_share_counts_what_the_cutoff_keeps():
    alpha = np.array([[0.0, 0.5], [0.7, 1.0]])
    assert opaque_share(alpha, 0.6) == 0.5


def test_the_chapter_tree_needs_more_than_blenders_default():
    model = build_tree(TreeGrowthProperties())
    needed = leaf_layers(model.mesh, 0.43)      # the broad card keeps 43 % of its pixels
    assert 8 < needed < MAX_LAYERS
