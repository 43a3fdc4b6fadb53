"""Render the pictures of the manual into docs/images/ (``make docs-images``).

    .venv/bin/python tools/render_docs_images.py [--out docs/images] [--samples 24]
                                                 [--only preset_broadleaf,wind_strip,...]

Cycles on the CPU, headless (bpy as a module). Every built-in preset is grown with its own
parameters, at the origin, with leaves; a perspective camera is placed so that the evaluated
mesh (what the render sees) fits the frame with a margin. The background is a neutral grey
world, lit by a sun, and the tree stands on a shadow catcher so only its shadow shows.

Besides one picture per preset (``preset_<id>.png``):

* ``species.png``: a contact sheet of every preset's side view (read back from the preset
  pictures, so it is made after them);
* ``wind_strip.png``: one tree at four moments of its wind loop, side by side, seen from the
  side (the camera looks along X, across the default +Y wind), with a faint line at each
  frame's rest-pose trunk top so the sway reads against it;
* ``grow_strip.png``: the Grow clip at five moments, one camera framing the grown tree;
* ``calm_storm.png``: the Calm clip (top row) against the Storm clip (bottom row) at the
  same four phases of a sway, framed and lined as the wind strip;
* ``grove_gust.png``: a row of five trees downwind of each other in the layered wind's Storm
  (``wind_model=layered``, docs/wind.md), seen from the side, at five moments a tree's
  spacing over the wind speed apart: the gust front reaches one tree further each row, so
  the trees bow one after another; a dashed plumb line at each foot, and a red bar from
  where each trunk's top is at rest to where it is (how far the wind moved it);
* ``rig.png``: the armature over the mesh. Render engines do not draw bones, so each bone is
  built as a small octahedron (Blender's own bone shape) in an emissive colour, rendered in a
  second pass and laid over the mesh pass as Blender's "In Front" display does.

Renders go through temporary files, are read back with ``bpy.data.images.load`` and
``pixels.foreach_get``, and written as 8-bit RGB PNGs by :func:`write_png` (numpy + zlib), so
the stitched strip and the composite need no other imaging library.
"""

from __future__ import annotations

import argparse
import struct
import sys
import tempfile
import time
import zlib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import bpy  # noqa: E402
import numpy as np  # noqa: E402
from mathutils import Vector  # noqa: E402

import treegen_addon  # noqa: E402
from treegen_addon.formats import presets  # noqa: E402
from treegen_addon.blender import build, clip_tracks, preview, render_settings  # noqa: E402
from treegen_addon.core.motion.wind import sway_of  # noqa: E402
from tools.manual import gallery  # noqa: E402
from tools.wind_plots import (GUST_GROVE, GUST_PRESET, GUST_SPACING, gust_shares,  # noqa: E402
                              trunk_top)

SIZE = (360, 480)                   # preset pictures, portrait
STRIP_FRAME_SIZE = (208, 208)       # each frame of the wind strip
RIG_SIZE = (420, 560)
GUST_FRAME_SIZE = (640, 200)        # each row of the grove in a gust
# The grove in a gust is tools/wind_plots.py's row (GUST_SPACING, GUST_GROVE), which plots it.
WIND_TREE = "broadleaf"
# The wind strip and the Calm / Storm rows show the chapter's sway (docs/index.md), the
# presets' own, asked for by name; the layered wind has its plots in docs/wind.md.
CHAPTER_WIND = dict(wind_model="chapter")
RIG_TREE = "lab_tree"
WIND_PHASES = (0.0, 0.25, 0.5, 0.75)
GROW_PHASES = (0.2, 0.4, 0.6, 0.8, 1.0)         # of the Grow clip (0: a 1 mm seedling)
# The studio (world, sun, lens, margin, the camera's elevation) is blender/preview.py's, which
# `make demo` shares.
ELEVATION = preview.STUDIO_ELEVATION
HIGH_ELEVATION = 45.0               # the second view of each preset, from above
SHEET_COLUMNS = 6
GAP_SHADE = 0.25                    # the grey between the tiles of a composite picture
BONE_COLOURS = ((1.0, 0.45, 0.05), (0.1, 0.75, 1.0), (1.0, 0.9, 0.1), (1.0, 0.2, 0.55))


# --- scene --------------------------------------------------------------------------------

