"""TreeGen benchmark: how fast a tree is grown, built, animated and exported, against
Blender's own floor for data of the same size, measured in the same run.

Run with a bpy venv's python from the repository root (``make bench``, ``make bench-huge``)::

    python bench/bench.py                  # W-default (seeds 1-20), W-large, W-shape, W-twigs, W-light (1-5)
    python bench/bench.py --huge           # W-huge only (seed 1); merges into out/bench.json
    python bench/bench.py --quick          # W-default, 2 seeds (the smoke test)
    python bench/bench.py --profile W-large  # cProfile of one operator call and its glb export

Per sample (one seed = one sample) it measures:

* core, called directly one stage after the other as ``core.build.build_tree`` chains them:
  ``core_grow``, ``core_skeleton``, ``core_mesh``, ``core_wind`` and their sum ``core_total``;
* the whole operator ``bpy.ops.object.treegen_add(...)`` from a clean factory scene
  (``op_total``), with the Blender stages timed *inside* that call by wrapping the product's
  own functions (nothing is re-implemented, so the stages add up to the operator):
  ``op_core`` (build_tree), ``op_armature`` (armature.write_bones), ``op_mesh``
  (mesh.fill_mesh_object) split into ``op_mesh_vertices`` (vertices.add + positions),
  ``op_mesh_weights`` (mesh._write_weights: vertex_groups.new + bmesh deform layer) and
  ``op_mesh_faces`` (mesh._write_faces: loops, polygons, edges, UVs, face attributes),
  ``op_materials`` (build._new_materials) with ``op_textures`` (the numpy texture
  generation inside it), ``op_action`` (animation.write_wind_action) split into
  ``op_action_curves`` (groups + fcurves.new) and ``op_action_keys`` (keyframe fill, CYCLES
  modifier, fcurve.update), ``op_modifier`` and ``op_other`` (the rest: operator dispatch,
  object creation, storing the parameters, selection);
* ``op_warm_total``: the operator again in the same file (images already there) - W-default;
* ``wind_frame``: one frame change evaluated through the depsgraph, alternating between two
  mid-loop frames: ``scene.frame_set`` (``wind_frame_set``, where the Armature modifier
  runs) plus reading the deformed positions through ``evaluated_get().to_mesh()``
  (``wind_frame_read``); the run checks the positions really differ between the frames;
* ``core_colliders``: the collision capsules at their default radius and count
  (``core.geometry.colliders.tree_capsules``; off by default, so not part of ``core_total``);
* ``export_usd``: the same tree as a .usdc by the CLI's USD writer
  (``treegen_addon.blender.export.write_usd``: Blender's USD exporter, the wind sampled
  every frame, the textures written beside it), timed with ``export_glb``;
* ``export_glb``: the .glb with the wind animation, written by the CLI's own writer
  (``treegen_addon.blender.export.write_gltf``, the options ``treegen generate`` uses: Blender's
  exporter without animation, then the clip from ``treegen_addon.formats.gltf_clip``); every seed
  of W-default, and for W-large only the seed whose tree has the median node count (its
  export takes seconds);
* Blender's floor for the same counts, with none of our logic: ``floor_mesh`` (vertices.add,
  position attribute, corner_vert / loop_start, edges), ``floor_bones`` (edit mode,
  edit_bones.new per bone, head/tail foreach_set), ``floor_vgroups`` (vertex_groups.new per
  bone), ``floor_weights`` (vertex-only mesh through a bmesh deform layer), ``floor_keys``
  (4 fcurves.new per bone, then keyframe_points.add + foreach_set co on each; slotted
  channelbag on 4.4+) and ``floor_total``: the quaternion layout's floor. The route the
  builder takes, one axis-angle angle curve per bone, has its own floor: ``floor_keys_angle``
  (1 fcurves.new per bone, then the same keys) and ``floor_total_angle`` (``floor_total``
  with ``floor_keys_angle`` for ``floor_keys``). A tree over ``build.PART_BONES`` bones is
  built as several mesh objects, each with its own bones' vertex groups: ``floor_vgroups_parts``
  (vertex_groups.new per bone on that many objects of those sizes; ``floor_vgroups`` when the
  tree is one object) and ``floor_total_route``, the builder's route (``floor_total_angle``
  with ``floor_vgroups_parts`` for ``floor_vgroups``). The floor runs first, in a clean scene.

After the workloads it prints the leaf cards' overdraw per leaf kind, full quad and cut-out
(bench/cards.py, written to ``out/bench-cards.json``: shares of card area, not timed), and
on the full run, after the batch throughput, what each animation clip costs on W-large
(bench/clips.py, ``out/bench-clips.json``).

``out/bench.json`` is a list with one object per workload::

    {"workload": "W-large", "blender_version": "5.0.1", "n": 5, "seeds": [...],
     "params": {...the workload's non-default parameters...},
     "counts": {"nodes", "branches", "bones", "fronds", "vertices", "triangles"}  (medians),
     "counts_per_seed": [{...}, ...],
     "stages": {"<stage>": {"median", "min", "max", "q1", "q3", "n",
                            "per_node_median"}, ...}                       (seconds),
     "ratio_over_floor": {"median", "min", "max", "n"}        (op_total / floor_total),
     "ratio_over_angle_floor": {...}                    (op_total / floor_total_angle),
     "ratio_over_route_floor": {...}                    (op_total / floor_total_route),
     "blender_ratio_over_floor": {...}           ((op_total - op_core) / floor_total),
     "targets": [{"name", "limit", "value", "met"}, ...],
     "scaling_vs": {...} (W-huge only: per-node cost over W-large's, per stage)}
"""

