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


# Parameters that change only the animation clips (the Wind section: a tree regrown after a
# change of these alone has the same nodes, bones and meshes), and those that change only
# the materials (not leaf_kind or leaf_image: a cut-out card's outline follows them).
CLIP_FIELDS = frozenset(f.name for f in dataclasses.fields(TreeGrowthProperties)
                        if f.metadata.get("section") == "Wind")
MATERIAL_FIELDS = frozenset({"bark_kind", "leaf_tint", "leaf_color", "bark_image"})


def regrow_tree(previous: TreeModel | None, params: TreeGrowthProperties,
                obstacles=None) -> tuple[TreeModel, frozenset | None]:
    """``build_tree(params, obstacles)`` for a tree last grown as ``previous``, taking from
    it what the change cannot have altered. Returns (model, changed): ``changed`` the names
    of the parameters that differ from ``previous``'s when they are all CLIP_FIELDS or
    MATERIAL_FIELDS - the model then shares ``previous``'s nodes, bones and meshes, with
    its clips built anew - else None (a full build: no previous model, other parameters
    changed, or obstacles that shape the tree). Either way the model equals a fresh
    build's, bit for bit; the caller rewrites only what ``changed`` touches."""
    params.validate()
    if previous is None or affects(params, obstacles):
        return build_tree(params, obstacles), None
    started = time.perf_counter()
    used = dataclasses.replace(params.single_precision(), seed=params.resolved_seed())
    changed = frozenset(f.name for f in dataclasses.fields(used)
                        if getattr(used, f.name) != getattr(previous.params, f.name))
    if not changed <= CLIP_FIELDS | MATERIAL_FIELDS:
        return build_tree(params, obstacles), None
    clips = (build_clips(previous.bones, previous.nodes, used) if changed & CLIP_FIELDS
             else previous.clips)
    wind = next((clip for clip in clips if isinstance(clip, WindKeys)), None)
    stats = {**previous.stats, "core_seconds": time.perf_counter() - started}
    return dataclasses.replace(previous, params=used, clips=clips, wind=wind,
                               stats=stats), changed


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