def fresh_scene(samples: int):
    """An empty factory scene set up as the manual's studio (preview.studio_scene)."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = preview.studio_scene(bpy.context.scene, samples)
    scene.render.image_settings.color_mode = 'RGBA'
    scene.frame_set(scene.frame_start)
    return scene


def grow(preset_id: str, **changes):
    """The preset as Add Tree makes it (with ``changes``), the scene's transparent bounces
    raised to what its crown needs (what a user gets, docs/ui.md)."""
    params = presets.load_preset(preset_id).replace(**changes)
    arm_ob, model = build.create_tree(bpy.context, params, location=(0.0, 0.0, 0.0))
    render_settings.raise_transparent_bounces(
        bpy.context.scene, render_settings.transparent_bounces_needed(model))
    return arm_ob, model


def mesh_points(arm_ob) -> np.ndarray:
    """World positions of the evaluated (deformed) vertices of the tree's meshes."""
    return preview.evaluated_points(build.tree_parts(arm_ob))


def place_camera(scene, points: np.ndarray, size, *, azimuth_deg: float, elevation_deg: float):
    """The shadow catcher fitted to the tree, and a camera framing ``points``."""
    return preview.frame_tree(scene, points, size, azimuth_deg=azimuth_deg,
                              elevation_deg=elevation_deg)


def render_to_array(scene, path: Path) -> np.ndarray:
    """Render the scene to ``path`` and return it as an (h, w, 4) float array, top row first."""
    scene.render.filepath = str(path)
    bpy.ops.render.render(write_still=True)
    return load_png(path)


def load_png(path: Path) -> np.ndarray:
    image = bpy.data.images.load(str(path), check_existing=False)
    try:
        w, h = image.size
        buf = np.empty(w * h * 4, np.float32)
        image.pixels.foreach_get(buf)
    finally:
        bpy.data.images.remove(image)
    return buf.reshape(h, w, 4)[::-1]   # Blender's rows start at the bottom


# --- PNG writing (numpy + zlib) ---------------------------------------------------------

def write_png(path: Path, rgb: np.ndarray):
    """Write an (h, w, 3) float array in [0, 1] as an 8-bit RGB PNG. Every row gets the
    filter (none, sub, up, average or Paeth) with the smallest sum of absolute values, as
    libpng's heuristic does."""
    img = np.clip(np.rint(rgb[..., :3] * 255.0), 0, 255).astype(np.uint8)
    h, w, _ = img.shape
    raw = img.reshape(h, w * 3).astype(np.int16)
    left = np.zeros_like(raw)
    left[:, 3:] = raw[:, :-3]
    above = np.zeros_like(raw)
    above[1:] = raw[:-1]
    corner = np.zeros_like(raw)
    corner[1:, 3:] = raw[:-1, :-3]
    p = left + above - corner
    pa, pb, pc = np.abs(p - left), np.abs(p - above), np.abs(p - corner)
    paeth = np.where((pa <= pb) & (pa <= pc), left, np.where(pb <= pc, above, corner))
    candidates = np.stack([raw, raw - left, raw - above, raw - (left + above) // 2,
                           raw - paeth]).astype(np.uint8)   # mod 256
    signed = candidates.astype(np.int8).astype(np.int32)
    best = np.abs(signed).sum(axis=2).argmin(axis=0)
    rows = candidates[best, np.arange(h)]
    data = np.concatenate([best.astype(np.uint8)[:, None], rows], axis=1).tobytes()

    def chunk(kind, body):
        return (struct.pack(">I", len(body)) + kind + body
                + struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF))

    png = (b"\x89PNG\r\n\x1a\n"
           + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
           + chunk(b"IDAT", zlib.compress(data, 9))
           + chunk(b"IEND", b""))
    path.write_bytes(png)


# --- the pictures -----------------------------------------------------------------------

def joined(tiles: list, axis: int, gap: int = 4) -> np.ndarray:
    """RGB tiles side by side (axis 1) or stacked (axis 0), a grey band of ``gap`` pixels
    between neighbours."""
    out = [tiles[0]]
    for tile in tiles[1:]:
        shape = list(tile.shape)
        shape[axis] = gap
        out += [np.full(shape, GAP_SHADE, np.float32), tile]
    return np.concatenate(out, axis=axis)


