"""Every built-in preset as a user meets it: Add Tree, then Regenerate from the sidebar (what
live editing waits for after each settled edit), with where a Regenerate's time goes.

    python bench/presets.py                       # alone; bench/bench.py prints it too
    python bench/presets.py --presets oak,palm    # some presets only

Per preset, in one warm process, from a clean factory scene:

* ``add``: the first ``bpy.ops.object.treegen_add(preset=...)`` of its textures in a new
  session: the session's texture cache is emptied first, the disk cache
  (formats/texture_cache.py) holds them - what a user's second Blender session waits for;
* ``add_cold``: the same with an empty disk cache too (the first session ever: the textures
  are painted);
* ``regen``: ``bpy.ops.object.treegen_regenerate()`` on that tree, regrown from scratch
  (its cached last build forgotten first: what an edit of its shape costs), the median of
  5 (and ``regen_min``);
* ``regen_wind``: the same after an edit of the wind alone (``wind_strength``), which
  rewrites only the clips of the cached build (blender/build.py ``_LAST_BUILDS``), median
  of 5;
* ``regen_phases``: the medians of the phases inside those calls, timed by wrapping the
  product's own functions: ``growth`` (core growth.grow), ``foliage`` (the leaf cards and
  twigs: core/geometry/mesh.py ``_frond_blocks``, ``_place_fronds`` and the fronds kept
  out of obstacles, clearance.py ``fit_fronds``), ``mesh_arrays`` (the rest
  of core.build_tree: skeleton, rings, levels of detail, shader wind, clips),
  ``blender_writes`` (bones, meshes, the wind action, materials), ``view_layer`` (the
  view-layer updates bpy.ops runs around every operator, the Edit Mode switches' included)
  and ``other`` (the rest: bookkeeping, the bounce estimate, operator dispatch);
* ``frame``: one ``scene.frame_set`` of the tree's wind (median of 5, alternating frames);
* ``triangles``, ``bones``: the tree's.

Written to ``out/bench-presets.json`` as ``{"presets": {"<id>": {...the keys above...}},
"loadavg": [before, after]}``; times in seconds. The disk cache lives in a temporary folder
of the preset's own ($TREEGEN_CACHE_DIR), so the user's own is neither used nor touched
and each preset's ``add_cold`` paints its textures.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
from collections import defaultdict
from pathlib import Path

from common import ROOT, perf, write_json
from scene import clean_scene, exit_process, quiet, register_addon

import bpy

from treegen_addon.formats import presets as preset_files, texture_cache

REGEN_RUNS = 5
FRAMES = (10, 20)
WIND_STRENGTHS = (0.35, 0.45)
PHASES = ("growth", "foliage", "mesh_arrays", "blender_writes", "view_layer", "other")
LIVE_SECONDS = 0.1   # the budget: an edit that regrows within this still feels live


class PhaseProbe:
    """Timers around the product's functions for the phases of one call (see the module
    docstring); ``install`` wraps, ``remove`` puts the originals back."""

    def __init__(self):
        self.acc = defaultdict(float)
        self.patches = []
        self.writing = 0   # > 0 inside a Blender write (its view-layer updates are its own)

    def _wrap(self, owner, attr, key):
        fn = owner.__dict__[attr] if isinstance(owner, type) else getattr(owner, attr)
        call = fn.__func__ if isinstance(fn, staticmethod) else fn
        acc = self.acc

        def wrapper(*args, **kwargs):
            if key == "view_layer" and self.writing:
                key_now = "view_layer_inner"
            else:
                key_now = key
            self.writing += key == "blender_writes"
            t0 = perf()
            try:
                return call(*args, **kwargs)
            finally:
                acc[key_now] += perf() - t0
                self.writing -= key == "blender_writes"
        setattr(owner, attr, staticmethod(wrapper) if isinstance(fn, staticmethod) else wrapper)
        self.patches.append((owner, attr, fn))

    def install(self):
        from bpy import ops as bpy_ops
        from treegen_addon.blender import armature, build, mesh
        from treegen_addon.core import build as core_build
        from treegen_addon.core.geometry import mesh as core_mesh
        self._wrap(build, "build_tree", "core")
        self._wrap(build, "regrow_tree", "core")
        self._wrap(core_build, "grow", "growth")
        self._wrap(core_mesh, "_frond_blocks", "foliage")
        self._wrap(core_mesh, "_place_fronds", "foliage")
        self._wrap(core_mesh.clearance, "fit_fronds", "foliage")
        for owner, attr in ((armature, "write_bones"), (mesh, "fill_mesh_object"),
                            (build, "_write_wind"), (build, "_refresh_materials")):
            self._wrap(owner, attr, "blender_writes")
        self._wrap(bpy_ops._BPyOpsSubModOp, "_view_layer_update", "view_layer")
        return self

    def remove(self):
        for owner, attr, fn in reversed(self.patches):
            setattr(owner, attr, fn)
        self.patches.clear()

    def phases(self, total: float) -> dict:
        """This call's phases; the Edit Mode switches' view-layer updates happen inside
        write_bones, so they are taken out of the Blender writes."""
        a = self.acc
        out = {"growth": a["growth"], "foliage": a["foliage"],
               "mesh_arrays": a["core"] - a["growth"] - a["foliage"],
               "view_layer": a["view_layer"] + a["view_layer_inner"],
               "blender_writes": a["blender_writes"] - a["view_layer_inner"]}
        out["other"] = total - sum(out.values())
        return out


def _fresh_session():
    """What a new Blender session has of TreeGen's textures: nothing in memory."""
    from treegen_addon.blender import materials, render_settings
    materials._png_cache.clear()
    render_settings.kind_opaque_share.cache_clear()


