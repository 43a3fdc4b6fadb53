"""``bench.py --profile WORKLOAD``: cProfile of one operator call and of the .glb export
of the tree it made (as export_glb times it), sorted by own and by cumulative time,
written to ``out/profile-<workload>.txt``. (Not ``profile.py``: cProfile imports the
standard library's ``profile``, which a bench/profile.py would shadow.)"""

from __future__ import annotations

import cProfile
import io
import pstats
import tempfile
from pathlib import Path

from common import params_for
from operator_stages import operator_kwargs
from scene import clean_scene, quiet, tree_objects

import bpy

from treegen_addon.blender import export


def profile(workload: str, seed: int, out_dir: Path, top: int = 30) -> str:
    params = params_for(workload, seed)
    clean_scene()
    prof = cProfile.Profile()
    prof.enable()
    bpy.ops.object.treegen_add(**operator_kwargs(params))
    prof.disable()
    text = ["== operator", *_stats(prof, top)]
    arm, _ = tree_objects()
    prof = cProfile.Profile()
    with tempfile.TemporaryDirectory() as tmp, quiet():
        prof.enable()
        export.write_gltf(Path(tmp) / "tree.glb", "glb", arm)
        prof.disable()
    text += ["== glb export", *_stats(prof, top)]
    report = "\n".join(text)
    (out_dir / f"profile-{workload}.txt").write_text(report)
    return report


def _stats(prof: cProfile.Profile, top: int) -> list:
    """The ``top`` rows of the profile by own time, then by cumulative time."""
    out = []
    for key in ("tottime", "cumulative"):
        buf = io.StringIO()
        pstats.Stats(prof, stream=buf).sort_stats(key).print_stats(top)
        out.append(buf.getvalue())
    return out
