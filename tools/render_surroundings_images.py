"""Render the manual's pictures of trees grown into their surroundings (issue 21) into
docs/images/, in the scene of tools/render_docs_images.py (Cycles CPU, grey world, sun,
shadow catcher), each tree made as Add Tree makes it:

    .venv/bin/python tools/render_surroundings_images.py [--out docs/images] [--samples 16]
                                                         [--only wall,grove,pruned]

* ``surroundings_wall.png``: a broadleaf grown in light alone (left) and the same tree
  grown beside a wall from the sidebar's Obstacles collection (right), seen from the front;
* ``surroundings_grove.png``: nine spruces 3 m apart grown alone (left) and grown together
  as a 3x3 grove (right), the same seeds at the same places;
* ``surroundings_pruned.png``: a spruce (light off) before and after Prune took off every
  limb leaving the trunk below 3.5 m (a crown lift), selected as bones in Pose Mode;
* ``surroundings_vigour_wall.png``, ``surroundings_vigour_edge.png``,
  ``surroundings_vigour_grove.png`` (issue 32): an oak beside a wall, an oak at a forest
  edge (a row of oaks 4 m away on +X) and a 3x3 oak grove, each grown without light (left)
  and with light as vigour (right, ``light`` and ``light_vigour``), from the same camera.

The parameters of each picture are printed, and written beside it in docs/ui.md's
"Surroundings" pictures (see PARAMS below).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import bpy  # noqa: E402
import numpy as np  # noqa: E402

import treegen_addon  # noqa: E402
from tools import render_docs_images as docs  # noqa: E402
from treegen_addon.blender import build, render_settings  # noqa: E402
from treegen_addon.core import BEGIN  # noqa: E402
from treegen_addon.core.grove import build_grove  # noqa: E402
from treegen_addon.formats import presets  # noqa: E402
from treegen_addon.formats.obstacle_files import box_triangles as box  # noqa: E402

TILE = (420, 420)
LIFT = 3.5                                          # the pruned spruce's limbs start below
WALL = ((-1.6, -6.0, 0.0), (-1.35, 6.0, 9.0))        # 1.35 m from the trunk, on its -X side
VIGOUR_WALL = ((1.0, -8.0, 0.0), (1.3, 8.0, 14.0))  # 1 m from the oak's trunk, on its +X side
EDGE = "0,0; 4,-4; 4,0; 4,4"                          # the tree (first) and the forest's edge
PARAMS = {
    "wall": ("broadleaf", dict(seed=3, light=True, obstacle_response="stop")),
    "grove": ("spruce", dict(seed=2, light=True, grove_columns=3, grove_rows=3,
                             grove_spacing=3.0)),
    "pruned": ("spruce", dict(seed=1)),
    "vigour_wall": ("oak", dict(seed=1)),
    "vigour_edge": ("oak", dict(seed=1, grove_positions=EDGE)),
    "vigour_grove": ("oak", dict(seed=1, grove_columns=3, grove_rows=3, grove_spacing=3.0)),
}
VIGOUR = dict(light=True, light_vigour=True)
VIGOUR_TILE = (320, 320)


def _params(key):
    preset, changes = PARAMS[key]
    return presets.load_preset(preset).replace(**changes)


def _mesh_object(scene, name, triangles):
    verts = triangles.reshape(-1, 3)
    me = bpy.data.meshes.new(name)
    me.from_pydata(verts.tolist(), [], [(3 * i, 3 * i + 1, 3 * i + 2) for i in range(len(triangles))])
    ob = bpy.data.objects.new(name, me)
    mat = bpy.data.materials.new(name)
    mat.diffuse_color = (0.55, 0.5, 0.45, 1.0)
    if mat.node_tree is None:
        mat.use_nodes = True
    mat.node_tree.nodes["Principled BSDF"].inputs["Base Color"].default_value = (0.45, 0.42, 0.38, 1.0)
    me.materials.append(mat)
    return ob


def _raise_bounces(trees):
    needed = max(render_settings.transparent_bounces_needed(m) for _, m in trees)
    render_settings.raise_transparent_bounces(bpy.context.scene, needed)


def _points(objects) -> np.ndarray:
    return np.concatenate([docs.mesh_points(o) if build.is_tree(o) else
                           np.array([o.matrix_world @ v.co for v in o.data.vertices])
                           for o in objects])


def _render_pair(scenes, out: Path, tmp: Path, name: str, *, azimuth, elevation, samples,
                 tile=TILE):
    """Each (builder) makes its trees in a fresh scene; both tiles use one framing (the
    union of both scenes' points) so the two sides compare at one scale."""
    points = []
    for make in scenes:
        docs.fresh_scene(samples)
        points.append(_points(make()))
    frame = np.concatenate(points)
    tiles = []
    for i, make in enumerate(scenes):
        scene = docs.fresh_scene(samples)
        make()
        docs.place_camera(scene, frame, tile, azimuth_deg=azimuth, elevation_deg=elevation)
        tiles.append(docs.render_to_array(scene, tmp / f"{name}_{i}.png")[..., :3])
    target = out / f"{name}.png"
    docs.write_png(target, docs.joined(tiles, axis=1))
    return target


def render_wall(out, tmp, samples):
    params = _params("wall")
    tris = box(*WALL)

    def alone():
        arm, model = build.create_tree(bpy.context, params, location=(0.0, 0.0, 0.0))
        _raise_bounces([(arm, model)])
        return [arm]

    def walled():
        wall = _obstacle_scene(tris)
        arm, model = build.create_tree(bpy.context, params, location=(0.0, 0.0, 0.0))
        _raise_bounces([(arm, model)])
        return [arm, wall]

    return _render_pair([alone, walled], out, tmp, "surroundings_wall", azimuth=0.0,
                        elevation=8.0, samples=samples)


def render_grove(out, tmp, samples):
    params = _params("grove")
    members = [(m.params.seed, place) for m, place in build_grove(params)]
    single = params.replace(grove_columns=1, grove_rows=1)

    def apart():
        trees = [build.create_tree(bpy.context, single.replace(seed=seed), location=place)
                 for seed, place in members]
        _raise_bounces(trees)
        return [a for a, _ in trees]

    def together():
        trees = build.create_grove(bpy.context, params, location=(0.0, 0.0, 0.0))
        _raise_bounces(trees)
        return [a for a, _ in trees]

    return _render_pair([apart, together], out, tmp, "surroundings_grove", azimuth=-20.0,
                        elevation=6.0, samples=samples)


def render_pruned(out, tmp, samples):
    params = _params("pruned")
    from treegen_addon.core import build_tree
    full = build_tree(params)
    n = full.nodes
    uids = [int(name[len("Branch_"):]) for name in full.bones.names]
    limbs = [u for u in uids if n.type[u] == BEGIN and n.order[u] == 1]

    def size(u):
        count, stack = 0, [u]
        while stack:
            v = stack.pop()
            count += 1
            stack.extend(n.children[v])
        return count
    lowest = sorted(u for u in limbs if n.position[u, 2] < LIFT)
    PARAMS["pruned"][1]["pruned_branches"] = ", ".join(map(str, lowest))

    def before():
        arm, model = build.create_tree(bpy.context, params, location=(0.0, 0.0, 0.0))
        _raise_bounces([(arm, model)])
        return [arm]

    def after():
        arm, model = build.create_tree(bpy.context, params, location=(0.0, 0.0, 0.0))
        bpy.context.view_layer.objects.active = arm
        bpy.ops.object.mode_set(mode='POSE')
        for pb in arm.pose.bones:
            (pb if hasattr(pb, "select") else pb.bone).select = pb.name in {
                f"Branch_{u}" for u in lowest}
        bpy.ops.pose.treegen_prune()
        bpy.ops.object.mode_set(mode='OBJECT')
        _raise_bounces([(arm, build_tree(params.replace(pruned_branches=arm.treegen.pruned_branches)))])
        return [arm]

    return _render_pair([before, after], out, tmp, "surroundings_pruned", azimuth=-30.0,
                        elevation=10.0, samples=samples)


def _obstacle_scene(tris):
    """The wall as an object of the scene's Obstacles collection (what Add Tree grows
    around)."""
    scene = bpy.context.scene
    coll = bpy.data.collections.new("Obstacles")
    scene.collection.children.link(coll)
    wall = _mesh_object(scene, "Wall", tris)
    coll.objects.link(wall)
    scene.treegen_obstacles = coll
    return wall


def _vigour_pair(key, out, tmp, samples, *, azimuth, elevation, wall=None):
    """The same trees without light (left) and with light as vigour (right)."""
    plain = _params(key)

    def grown(params):
        def make():
            extra = [_obstacle_scene(box(*wall))] if wall else []
            if params.grove_positions or params.grove_columns * params.grove_rows > 1:
                trees = build.create_grove(bpy.context, params, location=(0.0, 0.0, 0.0))
            else:
                trees = [build.create_tree(bpy.context, params, location=(0.0, 0.0, 0.0))]
            _raise_bounces(trees)
            return [a for a, _ in trees] + extra
        return make

    return _render_pair([grown(plain), grown(plain.replace(**VIGOUR))], out, tmp,
                        f"surroundings_{key}", azimuth=azimuth, elevation=elevation,
                        samples=samples, tile=VIGOUR_TILE)


def render_vigour_wall(out, tmp, samples):
    return _vigour_pair("vigour_wall", out, tmp, samples, azimuth=0.0, elevation=8.0,
                        wall=VIGOUR_WALL)


def render_vigour_edge(out, tmp, samples):
    return _vigour_pair("vigour_edge", out, tmp, samples, azimuth=0.0, elevation=8.0)


def render_vigour_grove(out, tmp, samples):
    return _vigour_pair("vigour_grove", out, tmp, samples, azimuth=-20.0, elevation=6.0)


JOBS = {"wall": render_wall, "grove": render_grove, "pruned": render_pruned,
        "vigour_wall": render_vigour_wall, "vigour_edge": render_vigour_edge,
        "vigour_grove": render_vigour_grove}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default=str(ROOT / "docs" / "images"))
    parser.add_argument("--samples", type=int, default=16)
    parser.add_argument("--only", default="", help="comma list of: " + ", ".join(JOBS))
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    only = {s.strip() for s in args.only.split(",") if s.strip()}
    treegen_addon.register()
    try:
        with tempfile.TemporaryDirectory(prefix="treegen-surroundings-") as tmp:
            for key, job in JOBS.items():
                if only and key not in only:
                    continue
                t = time.perf_counter()
                target = job(out, Path(tmp), args.samples)
                preset, changes = PARAMS[key]
                print(f"{target.name}: preset {preset}, {changes}; {time.perf_counter() - t:.0f} s",
                      flush=True)
    finally:
        treegen_addon.unregister()
    return 0


if __name__ == "__main__":
    sys.exit(main())
