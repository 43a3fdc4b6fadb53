"""Export, the tree the operator made written as files by the command line's own writers:

* ``export_glb``: the .glb with the wind animation (``treegen_addon.blender.export.write_gltf``,
  the options ``treegen generate`` uses: Blender's exporter without animation, then the clip
  from ``treegen_addon.formats.gltf_clip``); every seed of W-default, and for W-large and
  W-huge only the seed whose tree has the median node count (its export takes seconds;
  samples.py picks it);
* ``export_usd``: the same tree as a .usdc by the USD writer
  (``treegen_addon.blender.export.write_usd``: Blender's USD exporter, the wind sampled every
  frame, the textures written beside it), timed with ``export_glb``.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

from common import perf
from scene import quiet

from treegen_addon.blender import export


def run_export(arm, directory: str) -> tuple[dict, int]:
    """Time the command line's own .glb writer (the options ``treegen generate`` uses), then
    its USD writer; returns the times and the .glb's size in bytes."""
    path = os.path.join(directory, "tree.glb")
    t = _timed_write(export.write_gltf, path, "glb", arm)
    size = os.path.getsize(path)
    os.remove(path)
    # The same tree as USD (crate), by the command's USD writer; its textures/ go too.
    usd = os.path.join(directory, "tree.usdc")
    t_usd = _timed_write(export.write_usd, usd, "usdc", arm)
    os.remove(usd)
    shutil.rmtree(os.path.join(directory, "textures"), ignore_errors=True)
    return {"export_glb": t, "export_usd": t_usd}, size


def _timed_write(write, path: str, kind: str, arm) -> float:
    """Seconds ``write`` (an export writer) takes to write ``arm``'s tree to ``path``."""
    with quiet():
        t0 = perf()
        write(Path(path), kind, arm)
        return perf() - t0
