"""Playback: ``wind_frame``, one frame change evaluated through the depsgraph, alternating
between two mid-loop frames: ``scene.frame_set`` (``wind_frame_set``, where the Armature
modifier runs) plus reading the deformed positions through ``evaluated_get().to_mesh()``
(``wind_frame_read``); the run checks the positions really differ between the frames.
"""

from __future__ import annotations

import statistics

from common import perf

import bpy
import numpy as np

WIND_ALTERNATIONS = 6   # frame changes timed (after one that builds the depsgraph)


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