def render_preset(preset_id: str, out: Path, tmp: Path, samples: int) -> str:
    """The preset from the side and from above (HIGH_ELEVATION), side by side: a crown's
    outline reads from the side, its fill and branch placement from above."""
    scene = fresh_scene(samples)
    arm_ob, model = grow(preset_id)
    points = mesh_points(arm_ob)
    views = []
    for i, elevation in enumerate((ELEVATION, HIGH_ELEVATION)):
        place_camera(scene, points, SIZE, azimuth_deg=-30.0, elevation_deg=elevation)
        views.append(render_to_array(scene, tmp / f"{preset_id}_{i}.png")[..., :3])
    target = out / f"preset_{preset_id}.png"
    write_png(target, joined(views, axis=1))
    s = model.stats
    return (f"{target.name}: {s['bones']} bones, {s['vertices']} vertices, "
            f"{s['triangles']} triangles, {s['fronds']} fronds")


def render_species_sheet(_preset_id: str, out: Path, tmp: Path, samples: int) -> str:
    """``species.png``: the side view of every built-in preset's picture (already rendered
    into ``out``), at half size, in rows of SHEET_COLUMNS, in the gallery's order."""
    tiles = []
    for preset_id in gallery.ORDER:
        side = load_png(out / f"preset_{preset_id}.png")[:, :SIZE[0], :3]
        h, w = side.shape[0] // 2 * 2, side.shape[1] // 2 * 2
        side = side[:h, :w]
        tiles.append((side[0::2, 0::2] + side[1::2, 0::2] + side[0::2, 1::2]
                      + side[1::2, 1::2]) / 4.0)
    blank = np.full_like(tiles[0], GAP_SHADE)
    while len(tiles) % SHEET_COLUMNS:
        tiles.append(blank)
    rows = [joined(tiles[i:i + SHEET_COLUMNS], axis=1, gap=2)
            for i in range(0, len(tiles), SHEET_COLUMNS)]
    sheet = joined(rows, axis=0, gap=2)
    target = out / "species.png"
    write_png(target, sheet)
    return f"{target.name}: {len(gallery.ORDER)} species in rows of {SHEET_COLUMNS}"


def render_wind_strip(preset_id: str, out: Path, tmp: Path, samples: int) -> str:
    scene = fresh_scene(samples)
    arm_ob, model = grow(preset_id, **CHAPTER_WIND)
    period = model.params.wind_period
    fps = scene.render.fps / scene.render.fps_base
    loop = period * fps
    frames = [scene.frame_start + round(ph * loop) for ph in WIND_PHASES]
    clouds = []
    for frame in frames:
        scene.frame_set(frame)
        clouds.append(mesh_points(arm_ob))
    # Looking along -X: the +Y wind blows from left to right across the picture.
    cam = place_camera(scene, np.concatenate(clouds), STRIP_FRAME_SIZE, azimuth_deg=-90.0,
                       elevation_deg=ELEVATION)
    top = float(np.concatenate(clouds)[:, 2].max())
    tiles = []
    for i, frame in enumerate(frames):
        scene.frame_set(frame)
        tile = render_to_array(scene, tmp / f"wind_{i}.png")[..., :3]
        draw_plumb_line(scene, cam, tile, top)
        tiles.append(tile)
    target = out / "wind_strip.png"
    write_png(target, joined(tiles, axis=1))
    return f"{target.name}: frames {frames} of a {loop:.0f}-frame loop ({period:g} s at {fps:g} fps)"


def grow_clip_tree(preset_id: str, clips: str, **changes):
    """The preset as Add Tree makes it, with the animation clips ``clips`` (and
    ``changes``)."""
    params = presets.load_preset(preset_id).replace(animation_clips=clips, **changes)
    arm_ob, model = build.create_tree(bpy.context, params, location=(0.0, 0.0, 0.0))
    render_settings.raise_transparent_bounces(
        bpy.context.scene, render_settings.transparent_bounces_needed(model))
    return arm_ob, model


