"""Shared pieces of the surroundings tests: a box of triangles (the product's own
``box_triangles``), the measurements."""

from __future__ import annotations

import numpy as np

from treegen_addon.core import BEGIN, FROND
from treegen_addon.formats.obstacle_files import box_triangles as box  # noqa: F401


def lowest_limb(model) -> float:
    """Height of the lowest living branch on the trunk (order 1) where it leaves it."""
    n = model.nodes
    limbs = (n.type == BEGIN) & (n.order == 1)
    return float(n.position[limbs, 2].min())


def leaf_share(model, side) -> float:
    """Share of the fronds (by count) where ``side(positions)`` holds."""
    n = model.nodes
    f = n.type == FROND
    return float(side(n.position[f]).mean())


def occupied_cells(model, place, cell=0.5) -> set:
    pos = model.nodes.position + np.asarray(place)
    return set(map(tuple, np.floor(pos / cell).astype(int).tolist()))
