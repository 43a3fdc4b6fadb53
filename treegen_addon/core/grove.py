"""Groves: several trees grown together in one light grid (core/growth/surroundings.py).

The trees stand on a grid of grove_columns x grove_rows places grove_spacing apart, centred
on the origin and each moved by up to grove_jitter (drawn from the seed), or at the
grove_positions given. Tree i grows from seed + i (tree 0 from the seed itself), each its
own tree with its own skeleton and wind; only light, shade and obstacles join them.
"""

from __future__ import annotations

import dataclasses
import random
import time

import numpy as np

from .build import finish_tree
from .growth.surroundings import Placed, settle
from .growth.virtual_tree import grow
from .param_values import _grove_places
from .params import TreeGrowthProperties

SEED_LIMIT = 2**31 - 1


def is_grove(p: TreeGrowthProperties) -> bool:
    return bool(p.grove_positions.strip()) or p.grove_columns * p.grove_rows > 1


def grove_places(p: TreeGrowthProperties) -> list[tuple[float, float, float]]:
    """Where the grove's trees stand (metres, Z = 0), in tree order."""
    if p.grove_positions.strip():
        return [(x, y, 0.0) for x, y in _grove_places(p.grove_positions)]
    rng = random.Random(p.resolved_seed() * 7919 + 1)   # not the growth's generator
    places = []
    for row in range(p.grove_rows):
        for col in range(p.grove_columns):
            x = (col - (p.grove_columns - 1) / 2.0) * p.grove_spacing
            y = (row - (p.grove_rows - 1) / 2.0) * p.grove_spacing
            if p.grove_jitter > 0.0:
                x += (2.0 * rng.random() - 1.0) * p.grove_jitter
                y += (2.0 * rng.random() - 1.0) * p.grove_jitter
            places.append((x, y, 0.0))
    return places


def tree_seed(seed: int, index: int) -> int:
    return (seed - 1 + index) % SEED_LIMIT + 1


def build_grove(params: TreeGrowthProperties, obstacles=None) -> list[tuple]:
    """[(TreeModel, place)] for every tree of the grove. ``obstacles``: triangles (T, 3, 3)
    in world space (the grove's origin), or None."""
    params.validate()
    started = time.perf_counter()
    seed = params.resolved_seed()
    base = dataclasses.replace(params.single_precision(), seed=seed)
    places = grove_places(base)
    members = [dataclasses.replace(base, seed=tree_seed(seed, i)) for i in range(len(places))]
    placed = [Placed(m, grow(m, m.seed)[0], place) for m, place in zip(members, places)]
    grown, stats = settle(placed, obstacles)
    out = []
    for member, (nodes, branches), place in zip(members, grown, places):
        extra = dict(stats, grove_index=len(out), grove_trees=len(places),
                     grove_place=list(place))
        local = None if obstacles is None else np.asarray(obstacles, float) - np.asarray(place)
        out.append((finish_tree(member, nodes, branches, started, extra, local, place), place))
    return out