def render_grow_strip(preset_id: str, out: Path, tmp: Path, samples: int) -> str:
    """``grow_strip.png``: the Grow clip at GROW_PHASES of its length, one camera framing
    the grown tree, so the tiles show the tree's size growing."""
    scene = fresh_scene(samples)
    arm_ob, model = grow_clip_tree(preset_id, "grow")
    first, last = (int(round(f)) for f in arm_ob.animation_data.action.frame_range)
    frames = [first + round(ph * (last - first)) for ph in GROW_PHASES]
    scene.frame_set(last)
    place_camera(scene, mesh_points(arm_ob), STRIP_FRAME_SIZE, azimuth_deg=-30.0,
                 elevation_deg=ELEVATION)
    tiles = []
    for i, frame in enumerate(frames):
        scene.frame_set(frame)
        tiles.append(render_to_array(scene, tmp / f"grow_{i}.png")[..., :3])
    target = out / "grow_strip.png"
    write_png(target, joined(tiles, axis=1))
    return f"{target.name}: frames {frames} of the {last - first}-frame Grow clip"


def render_calm_storm(preset_id: str, out: Path, tmp: Path, samples: int) -> str:
    """``calm_storm.png``: Calm (top row) and Storm (bottom row) at the same four phases
    of one sway - Storm's middle sway, its gust's peak - from the side across the wind, one
    camera for both rows, with the plumb line of the wind strip."""
    scene = fresh_scene(samples)
    arm_ob, model = grow_clip_tree(preset_id, "calm,storm", **CHAPTER_WIND)
    fps = scene.render.fps / scene.render.fps_base
    rows = {}
    for clip in model.clips:
        clip_tracks.set_active_clip(arm_ob, clip.name)
        sways = round(clip.period / sway_of(model.params, clip.name).period)
        middle = (sways - 1) // 2
        rows[clip.name] = [scene.frame_start + round((middle + ph) / sways * clip.period * fps)
                           for ph in WIND_PHASES]
    clouds = []
    for name, frames in rows.items():
        clip_tracks.set_active_clip(arm_ob, name)
        for frame in frames:
            scene.frame_set(frame)
            clouds.append(mesh_points(arm_ob))
    cam = place_camera(scene, np.concatenate(clouds), STRIP_FRAME_SIZE, azimuth_deg=-90.0,
                       elevation_deg=ELEVATION)
    top = float(np.concatenate(clouds)[:, 2].max())
    strips = []
    for name, frames in rows.items():
        clip_tracks.set_active_clip(arm_ob, name)
        tiles = []
        for i, frame in enumerate(frames):
            scene.frame_set(frame)
            tile = render_to_array(scene, tmp / f"{name}_{i}.png")[..., :3]
            draw_plumb_line(scene, cam, tile, top)
            tiles.append(tile)
        strips.append(joined(tiles, axis=1))
    target = out / "calm_storm.png"
    write_png(target, joined(strips, axis=0))
    return f"{target.name}: Calm frames {rows['calm']}, Storm frames {rows['storm']}"


def render_grove_gust(preset_id: str, out: Path, tmp: Path, samples: int) -> str:
    """``grove_gust.png`` (see the module docstring). The first row is when the gust's share
    of the first tree's bend (tools/wind_plots.py's ``gust_shares``) rises fastest; each
    row after is a tree spacing over the wind speed later."""
    scene = fresh_scene(samples)
    params = presets.load_preset(preset_id).replace(**GUST_GROVE)
    _, _, gust = gust_shares(params)[0]
    trees = build.create_grove(bpy.context, params, location=(0.0, 0.0, 0.0))
    fps = scene.render.fps / scene.render.fps_base
    clip = trees[0][1].clips[0]
    front = float(np.argmax(np.diff(np.r_[gust, gust[:1]]))) / len(gust) * clip.period
    step = GUST_SPACING / params.storm_speed
    frames = [scene.frame_start + round((front + k * step) % clip.period * fps)
              for k in range(-1, 4)]
    arms = [arm for arm, _ in trees]
    clouds = []
    for frame in frames:
        scene.frame_set(frame)
        clouds += [mesh_points(arm) for arm in arms]
    cam = place_camera(scene, np.concatenate(clouds), GUST_FRAME_SIZE, azimuth_deg=-90.0,
                       elevation_deg=5.0)
    top = float(np.concatenate(clouds)[:, 2].max())
    tiles = []
    for i, frame in enumerate(frames):
        scene.frame_set(frame)
        tile = render_to_array(scene, tmp / f"gust_{i}.png")[..., :3]
        for arm, model in trees:
            foot = tuple(arm.location)[:2]
            draw_plumb_line(scene, cam, tile, top, foot=foot)
            name = model.bones.names[trunk_top(model)]
            draw_lean_bar(scene, cam, tile, arm.matrix_world @ arm.data.bones[name].tail_local,
                          arm.matrix_world @ arm.pose.bones[name].tail)
        tiles.append(tile)
    target = out / "grove_gust.png"
    write_png(target, joined(tiles, axis=0))
    return (f"{target.name}: frames {frames} of the {clip.period:g} s Storm, trees "
            f"{GUST_SPACING:g} m apart, the gust {step:.2f} s from one to the next")


