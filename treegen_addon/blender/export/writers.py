"""One format of one tree -> a file: Blender's exporters (glTF, FBX, USD, .blend), then the
file committed under its final name.

Every file is written under a temporary name in the output folder and renamed over the
final name (``os.replace``) only when complete, so an interrupted run never leaves a
truncated file under a final name."""

from __future__ import annotations

import contextlib
import datetime
import functools
import os
import time
from pathlib import Path

import bpy

from ...formats import failures, gltf_json, gltf_lod, gltf_physics, records
from .. import clip_tracks, collision
from ..materials import fbx_opacity_links
from .levels import levels_by_tree, only_level
from .options import fbx_options, gltf_options
from .usd import write_usd

GLTF_ANIMATION_NAME = "Wind"
# FBX headers carry a creation time; a fixed one makes the bytes repeatable.
FBX_CREATION_TIME = datetime.datetime(2000, 1, 1, 0, 0, 0)


@contextlib.contextmanager
def _renamed(block, name: str):
    """``block`` called ``name`` for the duration (glTF and FBX name the clip after the
    action)."""
    if block is None:
        yield
        return
    old = block.name
    block.name = name
    try:
        yield
    finally:
        block.name = old


@contextlib.contextmanager
def _gltf_embedded_allowed():
    """GLTF_EMBEDDED is offered only when the add-on preference allows it."""
    addon = bpy.context.preferences.addons.get("io_scene_gltf2")
    prefs = addon.preferences if addon is not None else None
    if prefs is None or not hasattr(prefs, "allow_embedded_format"):
        yield
        return
    old = prefs.allow_embedded_format
    prefs.allow_embedded_format = True
    try:
        yield
    finally:
        prefs.allow_embedded_format = old


def write_gltf(path: Path, fmt: str, arm_ob, level: int | None = None) -> None:
    """The tree as glTF (with ``level``: that level of detail alone, see levels.py). A
    rig with only TreeGen's clips (axis-angle wind: one angle curve
    per bone; Grow: uniform scale keys; the first clip active, the others on TreeGen's
    muted NLA tracks) is exported without animation and gets its clips from ``gltf_clip``,
    one named animation each - quaternion keys at TreeGen's key times; Blender's exporter
    would sample axis-angle bones every frame. Anything else (a rig the user keyed
    further, for instance) goes through Blender's exporter with animation, sampled every
    frame when a pose bone is not in quaternion mode: unsampled, the exporter turns an
    angle-only axis-angle curve into wrong rotations (measured: 0.5 off). A file of every
    level gets them as MSFT_lod on LOD0 (formats/gltf_lod.py), so that a viewer without
    the extension shows the full-detail tree alone."""
    from ...formats import gltf_clip, gltf_tangents
    clips = clip_tracks.export_clips(arm_ob) if not _other_animation(arm_ob) else None
    options = gltf_options(fmt)
    # The capsules belong to the full-detail mesh: a per-level file has them with LOD0.
    capsules = collision.capsules_in_tree_space(arm_ob) if not level else []
    if level is not None:
        options["use_selection"] = True
    if capsules:    # render-hidden: kept out as meshes, added as OMI physics shapes below
        options["use_renderable"] = True
    if clips is not None:
        options["export_animations"] = False
    elif any(b.rotation_mode != 'QUATERNION' for b in arm_ob.pose.bones):
        options["export_force_sampling"] = True
    with (_clips_renamed(arm_ob), _gltf_embedded_allowed(),
          only_level(level) if level is not None else contextlib.nullcontext()):
        result = bpy.ops.export_scene.gltf(filepath=str(path), **options)
    _check(result, "glTF exporter")
    # MikkTSpace leaves a zero tangent where a branch tip's UVs collapse (a validator error).
    gltf_tangents.repair_zero_tangents(path, fmt)
    if clips is not None:
        render = bpy.context.scene.render
        gltf_clip.add_clips(path, fmt, clips, render.fps / render.fps_base)
    if len([b for b in arm_ob.data.bones if b.parent is None]) > 1:
        # Several trunks: the exporter keeps the armature node and hangs the meshes on it.
        gltf_json.edit(path, fmt, gltf_json.hoist_skinned_meshes)
    if capsules:
        gltf_json.edit(path, fmt, lambda doc: gltf_physics.add_capsules(doc, capsules))
    trees = levels_by_tree() if level is None else []
    if any(len(levels) > 1 for levels in trees):
        gltf_json.edit(path, fmt, lambda doc: gltf_lod.add_msft_lod(doc, trees))


@contextlib.contextmanager
def _clips_renamed(arm_ob):
    """Every clip's action called by its export name for the duration (glTF and FBX name
    the clip after the action): Wind for the one default loop, else Calm, Storm, ..."""
    with contextlib.ExitStack() as stack:
        for action, name in clip_tracks.renamed_for_export(arm_ob):
            stack.enter_context(_renamed(action, name))
        yield


def _other_animation(arm_ob) -> bool:
    """Whether anything but ``arm_ob`` carries animation (an action, NLA tracks or
    drivers) that the exporter would write."""
    for collection in (bpy.data.objects, bpy.data.meshes, bpy.data.armatures,
                       bpy.data.materials, bpy.data.shape_keys, bpy.data.node_groups,
                       bpy.data.cameras, bpy.data.lights, bpy.data.worlds):
        for block in collection:
            adt = getattr(block, "animation_data", None)
            if block == arm_ob or adt is None:
                continue
            if adt.action is not None or len(adt.nla_tracks) or len(adt.drivers):
                return True
    return False