from __future__ import annotations

import argparse
import cProfile
import dataclasses
import inspect
import io
import json
import os
import pstats
import shutil
import statistics
import tempfile
import time
import types
from collections import defaultdict
from pathlib import Path

from common import LARGE, ROOT, WORKLOADS, params_for, perf, summary
from scene import clean_scene, exit_process, quiet, register_addon, tree_objects

import bpy  # (first: it makes bmesh importable)
import bmesh
import numpy as np

from treegen_addon.blender import build, export, mesh as blender_mesh
from treegen_addon.core.geometry import colliders, mesh as core_mesh, skeleton
from treegen_addon.core.growth import virtual_tree as growth
from treegen_addon.core.motion import wind
from treegen_addon.core.growth import surroundings
from treegen_addon.core.params import TreeGrowthProperties

SHAPE_PER_NODE_LIMIT = 1.5   # W-shape's core cost per node over W-large's
LIGHT_PER_NODE_LIMIT = 3.0   # W-light's core cost per grown node over W-large's
COUNT_KEYS = ("nodes", "branches", "bones", "fronds", "vertices", "triangles")
# Targets on bpy 5.0.1, 2 cores: (workload, name, stage or "ratio", limit).
TARGETS = [
    ("W-default", "operator median <= 20 ms", "op_total", 0.020),
    ("W-large", "operator median <= 0.8 s", "op_total", 0.8),
    ("W-large", "core median <= 0.3 s", "core_total", 0.3),
    ("W-large", "one wind frame median <= 25 ms", "wind_frame", 0.025),
    ("W-large", "glb export median <= 3 s", "export_glb", 3.0),
    ("W-large", "operator within 1.5x of the floor", "ratio", 1.5),
    ("W-huge", "operator <= 200 s", "op_total", 200.0),
]
OP_STAGES = ("op_core", "op_armature", "op_mesh", "op_materials", "op_action", "op_modifier")
WIND_ALTERNATIONS = 6
RATIOS = ("ratio", "blender_ratio", "ratio_angle", "ratio_route")


# --- core -------------------------------------------------------------------------------------

def run_core(params: TreeGrowthProperties) -> tuple[dict, dict, dict]:
    """The four core stages called directly, chained as core.build.build_tree chains them."""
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


# --- instrumentation of the operator ----------------------------------------------------------

class Probe:
    """Wraps product functions (module attributes) with timers for one operator call."""

    def __init__(self):
        self.acc = defaultdict(float)
        self.patches = []
        self.missing = []
        self.inside_create = False

    def _timed(self, key, fn):
        acc = self.acc

        def wrapper(*args, **kwargs):
            t0 = perf()
            try:
                return fn(*args, **kwargs)
            finally:
                acc[key] += perf() - t0
        return wrapper

    def wrap(self, owner, attr, key, make=None):
        fn = getattr(owner, attr, None)
        if fn is None:
            self.missing.append(f"{getattr(owner, '__name__', owner)}.{attr}")
            return
        raw = owner.__dict__[attr] if isinstance(owner, type) else fn  # keeps staticmethod
        setattr(owner, attr, make(fn) if make else self._timed(key, fn))
        self.patches.append((owner, attr, raw))

    def install(self):
        from bpy import ops as bpy_ops
        from treegen_addon.blender import animation, armature, build, mesh
        from treegen_addon.core import textures
        self.wrap(build, "create_tree", "op_create_tree", make=self._create_tree)
        # bpy.ops calls view_layer.update() before and after every operator: after ours it
        # is the first depsgraph evaluation of the new tree. Counted outside create_tree
        # only (inside, write_bones' mode_set calls do the same on the bare armature).
        self.wrap(bpy_ops._BPyOpsSubModOp, "_view_layer_update", None,
                  make=self._view_layer_update)
        self.wrap(build, "build_tree", "op_core")
        self.wrap(armature, "write_bones", "op_armature")
        self.wrap(mesh, "fill_mesh_object", "op_mesh")
        self.wrap(mesh, "_write_weights", "op_mesh_weights")
        self.wrap(mesh, "_write_faces", "op_mesh_faces")
        self.wrap(mesh, "ensure_armature_modifier", "op_modifier")
        self.wrap(build, "_new_materials", "op_materials")
        self.wrap(textures, "bark_texture", "op_textures")
        self.wrap(textures, "leaf_cluster_texture", "op_textures")
        self.wrap(animation, "write_wind_action", "op_action")
        self.wrap(animation._KeyFill, "fill", "op_action_keys")
        for factory in ("_slotted_curve_factory", "_legacy_curve_factory"):
            self.wrap(animation, factory, None, make=self._curve_factory)
        return self

    def _create_tree(self, fn):
        timed = self._timed("op_create_tree", fn)

        def wrapped(*args, **kwargs):
            self.inside_create = True
            try:
                return timed(*args, **kwargs)
            finally:
                self.inside_create = False
        return wrapped

    def _view_layer_update(self, fn):
        acc = self.acc

        def wrapped(*args, **kwargs):
            if self.inside_create:
                return fn(*args, **kwargs)
            t0 = perf()
            try:
                return fn(*args, **kwargs)
            finally:
                acc["op_view_layer_update"] += perf() - t0
        return staticmethod(wrapped)

    def _curve_factory(self, factory):
        timed = self._timed

        def wrapped(*args, **kwargs):
            new_curves, slot = factory(*args, **kwargs)
            return timed("op_action_curves", new_curves), slot
        return wrapped

    def restore(self):
        for owner, attr, fn in reversed(self.patches):
            setattr(owner, attr, fn)
        self.patches.clear()


