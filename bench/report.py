"""What a workload's samples become: its entry of ``out/bench.json`` (stages summarised,
targets checked), the table printed for it, and the reports held against W-large.

``out/bench.json`` is a list with one object per workload (a later run replaces only the
workloads it ran)::

    {"workload": "W-large", "blender_version": "5.0.1", "n": 5, "seeds": [...],
     "params": {...the workload's non-default parameters...}, "cpus": 2,
     "load_average_1min": [before, after],
     "counts": {"nodes", "branches", "bones", "fronds", "vertices", "triangles"}  (medians),
     "counts_per_seed": [{...}, ...],
     "stages": {"<stage>": {"median", "min", "max", "q1", "q3", "n",
                            "per_node_median"}, ...}                       (seconds),
     "ratio_over_floor": {"median", "min", "max", "n"}        (op_total / floor_total),
     "ratio_over_angle_floor": {...}                    (op_total / floor_total_angle),
     "ratio_over_route_floor": {...}                    (op_total / floor_total_route),
     "blender_ratio_over_floor": {...}           ((op_total - op_core) / floor_total),
     "info": {...export size, missing probes...},
     "targets": [{"name", "limit", "value", "met"}, ...],
     "scaling_vs": {...} (W-huge only: per-node cost over W-large's, per stage),
     "light": {...} (W-light only: light_report's numbers)}
"""

from __future__ import annotations

import json
import os
import statistics
from pathlib import Path

from common import WORKLOADS, summary, write_json

import bpy

COUNT_KEYS = ("nodes", "branches", "bones", "fronds", "vertices", "triangles")
# A sample's ratios (samples.py): summarised apart from the stages.
RATIOS = ("ratio", "blender_ratio", "ratio_angle", "ratio_route")
# Targets on bpy 5.0.1, 2 cores: (workload, name, stage or "ratio", limit).
TARGETS = [
    ("W-default", "operator median <= 15 ms", "op_total", 0.015),
    ("W-large", "operator median <= 0.8 s", "op_total", 0.8),
    ("W-large", "core median <= 0.3 s", "core_total", 0.3),
    ("W-large", "one wind frame median <= 25 ms", "wind_frame", 0.025),
    ("W-large", "glb export median <= 2.5 s", "export_glb", 2.5),
    ("W-large", "operator within 1.5x of the floor", "ratio", 1.5),
    ("W-huge", "operator <= 200 s", "op_total", 200.0),
]
SHAPE_PER_NODE_LIMIT = 1.5   # W-shape's core cost per node over W-large's
LIGHT_PER_NODE_LIMIT = 3.0   # W-light's core cost per grown node over W-large's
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


# --- the bench.json entry ---------------------------------------------------------------------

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
    write_json(path, merged)
    return merged


# --- against W-large --------------------------------------------------------------------------

def scaling(huge: dict, large: dict) -> dict:
    """Per stage: W-huge's median cost per node over W-large's."""
    out = {}
    for name, h in huge["stages"].items():
        lg = large["stages"].get(name)
        if lg and lg["per_node_median"] > 0:
            out[name] = h["per_node_median"] / lg["per_node_median"]
    return out


def shape_report(shape: dict, large: dict) -> str:
    """W-shape's core cost per node against W-large's."""
    ratio = (shape["stages"]["core_total"]["per_node_median"]
             / large["stages"]["core_total"]["per_node_median"])
    return (f"target W-shape core per node <= {SHAPE_PER_NODE_LIMIT}x W-large's: {ratio:.2f}x "
            f"-> {'MET' if ratio <= SHAPE_PER_NODE_LIMIT else 'MISSED'}")


def light_report(lit: dict, large: dict) -> str:
    """W-light against W-large: core cost per node grown (the chapter's nodes the light
    pass visits) and per node kept, and the shade grid's memory (stored as ``lit["light"]``)."""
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


# --- the table --------------------------------------------------------------------------------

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
