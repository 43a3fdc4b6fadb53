"""The whole operator ``bpy.ops.object.treegen_add(...)`` from a clean factory scene
(``op_total``, and its process time ``op_total_cpu``), with the Blender stages timed
*inside* that call by wrapping the product's own functions (nothing is re-implemented, so
the stages add up to the operator):

* ``op_core`` (build_tree), ``op_armature`` (armature.write_bones);
* ``op_mesh`` (mesh.fill_mesh_object) split into ``op_mesh_vertices`` (vertices.add +
  positions), ``op_mesh_weights`` (mesh._write_weights: vertex_groups.new + bmesh deform
  layer) and ``op_mesh_faces`` (mesh._write_faces: loops, polygons, edges, UVs, face
  attributes);
* ``op_materials`` (build._new_materials) with ``op_textures`` (the numpy texture
  generation inside it);
* ``op_action`` (animation.write_wind_action) split into ``op_action_curves`` (groups +
  fcurves.new) and ``op_action_keys`` (keyframe fill, CYCLES modifier, fcurve.update);
* ``op_modifier``, and ``op_other`` (the rest: operator dispatch, object creation, storing
  the parameters, selection); ``op_create_tree`` (build.create_tree) with
  ``op_create_other`` (inside it, in none of the stages), ``op_view_layer_update`` and
  ``op_after`` (outside it).

``op_warm_total`` (with ``op_warm_materials``): the operator again in the same file, images
already there - W-default (samples.py runs :func:`run_operator` twice).
"""

from __future__ import annotations

import dataclasses
import time
from collections import defaultdict

from common import perf
from scene import quiet

import bpy

from treegen_addon.core.params import TreeGrowthProperties

# The stages op_other is the rest of (the split ones count through their parent).
OP_STAGES = ("op_core", "op_armature", "op_mesh", "op_materials", "op_action", "op_modifier")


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
        timed = self._timed("op_view_layer_update", fn)

        def wrapped(*args, **kwargs):
            return fn(*args, **kwargs) if self.inside_create else timed(*args, **kwargs)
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


def run_operator(params: TreeGrowthProperties) -> tuple[dict, list]:
    """One operator call under the probe: its stage times, and the product functions the
    probe could not find (``info.missing_probes``)."""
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