def operator_kwargs(params: TreeGrowthProperties) -> dict:
    """The workload's parameters as operator keyword arguments."""
    defaults = TreeGrowthProperties()
    out = {"seed": params.seed}
    for f in dataclasses.fields(params):
        value = getattr(params, f.name)
        if value != getattr(defaults, f.name):
            out[f.name] = value
    return out


def run_operator(params: TreeGrowthProperties) -> dict:
    probe = Probe().install()
    try:
        with quiet():
            c0, t0 = time.process_time(), perf()
            result = bpy.ops.object.treegen_add(**operator_kwargs(params))
            total, cpu = perf() - t0, time.process_time() - c0
    finally:
        probe.restore()
    if result != {'FINISHED'}:
        raise RuntimeError(f"treegen_add returned {result}")
    t = dict(probe.acc)
    t["op_total"] = total
    t["op_total_cpu"] = cpu
    t["op_mesh_vertices"] = t.get("op_mesh", 0.0) - t.get("op_mesh_weights", 0.0) - t.get(
        "op_mesh_faces", 0.0)
    t["op_other"] = total - sum(t.get(k, 0.0) for k in OP_STAGES)
    if "op_create_tree" in t:
        # Inside create_tree but in none of the stages / outside create_tree: mostly
        # bpy.ops' view_layer.update() (op_view_layer_update), then the operator's
        # dispatch, undo push, selection and report.
        t["op_create_other"] = t["op_create_tree"] - sum(t.get(k, 0.0) for k in OP_STAGES)
        t["op_after"] = total - t["op_create_tree"]
    return t, probe.missing


# --- wind frame -------------------------------------------------------------------------------