@contextlib.contextmanager
def _fbx_fixed_time():
    """The FBX writer stamps the header with now(); its header function takes the time
    as a parameter, so we pass a constant one while our export runs."""
    try:
        from io_scene_fbx import export_fbx_bin
    except ImportError:
        yield
        return
    original = export_fbx_bin.fbx_header_elements
    export_fbx_bin.fbx_header_elements = functools.partial(original, time=FBX_CREATION_TIME)
    try:
        yield
    finally:
        export_fbx_bin.fbx_header_elements = original


@contextlib.contextmanager
def _packed_images_with_file_names():
    """Packed images without a file path (our generated textures) get ``//<name>.png`` for
    the export, so the FBX's embedded textures carry an extension engines recognise."""
    changed = []
    for image in bpy.data.images:
        if image.packed_file is not None and not image.filepath_raw:
            changed.append(image)
            image.filepath_raw = f"//{bpy.path.clean_name(image.name)}.png"
    try:
        yield
    finally:
        for image in changed:
            image.filepath_raw = ""


def write_fbx(path: Path, fmt: str, arm_ob, level: int | None = None) -> None:
    """The tree as FBX (with ``level``: that level of detail alone, see levels.py)."""
    options = fbx_options()
    if level is not None:
        options["use_selection"] = True
    with (_clips_renamed(arm_ob), _fbx_fixed_time(),
          _packed_images_with_file_names(), fbx_opacity_links(),
          only_level(level) if level is not None else contextlib.nullcontext()):
        result = bpy.ops.export_scene.fbx(filepath=str(path), **options)
    _check(result, "FBX exporter")


def write_blend(path: Path, fmt: str, arm_ob) -> None:
    # Absolute: Blender 4.2 resolves a relative path against $PWD, which need not be the
    # process's working folder (a parent shell's, or a wrapper's).
    result = bpy.ops.wm.save_as_mainfile(filepath=os.path.abspath(path), copy=True,
                                         compress=True,
                                         check_existing=False, relative_remap=False)
    _check(result, "save_as_mainfile")


def write_asset(path: Path, fmt: str, arm_ob, *, name: str, species: str,
                catalog: list) -> None:
    """The export scene as an asset file (``--asset-library``): the tree's objects in one
    collection ``name``, marked as an asset with its tags, catalog and a rendered preview
    (blender/asset.py), saved as a copy (compressed)."""
    from .. import asset
    coll = asset.collect_scene(bpy.context.scene, name)
    asset.mark(coll, arm_ob, species=species, catalog=tuple(catalog))
    asset.set_preview(coll, asset.render_preview(coll, arm_ob))
    write_blend(path, fmt, arm_ob)


def _check(result, what: str) -> None:
    if 'FINISHED' not in result:
        raise RuntimeError(f"{what} returned {sorted(result)}")


WRITERS = {"glb": write_gltf, "gltf": write_gltf, "fbx": write_fbx, "blend": write_blend,
           "usd": write_usd, "usda": write_usd, "usdc": write_usd, "asset": write_asset}


def temp_path(final: Path, fmt: str) -> Path:
    """A temporary name beside ``final`` that the exporter accepts as is: glTF forces its
    own extension; the FBX writer names its texture folder after the file's stem, so the
    stem stays the final one (``oak_1.tmp123-fbx`` -> ``oak_1.fbm``); USD picks its
    encoding by the extension, so it keeps it."""
    tag = f"tmp{os.getpid()}"
    if fmt in ("glb", "gltf", "usd", "usda", "usdc"):
        return final.with_name(f".{final.stem}.{tag}{final.suffix}")
    return final.with_name(f"{final.stem}.{tag}-{fmt}")


def write_output(fmt: str, final: Path, arm_ob, *, force: bool,
                 record: dict | None = None, level: int | None = None,
                 asset: dict | None = None) -> dict:
    """Export one format to a temporary name and rename it over ``final``, with ``record``
    (what the file was made from, see formats/records.py) inside a glTF file before the rename or
    in a sidecar after it; with ``level``, that level of detail alone; ``asset`` (species,
    catalog) for the "asset" writer. Returns the file's manifest entry (status written /
    skipped)."""
    tmp = temp_path(final, fmt)
    started = time.perf_counter()
    try:
        if level is not None:
            WRITERS[fmt](tmp, fmt, arm_ob, level=level)
        elif fmt == "asset":
            WRITERS[fmt](tmp, fmt, arm_ob, name=final.stem, **asset)
        else:
            WRITERS[fmt](tmp, fmt, arm_ob)
        if not tmp.is_file():
            raise RuntimeError(f"the {fmt} exporter wrote no file")
        if record is not None and fmt in records.EMBEDDED:
            records.embed_in_gltf(tmp, fmt, record)
        if not force and final.exists():  # appeared while we were building
            return {"format": fmt, "path": str(final), "status": "skipped",
                    "reason": "exists"}
        if final.is_file() and not final.stat().st_mode & 0o222:
            raise failures.ReadOnlyFile(final)  # os.replace would not ask (root neither)
        os.replace(tmp, final)
    finally:
        _remove(tmp)
    if record is not None and fmt not in records.EMBEDDED:
        records.write_sidecar(final, record)
    return {"format": fmt, "path": str(final), "status": "written",
            "bytes": final.stat().st_size, "seconds": round(time.perf_counter() - started, 3)}


def _remove(path: Path) -> None:
    try:
        path.unlink()
    except FileNotFoundError:
        pass
