"""How Blender's own per-item API calls scale with the count: the calls TreeGen cannot batch.

    python bench/api_scaling.py [--sizes 1000,2000,4000,8000] [--out out]

For each size n (bones), in a fresh factory scene, with none of TreeGen's logic:

* ``edit_bones.new``: n bones in edit mode (each checks its name is unique);
* ``edit_bones.join8``: the same n bones made as 8 armatures of n/8 (cheap: each name is
  checked against its own armature's bones only), then joined into one by
  ``bpy.ops.object.join`` - the route that would avoid the quadratic check, if the join did
  not check every incoming name against every bone again (it does: measured dearer than
  ``edit_bones.new``, 16,000 bones 9.3 s against 5.3 s);
* ``vertex_groups.new``: n groups on a vertex-only mesh object;
* ``vertex_groups.new8``: the n groups spread over 8 objects (TreeGen's mesh parts,
  blender/build.py PART_BONES): an eighth of the quadratic cost;
* ``fcurves.new``: 4 n curves (a quaternion per bone) in a slotted channelbag (4.4+) or on
  the action (4.2), no groups, no keys;
* ``fcurves.new+groups``: the same curves, each bone's four filed under a channel group
  named after it, as TreeGen's wind writer does (groups.new + FCurve.group on 4.4+,
  ``action_group=`` on 4.2);
* ``fcurves.new+keys``: the curves with 20 keys each (keyframe_points.add + foreach_set
  co), each curve filled right after it is made;
* ``fcurves.new-then-keys``: the same, all curves made first and filled afterwards (the
  bench's floor: on 4.2 a new curve costs more once the curves before it hold keys);
* ``fcurves.new+groups+keys`` / ``fcurves.new+groups-then-keys``: TreeGen's layout (groups
  and keys), keys written per bone as the curves are made, or after all curves.

Prints seconds and microseconds per item, and the growth of the per-item cost from one size
to the next (1.0 = linear, 2.0 per doubling = quadratic). Writes out/api_scaling.json.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import bpy
import numpy as np

perf = time.perf_counter
SLOTTED = bpy.app.version >= (4, 4, 0)


def fresh():
    bpy.ops.wm.read_factory_settings(use_empty=True)


def _edit_armature(name: str):
    arm = bpy.data.armatures.new(name)
    ob = bpy.data.objects.new(name, arm)
    bpy.context.collection.objects.link(ob)
    bpy.context.view_layer.objects.active = ob
    bpy.ops.object.mode_set(mode='EDIT')
    return ob


def edit_bones(n: int) -> float:
    ob = _edit_armature("A")
    names = [f"Branch_{i}" for i in range(n)]
    eb = ob.data.edit_bones
    t0 = perf()
    for name in names:
        eb.new(name)
    t = perf() - t0
    bpy.ops.object.mode_set(mode='OBJECT')
    return t


def edit_bones_joined(n: int, parts: int = 8) -> float:
    names = [f"Branch_{i}" for i in range(n)]
    t0 = perf()
    obs = []
    for j in range(parts):
        ob = _edit_armature(f"A{j}")
        for name in names[j * n // parts:(j + 1) * n // parts]:
            ob.data.edit_bones.new(name).tail = (0.0, 0.0, 1.0)
        bpy.ops.object.mode_set(mode='OBJECT')
        obs.append(ob)
    with bpy.context.temp_override(active_object=obs[0], selected_editable_objects=obs):
        bpy.ops.object.join()
    t = perf() - t0
    if len(obs[0].data.bones) != n:
        raise RuntimeError("edit_bones.join8: bones were lost in the join")
    return t


def vertex_groups(n: int, parts: int = 1) -> float:
    names = [f"Branch_{i}" for i in range(n)]
    t = 0.0
    for j in range(parts):
        me = bpy.data.meshes.new("M")
        me.vertices.add(10 * n // parts)
        ob = bpy.data.objects.new("M", me)
        groups = ob.vertex_groups
        t0 = perf()
        for name in names[j * n // parts:(j + 1) * n // parts]:
            groups.new(name=name)
        t += perf() - t0
    return t


def _curves_container():
    action = bpy.data.actions.new("A")
    if not SLOTTED:
        action.id_root = 'OBJECT'
        return action, action.fcurves, None
    slot = action.slots.new(id_type='OBJECT', name="A")
    bag = action.layers.new("Layer").strips.new(type='KEYFRAME').channelbag(slot, ensure=True)
    return action, bag.fcurves, bag


def _four_curves(curves, bag, name: str, groups: bool) -> list:
    """The four rotation_quaternion curves of one bone, grouped under it if asked (a group
    object on 4.4+, the action_group argument before)."""
    path = f'pose.bones["{name}"].rotation_quaternion'
    if groups and not SLOTTED:
        return [curves.new(path, index=i, action_group=name) for i in range(4)]
    four = [curves.new(path, index=i) for i in range(4)]
    if groups:
        group = bag.groups.new(name)
        for fc in four:
            fc.group = group
    return four


def fcurves(n: int, *, groups=False, keys=0, keys_after=False) -> float:
    """Seconds to make n bones' curves with ``keys`` keys each; keys_after: all curves
    first, then all keys (instead of each bone's keys right after its curves)."""
    _action, curves, bag = _curves_container()
    names = [f"Branch_{i}" for i in range(n)]
    co = np.zeros(2 * keys, np.float32)
    co[0::2] = np.arange(keys)

    def add_keys(made):
        for fc in made:
            fc.keyframe_points.add(keys)
            fc.keyframe_points.foreach_set("co", co)

    t0 = perf()
    made = []
    for name in names:
        four = _four_curves(curves, bag, name, groups)
        if keys and not keys_after:
            add_keys(four)
        made.extend(four)
    if keys and keys_after:
        add_keys(made)
    return perf() - t0


CALLS = {
    "edit_bones.new": (edit_bones, 1),
    "edit_bones.join8": (edit_bones_joined, 1),
    "vertex_groups.new": (vertex_groups, 1),
    "vertex_groups.new8": (lambda n: vertex_groups(n, parts=8), 1),
    "fcurves.new": (lambda n: fcurves(n), 4),
    "fcurves.new+groups": (lambda n: fcurves(n, groups=True), 4),
    "fcurves.new+keys": (lambda n: fcurves(n, keys=20), 4),
    "fcurves.new-then-keys": (lambda n: fcurves(n, keys=20, keys_after=True), 4),
    "fcurves.new+groups+keys": (lambda n: fcurves(n, groups=True, keys=20), 4),
    "fcurves.new+groups-then-keys": (lambda n: fcurves(n, groups=True, keys=20,
                                                       keys_after=True), 4),
}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="1000,2000,4000,8000")
    ap.add_argument("--calls", default=",".join(CALLS))
    ap.add_argument("--out", default=str(Path(__file__).resolve().parent.parent / "out"))
    args = ap.parse_args(argv)
    sizes = [int(s) for s in args.sizes.split(",")]
    results = []
    print(f"Blender {bpy.app.version_string}, {os.cpu_count()} cpus, load "
          f"{os.getloadavg()[0]:.1f}")
    print(f"{'call':20} {'bones':>7} {'items':>7} {'seconds':>9} {'us/item':>9} {'growth':>7}")
    for call in args.calls.split(","):
        fn, per_bone = CALLS[call]
        previous = None
        for n in sizes:
            fresh()
            c0 = time.process_time()
            seconds = fn(n)
            cpu = time.process_time() - c0
            items = n * per_bone
            per_item = seconds / items
            growth = per_item / previous if previous else float("nan")
            previous = per_item
            results.append({"call": call, "bones": n, "items": items, "seconds": seconds,
                            "cpu_seconds": cpu, "us_per_item": per_item * 1e6})
            print(f"{call:20} {n:7d} {items:7d} {seconds:9.3f} {per_item * 1e6:9.2f} "
                  f"{growth:7.2f}", flush=True)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "api_scaling.json").write_text(json.dumps(
        {"blender_version": bpy.app.version_string, "results": results}, indent=1))
    return 0


if __name__ == "__main__":
    rc = main()
    sys.stdout.flush()
    os._exit(rc)  # the bpy 4.2 wheel can crash in interpreter teardown; nothing is left to do
