"""The chapter's frond size, read both by the shading of a grown tree (``surroundings``)
and by its mesh (``geometry.mesh``): a frond's half widths and height lie between
Frond_Min_Size and Frond_Max_Size by its radii relative to the first root's."""

from __future__ import annotations

import numpy as np

from ..model import Nodes
from ..params import TreeGrowthProperties


def frond_sizes(nodes: Nodes, uids: np.ndarray, p: TreeGrowthProperties) -> np.ndarray:
    """(n, 3) half widths fX, fY and height fZ: Frond_Min_Size..Frond_Max_Size by the
    frond's radii relative to the first root's (fZ by the mean of the two ratios)."""
    root = nodes.dimensions[0]
    rx = nodes.dimensions[uids, 0] / root[0]
    ry = nodes.dimensions[uids, 1] / root[1]
    lo, hi = np.array(p.frond_min_size), np.array(p.frond_max_size)
    scale = np.stack([rx, ry, (rx + ry) / 2.0], axis=1)
    return lo + (hi - lo) * scale
