"""Animation clips on W-large (issue 22): what each clip costs - its keys in the core,
its action in Blender (curves and keys, the same bulk writer as the tree builder's, no
channel groups above 500 bones as there), and its share of the .glb (a file with only that
clip against one with none). The default tree has one clip (Breeze), so its cost is what
``op_action`` of bench.py (operator_stages.py) already measures; the other clips cost only
when asked for.

    python bench/clips.py                  # alone; bench/bench.py prints it too (full run)
    python bench/clips.py --seed 2
    python bench/clips.py --wind-model layered   # the layered wind's clips (docs/wind.md)

Written to ``out/bench-clips.json`` (``out/bench-clips-layered.json`` for the layered wind)
as ``{"workload", "seed", "wind_model", "bones", "blender_version",
"clips": {"<clip>": {"core_seconds", "action_seconds", "curves", "keys_per_curve",
"glb_bytes"}}, "glb_bytes_without_clips", "load_average", "cpus"}``; seconds are the
median of 3 runs.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
from pathlib import Path

from common import LARGE, ROOT, perf, write_json
from scene import exit_process

import bpy

from treegen_addon.blender import animation, build, clip_tracks, export
from treegen_addon.blender.export import scene as export_scene
from treegen_addon.core import build_tree
from treegen_addon.core.clip_list import CLIPS, WIND_CLIPS
from treegen_addon.core.motion.clips import build_clips
from treegen_addon.core.params import TreeGrowthProperties

RUNS = 3


def _median_time(fn) -> float:
    times = []
    for _ in range(RUNS):
        t0 = perf()
        fn()
        times.append(perf() - t0)
    return statistics.median(times)


def _glb_bytes(params: TreeGrowthProperties, directory: str) -> int:
    """The size of the command line's .glb of the tree built from ``params``."""
    with export.captured_output():
        arm_ob, _ = export_scene.build(params)
        path = Path(directory) / "clip.glb"
        export.write_gltf(path, "glb", arm_ob)
    size = path.stat().st_size
    os.remove(path)
    return size


def measure(large: dict, seed: int = 1, out_dir: Path | None = None) -> dict:
    load_before = os.getloadavg()[0]
    base = TreeGrowthProperties(seed=seed, **large)
    every = base.replace(animation_clips=",".join(CLIPS))
    model = build_tree(every)
    clips = {}
    with tempfile.TemporaryDirectory() as tmp:
        arm_ob, _ = export_scene.build(base)
        fps = bpy.context.scene.render.fps / bpy.context.scene.render.fps_base
        bones = model.bones
        group = len(bones) <= build.GROUPED_BONES_LIMIT
        for clip in model.clips:
            one = every.replace(animation_clips=clip.name)
            core = _median_time(lambda: build_clips(bones, model.nodes, one))

            def write():
                if clip.name in WIND_CLIPS:
                    action = animation.write_wind_action(
                        arm_ob, bones.names, clip.times, clip.quaternions, fps=fps,
                        name="bench_clip", group_curves=group,
                        rotation=clip_tracks.WIND_ROTATION,
                        axes=clip_tracks.wind_axes(bones, clip), rates=clip.rates)
                else:
                    action = animation.write_scale_action(
                        arm_ob, bones.names, clip.times, clip.scales, fps=fps,
                        name="bench_clip", group_curves=group)
                write.curves = len(animation.action_fcurves(action, arm_ob))
                arm_ob.animation_data.action = None
                bpy.data.actions.remove(action)

            seconds = _median_time(write)
            clips[clip.name] = {"core_seconds": core, "action_seconds": seconds,
                                "curves": write.curves, "keys_per_curve": len(clip.times)}
        without = _glb_bytes(base.replace(wind_enabled=False), tmp)
        for name in clips:
            clips[name]["glb_bytes"] = _glb_bytes(
                base.replace(animation_clips=name), tmp) - without
    result = {"workload": "W-large", "seed": seed, "wind_model": base.wind_model,
              "bones": len(model.bones),
              "blender_version": ".".join(map(str, bpy.app.version)),
              "clips": clips, "glb_bytes_without_clips": without,
              "load_average": [round(load_before, 2), round(os.getloadavg()[0], 2)],
              "cpus": os.cpu_count()}
    if out_dir is not None:
        name = "bench-clips.json" if base.wind_model == "chapter" else \
            f"bench-clips-{base.wind_model}.json"
        write_json(out_dir / name, result)
    return result


def table(result: dict) -> str:
    lines = [f"== animation clips on {result['workload']} seed {result['seed']}, "
             f"{result.get('wind_model', 'chapter')} wind "
             f"({result['bones']} bones, Blender {result['blender_version']}; glb without "
             f"clips {result['glb_bytes_without_clips'] / 1e6:.2f} MB; load average "
             f"{result['load_average'][0]} -> {result['load_average'][1]} on "
             f"{result['cpus']} cpus)",
             f"{'clip':8} {'core':>8} {'action':>8} {'curves':>7} {'keys':>5} {'glb':>9}"]
    for name, c in result["clips"].items():
        lines.append(f"{name:8} {1000 * c['core_seconds']:6.1f}ms {1000 * c['action_seconds']:6.0f}ms "
                     f"{c['curves']:7d} {c['keys_per_curve']:5d} "
                     f"{c['glb_bytes'] / 1e6:7.2f}MB")
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--out", type=Path, default=ROOT / "out")
    parser.add_argument("--wind-model", default="chapter", choices=("chapter", "layered"))
    args = parser.parse_args()
    print(table(measure(dict(LARGE, wind_model=args.wind_model), args.seed, args.out)))
    return 0


if __name__ == "__main__":
    exit_process(main())
