"""One sample is one seed of a workload through every measuring module, in this order:
the core (core_stages.py); Blender's floor for the same counts (floor_stages.py), first
and in a clean scene; the operator (operator_stages.py); one wind frame (wind_frame.py);
the export (export_stages.py); on W-default the operator again, warm. Then its ratios:
``ratio`` (op_total / floor_total), ``ratio_angle`` (over floor_total_angle),
``ratio_route`` (over floor_total_route) and ``blender_ratio`` ((op_total - op_core) /
floor_total). A workload is its samples, summarised by report.py.
"""

from __future__ import annotations

import os

from common import WORKLOADS, params_for
from scene import clean_scene, tree_objects

from core_stages import grown_nodes, run_core
from export_stages import run_export
from floor_stages import run_floor
from operator_stages import run_operator
from report import aggregate
from wind_frame import run_wind_frame


def median_seed(workload: str, seeds) -> int:
    """The seed whose tree has the median node count (growth only)."""
    sizes = [(grown_nodes(params_for(workload, seed)), seed) for seed in seeds]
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
        times.update(ratios(times))
    del model
    log(sample_line(workload, seed, counts, times, core_only))
    return {"seed": seed, "times": times, "counts": counts, "info": info}


def ratios(times: dict) -> dict:
    """The operator over each floor, and its Blender part over the quaternion floor."""
    return {"ratio": times["op_total"] / times["floor_total"],
            "ratio_angle": times["op_total"] / times["floor_total_angle"],
            "ratio_route": times["op_total"] / times["floor_total_route"],
            "blender_ratio": ((times["op_total"] - times.get("op_core", 0.0))
                              / times["floor_total"])}


def sample_line(workload: str, seed: int, counts: dict, times: dict, core_only: bool) -> str:
    """The progress line printed after each sample."""
    msg = (f"  {workload} seed {seed}: nodes {counts['nodes']}, bones {counts['bones']}, "
           f"verts {counts['vertices']}: core {times['core_total']:.3f} s")
    if not core_only:
        msg += (f", op {times['op_total']:.3f} s, floor {times['floor_total']:.3f} s "
                f"(axis-angle {times['floor_total_angle']:.3f} s, route "
                f"{times['floor_total_route']:.3f} s), ratio {times['ratio']:.2f}")
        if "export_glb" in times:
            msg += f", glb {times['export_glb']:.2f} s"
    return msg