def _add(preset_id: str) -> float:
    clean_scene()
    _fresh_session()
    t0 = perf()
    with quiet():
        bpy.ops.object.treegen_add(preset=preset_id)
    return perf() - t0


def _regenerate(full: bool = True) -> tuple[float, dict]:
    """One Regenerate and its phases; ``full``: the tree's last build forgotten first, so
    it regrows from scratch (an edit of its shape), not from the cached build."""
    from treegen_addon.blender import build
    if full:
        build._LAST_BUILDS.clear()
    probe = PhaseProbe().install()
    try:
        t0 = perf()
        with quiet():
            bpy.ops.object.treegen_regenerate()
        total = perf() - t0
    finally:
        probe.remove()
    return total, probe.phases(total)


def _wind_edit(i: int) -> float:
    """Regenerate after an edit of the wind alone (wind_strength): the cached build's
    bones and meshes stay, only the clips are rewritten (blender/build.py _LAST_BUILDS)."""
    from treegen_addon.blender.properties import updates_muted
    settings = bpy.context.view_layer.objects.active.treegen
    with updates_muted():
        settings.wind_strength = WIND_STRENGTHS[i % 2]
    bpy.context.view_layer.update()   # the edit's own evaluation is not the regrow's
    return _regenerate(full=False)[0]


def _frame() -> float:
    scene = bpy.context.scene
    times = []
    for i in range(REGEN_RUNS + 1):
        t0 = perf()
        scene.frame_set(FRAMES[i % 2])
        times.append(perf() - t0)
    return statistics.median(times[1:])


def measure_preset(preset_id: str) -> dict:
    row = {"add_cold": _add(preset_id)}   # (and it fills the disk cache for the next)
    row["add"] = _add(preset_id)
    regens = [_regenerate() for _ in range(REGEN_RUNS)]
    totals = [t for t, _ in regens]
    row["regen"] = statistics.median(totals)
    row["regen_min"] = min(totals)
    row["regen_phases"] = {k: statistics.median(p[k] for _, p in regens) for k in PHASES}
    row["regen_wind"] = statistics.median(_wind_edit(i) for i in range(REGEN_RUNS))
    row["frame"] = _frame()
    stats = bpy.context.view_layer.objects.active.treegen.stats()
    row["triangles"] = stats.get("triangles")
    row["bones"] = stats.get("bones")
    return row


def measure(out_dir: Path | None = None, ids=None, *, log=print) -> dict:
    """Every built-in preset (or ``ids``). The disk cache is a temporary folder for the
    run."""
    ids = ids or [info.id for info in preset_files.list_presets(user_dir=None) if info.builtin]
    before = os.getloadavg()
    saved = os.environ.get(texture_cache.CACHE_DIR_ENV)
    rows = {}
    with tempfile.TemporaryDirectory() as folder:
        try:
            for preset_id in ids:
                # A disk cache of its own: empty for add_cold, which fills it for add.
                os.environ[texture_cache.CACHE_DIR_ENV] = os.path.join(folder, preset_id)
                rows[preset_id] = measure_preset(preset_id)
                log(f"  {preset_id}: regenerate {1000 * rows[preset_id]['regen']:.0f} ms")
        finally:
            if saved is None:
                os.environ.pop(texture_cache.CACHE_DIR_ENV, None)
            else:
                os.environ[texture_cache.CACHE_DIR_ENV] = saved
    result = {"presets": rows, "loadavg": [list(before), list(os.getloadavg())],
              "blender": ".".join(map(str, bpy.app.version)), "regen_runs": REGEN_RUNS}
    if out_dir is not None:
        write_json(out_dir / "bench-presets.json", result)
    return result


def table(result: dict) -> str:
    ms = lambda s: f"{1000 * s:7.1f}"   # noqa: E731
    lines = ["== built-in presets: Add Tree and Regenerate (ms; Regenerate the median of "
             f"{result['regen_runs']}, * over {1000 * LIVE_SECONDS:.0f} ms), where it goes",
             f"{'preset':16}{'add cold':>9}{'add':>8}{'regen':>8} {'wind':>7}{'frame':>7}"
             f"{'tris':>9}{'bones':>6} |" + "".join(f"{k[:10]:>11}" for k in PHASES)]
    for pid, r in result["presets"].items():
        slow = "*" if r["regen"] > LIVE_SECONDS else " "
        lines.append(f"{pid:16}{ms(r['add_cold']):>9}{ms(r['add']):>8}{ms(r['regen'])}{slow}"
                     f"{ms(r['regen_wind'])}{ms(r['frame'])}"
                     f"{r['triangles']:9d}{r['bones']:6d} |"
                     + "".join(f"{ms(r['regen_phases'][k]):>11}" for k in PHASES))
    before, after = result["loadavg"]
    lines.append(f"load average {before[0]:.2f} before, {after[0]:.2f} after "
                 f"(bpy {result['blender']}, a shared machine's timings vary)")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--presets", help="comma-separated preset ids (default: every built-in)")
    ap.add_argument("--out", default=str(ROOT / "out"))
    args = ap.parse_args(argv)
    register_addon()
    ids = args.presets.split(",") if args.presets else None
    print(table(measure(Path(args.out), ids)))
    return 0


if __name__ == "__main__":
    exit_process(main())