def draw_lean_bar(scene, cam, tile: np.ndarray, rest, posed):
    """A short bar at the height of ``posed`` (a trunk top, world space) from where the top
    is in the rest pose (``rest``) to where it is: its length is how far the wind moved it."""
    from bpy_extras.object_utils import world_to_camera_view
    h, w, _ = tile.shape
    at = world_to_camera_view(scene, cam, posed)
    start = world_to_camera_view(scene, cam, Vector((rest.x, rest.y, posed.z)))
    y = int(round((1.0 - at.y) * h))
    x0, x1 = sorted((int(round(start.x * w)), int(round(at.x * w))))
    for dy in (-1, 0, 1):
        if 0 <= y + dy < h:
            tile[y + dy, max(0, x0):min(w, x1 + 1)] = (0.85, 0.15, 0.1)


def draw_plumb_line(scene, cam, tile: np.ndarray, top: float, foot=(0.0, 0.0)):
    """A dashed vertical line through the trunk's base (the tree's origin, or ``foot``), in
    place, so the crown's lean reads against it."""
    from bpy_extras.object_utils import world_to_camera_view
    h, w, _ = tile.shape
    base = world_to_camera_view(scene, cam, Vector((foot[0], foot[1], 0.0)))
    tip = world_to_camera_view(scene, cam, Vector((foot[0], foot[1], top)))
    y0, y1 = (1.0 - base.y) * h, (1.0 - tip.y) * h
    for y in range(max(0, int(y1)), min(h, int(y0) + 1)):
        if (y // 4) % 2:
            continue
        t = (y - y1) / max(y0 - y1, 1e-9)
        x = int(round((tip.x + (base.x - tip.x) * t) * w))
        if 0 <= x < w:
            tile[y, x] = tile[y, x] * 0.35 + 0.65 * np.array([0.95, 0.95, 0.95])


def bone_mesh(arm_ob, names_colour) -> bpy.types.Object:
    """A mesh with one octahedral bone shape per bone (rest pose, world space); each bone's
    faces use the material slot of its colour."""
    m = arm_ob.matrix_world
    verts, faces, mat_index = [], [], []
    bones = list(arm_ob.data.bones)
    for i, bone in enumerate(bones):
        head = m @ bone.head_local
        tail = m @ bone.tail_local
        axis = tail - head
        length = axis.length
        if length < 1e-6:
            continue
        d = axis / length
        helper = Vector((1, 0, 0)) if abs(d.x) < 0.9 else Vector((0, 1, 0))
        a = d.cross(helper).normalized()
        b = d.cross(a)
        r = length * 0.045
        mid = head + axis * 0.15
        base = len(verts)
        verts += [head, mid + a * r, mid + b * r, mid - a * r, mid - b * r, tail]
        for k in range(4):
            n1, n2 = base + 1 + k, base + 1 + (k + 1) % 4
            faces += [(base, n2, n1), (n1, n2, base + 5)]
        mat_index += [names_colour(bone, i)] * 8
    me = bpy.data.meshes.new("Bones")
    me.from_pydata([tuple(v) for v in verts], [], faces)
    me.polygons.foreach_set("material_index", mat_index)
    for k, colour in enumerate(BONE_COLOURS):
        mat = bpy.data.materials.new(f"Bone{k}")
        if mat.node_tree is None:
            mat.use_nodes = True
        nodes = mat.node_tree.nodes
        nodes.clear()
        emit = nodes.new("ShaderNodeEmission")
        emit.inputs["Color"].default_value = (*colour, 1.0)
        emit.inputs["Strength"].default_value = 1.0
        outp = nodes.new("ShaderNodeOutputMaterial")
        mat.node_tree.links.new(emit.outputs[0], outp.inputs["Surface"])
        me.materials.append(mat)
    ob = bpy.data.objects.new("Bones", me)
    bpy.context.scene.collection.objects.link(ob)
    return ob


def chain_colour():
    """Colour bones so that neighbours along a branch differ: the colour steps along a
    chain of connected bones and each branch starts on another colour."""
    colours = {}

    def colour(bone, i):
        if bone.name in colours:
            return colours[bone.name]
        parent = bone.parent
        if parent is None:
            c = 0
        elif bone.use_connect:
            c = (colour(parent, i) + 1) % 2
        else:
            c = 2 + (colour(parent, i) + 1) % 2
        colours[bone.name] = c
        return c

    return colour


def remove_leaf_faces(me):
    """Delete the faces of material slot 1 (the Leaves) from a mesh."""
    import bmesh
    bm = bmesh.new()
    bm.from_mesh(me)
    bmesh.ops.delete(bm, geom=[f for f in bm.faces if f.material_index == 1], context='FACES')
    bm.to_mesh(me)
    bm.free()


def render_rig(preset_id: str, out: Path, tmp: Path, samples: int) -> str:
    scene = fresh_scene(samples)
    arm_ob, model = grow(preset_id)
    arm_ob.data.pose_position = 'REST'
    # Mesh pass: the bark only (leaf cards would hide the bones), framed to the bark.
    for part in build.tree_parts(arm_ob):
        remove_leaf_faces(part.data)
    place_camera(scene, mesh_points(arm_ob), RIG_SIZE, azimuth_deg=-30.0,
                 elevation_deg=ELEVATION)
    mesh_img = render_to_array(scene, tmp / "rig_mesh.png")[..., :3]
    # Bone pass: only the bones, over a transparent film, then laid over the mesh pass.
    for part in build.tree_parts(arm_ob):
        part.hide_render = True
    scene.objects["Ground"].hide_render = True
    bones = bone_mesh(arm_ob, chain_colour())
    scene.render.film_transparent = True
    bone_img = render_to_array(scene, tmp / "rig_bones.png")
    alpha = bone_img[..., 3:4] * 0.9
    ghost = mesh_img * 0.7 + 0.3 * np.array(preview.STUDIO_BACKGROUND) ** (1 / 2.2)
    composite = ghost * (1.0 - alpha) + bone_img[..., :3] * alpha
    target = out / "rig.png"
    write_png(target, composite)
    bpy.data.objects.remove(bones)
    return f"{target.name}: {len(arm_ob.data.bones)} bones over the bark"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default=str(ROOT / "docs" / "images"))
    parser.add_argument("--samples", type=int, default=16)
    parser.add_argument("--only", default="",
                        help="comma list of pictures: preset_<id>, species, wind_strip, rig, "
                        "grow_strip, calm_storm, grove_gust")
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    only = {s.strip() for s in args.only.split(",") if s.strip()}

    treegen_addon.register()
    jobs = [(f"preset_{info.id}", render_preset, info.id)
            for info in presets.list_presets(user_dir=tempfile.gettempdir() + "/treegen-none")
            if info.builtin]
    jobs += [("species", render_species_sheet, None), ("wind_strip", render_wind_strip, WIND_TREE),
             ("rig", render_rig, RIG_TREE), ("grow_strip", render_grow_strip, WIND_TREE),
             ("calm_storm", render_calm_storm, WIND_TREE),
             ("grove_gust", render_grove_gust, GUST_PRESET)]
    started = time.perf_counter()
    try:
        with tempfile.TemporaryDirectory(prefix="treegen-docs-") as tmp:
            for key, job, preset_id in jobs:
                if only and key not in only:
                    continue
                t = time.perf_counter()
                line = job(preset_id, out, Path(tmp), args.samples)
                size = (out / f"{key}.png").stat().st_size
                print(f"{line}; {size / 1024:.0f} KB, {time.perf_counter() - t:.1f} s",
                      flush=True)
    finally:
        treegen_addon.unregister()
    print(f"docs images in {out} ({time.perf_counter() - started:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
