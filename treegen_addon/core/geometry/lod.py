"""Levels of detail: coarser meshes of the same virtual tree, bound to the same bones.

Each level drops what the eye misses first at a distance: ring sides, rings on thin
branches, and fronds; a tree with twigs gets the chapter's cluster cards instead. A level
is made coarser step by step until it has at most half the triangles of the level before
(or nothing more can go).
"""

from __future__ import annotations

import math

from ..model import MeshArrays
from .mesh import Detail, build_mesh

MAX_STEPS = 16
TARGET_RATIO = 0.5


def detail_for(step: int, full_sides: int, root_radius: float) -> Detail:
    """The ``step``-th coarsening: 3/4 of the sides per step (never below 3), rings kept
    every 2^(step/2) segments on branches thinner than half the trunk, fronds every 2^step,
    and twigs (core/geometry/twigs.py) turned back into the cluster cards they replaced."""
    return Detail(
        sides=max(3, int(math.ceil(full_sides * 0.75 ** step))),
        ring_stride=2 ** ((step + 1) // 2),
        thin_radius=root_radius * 0.5,
        frond_stride=2 ** step,
        twigs=False,
    )


def build_lods(nodes, governing, p, n_branches, base: MeshArrays,
               obstacles=None) -> list[MeshArrays]:
    """Levels 1..p.lod (level 0 is ``base``), kept out of ``obstacles`` as it is."""
    levels = []
    previous = base
    step = 0
    full_sides = p.branch_resolution - 1
    root_radius = float(nodes.dimensions[0, 0])
    for _ in range(p.lod):
        while True:
            step += 1
            mesh = build_mesh(nodes, governing, p, n_branches,
                              detail_for(step, full_sides, root_radius), obstacles)
            if mesh.triangle_count <= TARGET_RATIO * previous.triangle_count or step >= MAX_STEPS:
                break
        levels.append(mesh)
        previous = mesh
    return levels
