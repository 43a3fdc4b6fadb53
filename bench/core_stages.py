"""The numpy core, no Blender data: the four stages called directly one after the other as
``core.build.build_tree`` chains them, ``core_grow``, ``core_skeleton``, ``core_mesh``,
``core_wind``, and their sum ``core_total``. A workload grown in light and shade (W-light)
also has ``core_light``, the light pass (``core.growth.surroundings``) between growth and
skeleton, inside ``core_total``.

``core_colliders``: the collision capsules at their default radius and count
(``core.geometry.colliders.tree_capsules``); off by default, so not part of ``core_total``.
"""

from __future__ import annotations

import dataclasses
import inspect
import types

from common import perf

from treegen_addon.core.geometry import colliders, mesh as core_mesh, skeleton
from treegen_addon.core.growth import surroundings, virtual_tree as growth
from treegen_addon.core.motion import wind
from treegen_addon.core.params import TreeGrowthProperties


def run_core(params: TreeGrowthProperties) -> tuple[dict, dict, dict]:
    """The four core stages called directly, chained as core.build.build_tree chains them.

    Returns the stage times, the tree's counts (nodes, branches, bones, fronds, vertices,
    triangles) and the model the Blender floor is sized from (mesh, bones, wind, params)."""
    params.validate()
    seed = params.resolved_seed()
    used = dataclasses.replace(params.single_precision(), seed=seed)
    t = {}
    t0 = perf()
    nodes, branches = growth.grow(used, seed)
    grown, light = len(nodes), {}
    t_light = perf()
    if surroundings.affects(used):
        kept, light = surroundings.settle([surroundings.Placed(used, nodes)])
        nodes, branches = kept[0]
    t1 = perf()
    extra = ((used.max_bones,) if "max_bones" in inspect.signature(skeleton.build_skeleton).parameters
             and hasattr(used, "max_bones") else ())
    bones, governing = skeleton.build_skeleton(nodes, used.bone_resolution, *extra)
    t2 = perf()
    arrays = core_mesh.build_mesh(nodes, governing, used, len(branches.begin))
    t3 = perf()
    keys = wind.build_wind(bones, used) if used.wind_enabled else None
    t4 = perf()
    t.update(core_grow=t_light - t0, core_skeleton=t2 - t1, core_mesh=t3 - t2,
             core_wind=t4 - t3, core_total=t4 - t0)
    if light:
        t["core_light"] = t1 - t_light
    # The collision capsules (off by default, so not in core_total), at their defaults.
    t5 = perf()
    colliders.tree_capsules(types.SimpleNamespace(nodes=nodes, bones=bones, branches=branches),
                            used.collision_radius, used.collision_max)
    t["core_colliders"] = perf() - t5
    counts = {"nodes": len(nodes), "branches": len(branches.begin), "bones": len(bones),
              "fronds": int((nodes.type == 4).sum()), "vertices": arrays.vertex_count,
              "triangles": arrays.triangle_count}
    if light:
        counts.update(grown_nodes=grown, light_grid_bytes=light["light_grid_bytes"])
    model = {"mesh": arrays, "bones": bones, "wind": keys, "params": used}
    return t, counts, model


def grown_nodes(params: TreeGrowthProperties) -> int:
    """How many nodes growth alone makes from ``params`` (before any light pass)."""
    seed = params.seed
    used = dataclasses.replace(params.single_precision(), seed=seed)
    return len(growth.grow(used, seed)[0])