def run_wind_frame(arm, mesh_obs) -> dict:
    """One frame change through the depsgraph, alternating between two mid-loop frames, and
    the deformed positions of every mesh object of the tree read back."""
    scene = bpy.context.scene
    action = arm.animation_data.action
    start, end = int(action.frame_range[0]), int(action.frame_range[1])
    length = max(2, end - start)
    frames = (start + length // 2, start + length // 4)
    sizes = [len(ob.data.vertices) * 3 for ob in mesh_obs]
    ends = np.cumsum(sizes).tolist()
    pos = {f: np.empty(ends[-1], np.float32) for f in frames}
    scene.frame_set(frames[1])  # warm: the first evaluation builds the depsgraph
    set_times, read_times = [], []
    for i in range(WIND_ALTERNATIONS):
        frame = frames[i % 2]
        t0 = perf()
        scene.frame_set(frame)
        t1 = perf()
        depsgraph = bpy.context.evaluated_depsgraph_get()
        for ob, size, stop in zip(mesh_obs, sizes, ends):
            ev = ob.evaluated_get(depsgraph)
            me = ev.to_mesh()
            me.attributes["position"].data.foreach_get("vector", pos[frame][stop - size:stop])
            ev.to_mesh_clear()
        t2 = perf()
        set_times.append(t1 - t0)
        read_times.append(t2 - t1)
    moved = float(np.abs(pos[frames[0]] - pos[frames[1]]).max())
    if not moved > 0.0:
        raise RuntimeError("wind frame: the deformed positions did not change between frames")
    return {"wind_frame_set": statistics.median(set_times),
            "wind_frame_read": statistics.median(read_times),
            "wind_frame": statistics.median(a + b for a, b in zip(set_times, read_times))}


# --- export -----------------------------------------------------------------------------------

def run_export(arm, directory: str) -> tuple[dict, int]:
    """Time the command line's own .glb writer (the options ``treegen generate`` uses)."""
    path = os.path.join(directory, "tree.glb")
    with quiet():
        t0 = perf()
        export.write_gltf(Path(path), "glb", arm)
        t = perf() - t0
    size = os.path.getsize(path)
    os.remove(path)
    # The same tree as USD (crate), by the command's USD writer; its textures/ go too.
    usd = os.path.join(directory, "tree.usdc")
    with quiet():
        t0 = perf()
        export.write_usd(Path(usd), "usdc", arm)
        t_usd = perf() - t0
    os.remove(usd)
    shutil.rmtree(os.path.join(directory, "textures"), ignore_errors=True)
    return {"export_glb": t, "export_usd": t_usd}, size


# --- Blender's floor --------------------------------------------------------------------------

def floor_mesh(positions, triangles) -> float:
    me = bpy.data.meshes.new("floor_mesh")
    pos = np.ascontiguousarray(positions, np.float32).ravel()
    tri = np.ascontiguousarray(triangles, np.int32).ravel()
    nv, nt = len(positions), len(triangles)
    starts = np.arange(0, 3 * nt, 3, dtype=np.int32)
    t0 = perf()
    me.vertices.add(nv)
    me.attributes["position"].data.foreach_set("vector", pos)
    me.loops.add(3 * nt)
    me.polygons.add(nt)
    me.attributes[".corner_vert"].data.foreach_set("value", tri)
    me.polygons.foreach_set("loop_start", starts)
    me.update(calc_edges=True)
    t = perf() - t0
    bpy.data.meshes.remove(me)
    return t


def floor_bones(n_bones: int) -> float:
    arm = bpy.data.armatures.new("floor_arm")
    ob = bpy.data.objects.new("floor_arm", arm)
    bpy.context.collection.objects.link(ob)
    bpy.context.view_layer.objects.active = ob
    names = bone_names(n_bones)
    head = np.zeros((n_bones, 3), np.float32)
    head[:, 0] = np.arange(n_bones, dtype=np.float32) * 0.01
    tail = head.copy()
    tail[:, 2] += 0.1
    t0 = perf()
    bpy.ops.object.mode_set(mode='EDIT')
    eb = arm.edit_bones
    for name in names:
        eb.new(name)
    eb.foreach_set("head", head.ravel())
    eb.foreach_set("tail", tail.ravel())
    bpy.ops.object.mode_set(mode='OBJECT')
    t = perf() - t0
    if len(arm.bones) != n_bones:
        raise RuntimeError("floor bones: bones were dropped")
    bpy.data.objects.remove(ob)
    bpy.data.armatures.remove(arm)
    return t


def floor_weights(n_verts: int, n_bones: int) -> tuple[float, float]:
    me = bpy.data.meshes.new("floor_weights")
    ob = bpy.data.objects.new("floor_weights", me)
    me.vertices.add(n_verts)
    group_of_vertex = (np.arange(n_verts, dtype=np.int64) * n_bones // max(n_verts, 1)).tolist()
    names = bone_names(n_bones)
    t0 = perf()
    _new_groups(ob, names)
    t1 = perf()
    bm = bmesh.new()
    bm.from_mesh(me)
    layer = bm.verts.layers.deform.verify()
    for vert, group in zip(bm.verts, group_of_vertex):
        vert[layer][group] = 1.0
    bm.to_mesh(me)
    bm.free()
    t2 = perf()
    bpy.data.objects.remove(ob)
    bpy.data.meshes.remove(me)
    return t1 - t0, t2 - t1


def bone_names(n_bones: int) -> list:
    return [f"Branch_{i}" for i in range(n_bones)]


def _new_groups(ob, names: list) -> None:
    """vertex_groups.new per name: the timed floor call (names made beforehand)."""
    groups = ob.vertex_groups
    for name in names:
        groups.new(name=name)


def floor_vgroups_parts(bone_counts: list) -> float:
    """vertex_groups.new per bone, spread over one mesh object per entry of ``bone_counts``."""
    total = 0.0
    for n_bones in bone_counts:
        me = bpy.data.meshes.new("floor_part")
        ob = bpy.data.objects.new("floor_part", me)
        names = bone_names(n_bones)
        t0 = perf()
        _new_groups(ob, names)
        total += perf() - t0
        bpy.data.objects.remove(ob)
        bpy.data.meshes.remove(me)
    return total


def part_bone_counts(arrays, n_bones: int) -> list:
    """The bones of each mesh object the builder makes (blender/build.py PART_BONES)."""
    if n_bones <= build.PART_BONES:
        return [n_bones]
    return [len(np.unique(blender_mesh.mesh_branches(arrays, first, stop)["vertex_bone"]))
            for first, stop in blender_mesh.branch_runs(arrays, build.PART_BONES)]


def floor_keys(n_bones: int, n_keys: int, path="rotation_quaternion", indices=range(4)) -> float:
    co = np.empty((n_keys, 2), np.float32)
    co[:, 0] = np.arange(n_keys, dtype=np.float32) * 12 + 1
    co[:, 1] = np.linspace(0.0, 1.0, n_keys, dtype=np.float32)
    co = co.ravel()
    paths = [f'pose.bones["Branch_{i}"].{path}' for i in range(n_bones)]
    action = bpy.data.actions.new("floor_keys")
    t0 = perf()
    if bpy.app.version >= (4, 4, 0):
        slot = action.slots.new(id_type='OBJECT', name="floor")
        strip = action.layers.new("Layer").strips.new(type='KEYFRAME')
        curves = strip.channelbag(slot, ensure=True).fcurves
    else:
        curves = action.fcurves
    # All curves first, then the keys: measured cheaper than filling each curve as it is made
    # (bench/api_scaling.py: 4.2 up to 5x, 5.0 about 1.4x at 16,000 curves).
    made = [curves.new(path, index=i) for path in paths for i in indices]
    for fcurve in made:
        points = fcurve.keyframe_points
        points.add(n_keys)
        points.foreach_set("co", co)
    t = perf() - t0
    bpy.data.actions.remove(action)
    return t


def run_floor(model, counts) -> dict:
    arrays, n_bones = model["mesh"], counts["bones"]
    n_keys = len(model["wind"].times) if model["wind"] is not None else 0
    t = {"floor_mesh": floor_mesh(arrays.positions, arrays.triangles),
         "floor_bones": floor_bones(n_bones)}
    t["floor_vgroups"], t["floor_weights"] = floor_weights(arrays.vertex_count, n_bones)
    t["floor_keys"] = floor_keys(n_bones, n_keys) if n_keys else 0.0
    t["floor_total"] = sum(t.values())
    # The axis-angle route: one angle curve per bone (the axis is a pose-bone property).
    t["floor_keys_angle"] = floor_keys(n_bones, n_keys, "rotation_axis_angle", (0,)) if n_keys else 0.0
    t["floor_total_angle"] = t["floor_total"] - t["floor_keys"] + t["floor_keys_angle"]
    # The route taken: axis-angle keys, and the vertex groups spread over the mesh's parts.
    parts = part_bone_counts(arrays, n_bones)
    t["floor_vgroups_parts"] = (t["floor_vgroups"] if len(parts) == 1
                                else floor_vgroups_parts(parts))
    t["floor_total_route"] = (t["floor_total_angle"] - t["floor_vgroups"]
                              + t["floor_vgroups_parts"])
    return t


# --- one sample and one workload --------------------------------------------------------------

def run_sample(workload: str, seed: int, tmp: str, *, warm: bool, export: bool,
               core_only: bool, log) -> dict:
    params = params_for(workload, seed)
    times = {}
    clean_scene()
    core_t, counts, model = run_core(params)
    times.update(core_t)
    info = {}
    if not core_only:
        # The floor first, in a clean scene: after a large export Blender's heap is
        # fragmented, and list walks (4.2's fcurves.new) get measurably slower.
        clean_scene()
        times.update(run_floor(model, counts))
        clean_scene()
        op_t, missing = run_operator(params)
        times.update(op_t)
        info["missing_probes"] = missing
        arm, meshes = tree_objects()
        if model["wind"] is not None and meshes:
            times.update(run_wind_frame(arm, meshes))
        if export:
            ex_t, size = run_export(arm, tmp)
            times.update(ex_t)
            info.update(glb_bytes=size, exporter="treegen_addon.blender.export.write_gltf",
                        export_seed=seed)
        if warm:
            warm_t, _ = run_operator(params)
            times["op_warm_total"] = warm_t["op_total"]
            times["op_warm_materials"] = warm_t.get("op_materials", 0.0)
        times["ratio"] = times["op_total"] / times["floor_total"]
        times["ratio_angle"] = times["op_total"] / times["floor_total_angle"]
        times["ratio_route"] = times["op_total"] / times["floor_total_route"]
        times["blender_ratio"] = ((times["op_total"] - times.get("op_core", 0.0))
                                  / times["floor_total"])
    del model
    msg = (f"  {workload} seed {seed}: nodes {counts['nodes']}, bones {counts['bones']}, "
           f"verts {counts['vertices']}: core {times['core_total']:.3f} s")
    if not core_only:
        msg += (f", op {times['op_total']:.3f} s, floor {times['floor_total']:.3f} s "
                f"(axis-angle {times['floor_total_angle']:.3f} s, route "
                f"{times['floor_total_route']:.3f} s), ratio {times['ratio']:.2f}")
        if "export_glb" in times:
            msg += f", glb {times['export_glb']:.2f} s"
    log(msg)
    return {"seed": seed, "times": times, "counts": counts, "info": info}


def light_report(lit: dict, large: dict) -> str:
    """W-light against W-large: core cost per node grown (the chapter's nodes the light
    pass visits) and per node kept, and the shade grid's memory."""
    per_seed = lit["counts_per_seed"]
    grown = statistics.median(c["grown_nodes"] for c in per_seed)
    kept = statistics.median(c["nodes"] for c in per_seed)
    grid = statistics.median(c["light_grid_bytes"] for c in per_seed)
    core = lit["stages"]["core_total"]["median"]
    light = lit["stages"]["core_light"]["median"]
    chapter = large["stages"]["core_total"]["per_node_median"]
    per_grown, per_kept = core / grown / chapter, core / kept / chapter
    lit["light"] = {"grown_nodes": grown, "kept_nodes": kept, "grid_bytes": grid,
                    "per_grown_node_vs_w_large": per_grown, "per_kept_node_vs_w_large": per_kept}
    return (f"W-light: {grown:.0f} nodes grown, {kept:.0f} kept; light pass {fmt(light)} of "
            f"core {fmt(core)}; shade grid {grid / 2**20:.1f} MiB\n"
            f"target W-light core per grown node <= {LIGHT_PER_NODE_LIMIT}x W-large's: "
            f"{per_grown:.2f}x -> {'MET' if per_grown <= LIGHT_PER_NODE_LIMIT else 'MISSED'} "
            f"(per kept node: {per_kept:.2f}x)")


def median_seed(workload: str, seeds) -> int:
    """The seed whose tree has the median node count (growth only)."""
    sizes = []
    for seed in seeds:
        p = params_for(workload, seed)
        used = dataclasses.replace(p.single_precision(), seed=seed)
        sizes.append((len(growth.grow(used, seed)[0]), seed))
    return sorted(sizes)[len(sizes) // 2][1]


def run_workload(workload: str, seeds, tmp: str, *, export=True, core_only=False,
                 log=print) -> dict:
    spec = WORKLOADS[workload]
    export_seeds = seeds
    if spec.get("export") == "median" and len(seeds) > 1:
        export_seeds = [median_seed(workload, seeds)]
    load = [os.getloadavg()[0]]
    samples = [run_sample(workload, s, tmp, warm=spec["warm"] and not core_only,
                          export=export and s in export_seeds, core_only=core_only, log=log)
               for s in seeds]
    load.append(os.getloadavg()[0])
    entry = aggregate(workload, samples)
    entry["load_average_1min"] = load
    return entry


def aggregate(workload: str, samples: list) -> dict:
    stage_names = []
    for s in samples:
        for k in s["times"]:
            if k not in stage_names and k not in RATIOS:
                stage_names.append(k)
    stages = {}
    for name in stage_names:
        vals = [s["times"][name] for s in samples if name in s["times"]]
        per_node = [s["times"][name] / s["counts"]["nodes"] for s in samples if name in s["times"]]
        entry = summary(vals)
        entry["per_node_median"] = statistics.median(per_node)
        stages[name] = entry
    counts = {k: int(statistics.median(s["counts"][k] for s in samples)) for k in COUNT_KEYS}
    out = {
        "workload": workload,
        "blender_version": bpy.app.version_string,
        "n": len(samples),
        "seeds": [s["seed"] for s in samples],
        "params": {k: (list(v) if isinstance(v, tuple) else v)
                   for k, v in WORKLOADS[workload]["params"].items()},
        "cpus": os.cpu_count(),
        "counts": counts,
        "counts_per_seed": [dict(s["counts"], seed=s["seed"]) for s in samples],
        "stages": stages,
        "ratio_over_floor": summary(s["times"]["ratio"] for s in samples
                                    if "ratio" in s["times"]),
        "blender_ratio_over_floor": summary(s["times"]["blender_ratio"] for s in samples
                                            if "blender_ratio" in s["times"]),
        "ratio_over_angle_floor": summary(s["times"]["ratio_angle"] for s in samples
                                          if "ratio_angle" in s["times"]),
        "ratio_over_route_floor": summary(s["times"]["ratio_route"] for s in samples
                                          if "ratio_route" in s["times"]),
        "info": {k: v for s in samples for k, v in s["info"].items()},
    }
    out["targets"] = targets_for(out)
    return out


def targets_for(entry: dict) -> list:
    out = []
    for workload, name, stage, limit in TARGETS:
        if workload != entry["workload"]:
            continue
        if stage in ("ratio", "ratio_angle"):
            key = "ratio_over_floor" if stage == "ratio" else "ratio_over_angle_floor"
            if entry.get(key) is None:
                continue
            value = entry[key]["median"]
        elif stage in entry["stages"]:
            value = entry["stages"][stage]["median"]
        else:
            continue
        out.append({"name": name, "limit": limit, "value": value, "met": value <= limit})
    return out


def scaling(huge: dict, large: dict) -> dict:
    """Per stage: W-huge's median cost per node over W-large's."""
    out = {}
    for name, h in huge["stages"].items():
        lg = large["stages"].get(name)
        if lg and lg["per_node_median"] > 0:
            out[name] = h["per_node_median"] / lg["per_node_median"]
    return out


# --- report -----------------------------------------------------------------------------------

TABLE_ORDER = [
    "core_grow", "core_skeleton", "core_mesh", "core_wind", "core_total",
    "op_core", "op_armature", "op_mesh", "op_mesh_vertices", "op_mesh_weights",
    "op_mesh_faces", "op_materials", "op_textures", "op_action", "op_action_curves",
    "op_action_keys", "op_modifier", "op_other", "op_create_other", "op_after",
    "op_view_layer_update", "op_create_tree", "op_total", "op_total_cpu", "op_warm_total",
    "op_warm_materials",
    "wind_frame_set", "wind_frame_read", "wind_frame", "export_glb", "export_usd",
    "core_colliders", "floor_mesh", "floor_bones", "floor_vgroups", "floor_weights", "floor_keys", "floor_total",
    "floor_keys_angle", "floor_total_angle", "floor_vgroups_parts", "floor_total_route",
]


def fmt(seconds: float) -> str:
    if seconds >= 1.0:
        return f"{seconds:8.2f} s "
    return f"{seconds * 1000:8.1f} ms"


def table(entry: dict, scale: dict | None = None) -> str:
    c = entry["counts"]
    lines = [f"== {entry['workload']}  (Blender {entry['blender_version']}, n={entry['n']}, "
             f"median tree: {c['nodes']} nodes, {c['branches']} branches, {c['bones']} bones, "
             f"{c['fronds']} fronds, {c['vertices']} vertices, {c['triangles']} triangles; "
             f"load average {entry['load_average_1min'][0]:.1f} -> "
             f"{entry['load_average_1min'][1]:.1f} on {entry['cpus']} cpus)"]
    head = f"{'stage':21} {'median':>11} {'min':>11} {'max':>11}  {'us/node':>8}"
    if scale:
        head += f"  {'x/node vs W-large':>17}"
    lines.append(head)
    names = [n for n in TABLE_ORDER if n in entry["stages"]]
    names += [n for n in entry["stages"] if n not in names]
    for name in names:
        s = entry["stages"][name]
        row = (f"{name:21} {fmt(s['median'])} {fmt(s['min'])} {fmt(s['max'])}  "
               f"{s['per_node_median'] * 1e6:8.2f}")
        if scale and name in scale:
            row += f"  {scale[name]:17.2f}"
        lines.append(row)
    r, b = entry["ratio_over_floor"], entry["blender_ratio_over_floor"]
    if r is not None:
        lines.append(f"operator / floor: median {r['median']:.2f}x (min {r['min']:.2f}, max "
                     f"{r['max']:.2f});  Blender part (operator - core) / floor: "
                     f"{b['median']:.2f}x")
    a = entry.get("ratio_over_angle_floor")
    if a is not None:
        lines.append(f"operator / axis-angle floor: median {a['median']:.2f}x (min "
                     f"{a['min']:.2f}, max {a['max']:.2f})")
    a = entry.get("ratio_over_route_floor")
    if a is not None:
        lines.append(f"operator / route floor (axis-angle keys, groups in mesh parts): median "
                     f"{a['median']:.2f}x (min {a['min']:.2f}, max {a['max']:.2f})")
    for t in entry["targets"]:
        value = f"{t['value']:.2f}x" if t["name"].endswith("floor") else fmt(t["value"]).strip()
        lines.append(f"target {t['name']}: {value} -> {'MET' if t['met'] else 'MISSED'}")
    return "\n".join(lines)


def merge_json(path: Path, entries: list) -> list:
    """Replace this run's workloads in the existing file, keep the others."""
    old = []
    if path.exists():
        try:
            old = json.loads(path.read_text())
        except ValueError:
            old = []
    names = {e["workload"] for e in entries}
    merged = [e for e in old if e.get("workload") not in names] + entries
    order = list(WORKLOADS)
    merged.sort(key=lambda e: order.index(e["workload"]) if e["workload"] in order else 99)
    path.write_text(json.dumps(merged, indent=1))
    return merged


# --- profile ----------------------------------------------------------------------------------

def profile(workload: str, seed: int, out_dir: Path, top: int = 30) -> str:
    params = params_for(workload, seed)
    clean_scene()
    prof = cProfile.Profile()
    prof.enable()
    bpy.ops.object.treegen_add(**operator_kwargs(params))
    prof.disable()
    text = ["== operator"]
    for key in ("tottime", "cumulative"):
        buf = io.StringIO()
        pstats.Stats(prof, stream=buf).sort_stats(key).print_stats(top)
        text.append(buf.getvalue())
    # The glb export of the same tree, as export_glb times it.
    arm, _ = tree_objects()
    prof = cProfile.Profile()
    with tempfile.TemporaryDirectory() as tmp, quiet():
        prof.enable()
        export.write_gltf(Path(tmp) / "tree.glb", "glb", arm)
        prof.disable()
    text.append("== glb export")
    for key in ("tottime", "cumulative"):
        buf = io.StringIO()
        pstats.Stats(prof, stream=buf).sort_stats(key).print_stats(top)
        text.append(buf.getvalue())
    report = "\n".join(text)
    (out_dir / f"profile-{workload}.txt").write_text(report)
    return report


# --- main -------------------------------------------------------------------------------------

def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="W-default, seeds 1-2 (smoke test)")
    ap.add_argument("--huge", action="store_true", help="W-huge only")
    ap.add_argument("--workloads", help="comma-separated workload names")
    ap.add_argument("--seeds", type=int, help="use only the first N seeds of each workload")
    ap.add_argument("--no-export", action="store_true", help="skip the .glb export")
    ap.add_argument("--core-only", action="store_true", help="only the core stages")
    ap.add_argument("--profile", metavar="WORKLOAD", help="cProfile one operator call")
    ap.add_argument("--out", default=str(ROOT / "out"), help="output directory (bench.json)")
    ap.add_argument("--batch", action=argparse.BooleanOptionalAction, default=None,
                    help="also trees/s of generate --jobs 2 and --cluster local:2 on "
                         "W-default (bench/throughput.py; default: on for the full run)")
    args = ap.parse_args(argv)

    out_dir = Path(args.out)
    out_dir.mkdir(parents=True, exist_ok=True)
    register_addon()

    if args.profile:
        print(profile(args.profile, WORKLOADS[args.profile]["seeds"][0], out_dir))
        return 0

    if args.workloads:
        names = args.workloads.split(",")
    elif args.huge:
        names = ["W-huge"]
    elif args.quick:
        names = ["W-default"]
    else:
        names = ["W-default", "W-large", "W-shape", "W-twigs", "W-light"]
    limit = 2 if args.quick and not args.seeds else args.seeds

    def log(msg):
        print(msg, flush=True)

    entries = []
    started = perf()
    with tempfile.TemporaryDirectory() as tmp:
        for name in names:
            seeds = WORKLOADS[name]["seeds"][:limit] if limit else WORKLOADS[name]["seeds"]
            log(f"{name}: seeds {seeds[0]}-{seeds[-1]}")
            entries.append(run_workload(name, seeds, tmp, export=not args.no_export,
                                        core_only=args.core_only, log=log))
    merged = merge_json(out_dir / "bench.json", entries)
    large = next((e for e in merged if e["workload"] == "W-large"), None)
    print()
    for entry in entries:
        scale = None
        if entry["workload"] == "W-huge" and large is not None:
            scale = entry["scaling_vs"] = {"W-large": scaling(entry, large)}
            scale = scale["W-large"]
            merge_json(out_dir / "bench.json", entries)
        print(table(entry, scale))
        print()
    shape = next((e for e in merged if e["workload"] == "W-shape"), None)
    if shape is not None and large is not None:
        ratio = (shape["stages"]["core_total"]["per_node_median"]
                 / large["stages"]["core_total"]["per_node_median"])
        print(f"target W-shape core per node <= {SHAPE_PER_NODE_LIMIT}x W-large's: {ratio:.2f}x "
              f"-> {'MET' if ratio <= SHAPE_PER_NODE_LIMIT else 'MISSED'}")
    lit = next((e for e in merged if e["workload"] == "W-light"), None)
    if lit is not None and large is not None:
        print(light_report(lit, large))
        merge_json(out_dir / "bench.json", [lit])   # with its "light" entry
    import cards
    print(cards.table(cards.measure(out_dir)))
    print()
    if args.batch or (args.batch is None and not (args.quick or args.huge or args.workloads
                                                   or args.seeds or args.core_only)):
        import throughput
        print(throughput.table(throughput.measure(out_dir, log)))
        print()
        import clips
        print(clips.table(clips.measure(LARGE, 1, out_dir)))
        print()
    print(f"wrote {out_dir / 'bench.json'} in {perf() - started:.0f} s")
    return 0


if __name__ == "__main__":
    exit_process(main())
