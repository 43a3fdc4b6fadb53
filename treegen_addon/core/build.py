"""build_tree: parameters -> a complete tree model (growth, skeleton, mesh, animation clips)."""

from __future__ import annotations

import dataclasses
import time

from .geometry.lod import build_lods
from .geometry.mesh import build_mesh
from .geometry.skeleton import build_skeleton
from .geometry.skin import with_smooth_joints
from .growth.obstacles import Obstacles
from .growth.surroundings import Placed, affects, settle
from .growth.virtual_tree import grow
from .model import FROND, TreeModel, WindKeys
from .motion.clips import build_clips
from .motion.vertex_wind import with_vertex_wind
from .params import TreeGrowthProperties


def build_tree(params: TreeGrowthProperties, obstacles=None) -> TreeModel:
    """Validate, then grow and build. Raises ParameterError or TreeTooLargeError.
    ``obstacles``: triangles (T, 3, 3) in tree space the tree grows around, or None.

    A seed of 0 is resolved from the clock; ``model.params.seed`` and ``stats['seed']`` hold
    the seed actually used, so the same tree can be grown again."""
    params.validate()
    started = time.perf_counter()
    seed = params.resolved_seed()
    used = dataclasses.replace(params.single_precision(), seed=seed)
    nodes, branches = grow(used, seed)
    extra = {}
    if affects(used, obstacles):
        grown, extra = settle([Placed(used, nodes)], obstacles)
        nodes, branches = grown[0]
    return finish_tree(used, nodes, branches, started, extra, obstacles)


def finish_tree(used: TreeGrowthProperties, nodes, branches, started: float,
                extra: dict | None = None, obstacles=None,
                place=(0.0, 0.0, 0.0)) -> TreeModel:
    """Skeleton, mesh, levels of detail and wind of grown nodes. ``obstacles``: triangles
    (T, 3, 3) in tree space the mesh is kept out of, or None; ``place``: where the tree
    stands in the world (a grove's trees stand apart, and a gust reaches each in turn)."""
    seed = used.seed
    clear = Obstacles(obstacles) if obstacles is not None and len(obstacles) else None
    bones, governing = build_skeleton(nodes, used.bone_resolution, used.max_bones)
    mesh = build_mesh(nodes, governing, used, len(branches.begin), obstacles=clear)
    lods = (build_lods(nodes, governing, used, len(branches.begin), mesh, clear)
            if used.lod else [])
    if used.shader_wind:
        with_vertex_wind([mesh] + lods, nodes, used.max_iteration_count)
    if used.smooth_joints > 0:
        with_smooth_joints([mesh] + lods, nodes, bones, governing, used.smooth_joints)
    clips = build_clips(bones, nodes, used, place)
    wind = next((clip for clip in clips if isinstance(clip, WindKeys)), None)
    stats = {
        "nodes": len(nodes),
        "branches": len(branches.begin),
        "bones": len(bones),
        "fronds": int((nodes.type == FROND).sum()),
        "vertices": mesh.vertex_count,
        "triangles": mesh.triangle_count,
        "triangles_per_lod": [mesh.triangle_count] + [m.triangle_count for m in lods],
        "seed": seed,
        **(extra or {}),
        "core_seconds": time.perf_counter() - started,
    }
    return TreeModel(params=used, nodes=nodes, branches=branches, bones=bones, mesh=mesh,
                     lods=lods, wind=wind, clips=clips, stats=stats)
