"""One tree -> a USD file (``usd`` crate, ``usda`` text, ``usdc`` crate) through Blender's
own exporter, with the options of options.USD_WANTED, and the tree's other clips added by
usd_clips.py; writers.py commits it under its final name like every format."""

from __future__ import annotations

import contextlib
import hashlib
from pathlib import Path

import bpy

from ...formats import files
from .. import collision
from . import usd_clips
from .options import usd_options
from .scene import wind_action

USD_TEXTURES = "textures"       # the folder beside a USD file that its materials read


@contextlib.contextmanager
def _usd_textures(folder: Path):
    """Each packed image written to ``folder``/textures/<name>_<sha256[:8]>.png and its
    path pointed there for the export (the content in the name: trees that share a texture
    share the file, different ones never overwrite each other)."""
    changed = []
    for image in bpy.data.images:
        packed = image.packed_file
        if packed is None:
            continue
        data = bytes(packed.data)
        name = f"{bpy.path.clean_name(image.name)}_{hashlib.sha256(data).hexdigest()[:8]}.png"
        target = folder / USD_TEXTURES / name
        if not target.is_file() or target.read_bytes() != data:
            target.parent.mkdir(exist_ok=True)
            files.atomic_write(target, data)
        changed.append((image, image.filepath_raw))
        image.filepath_raw = str(target)
    try:
        yield
    finally:
        for image, old in changed:
            image.filepath_raw = old


@contextlib.contextmanager
def _closing_frame_included(arm_ob):
    """The scene's range up to the wind action's closing key (the range stops a frame short
    of it so that playback wraps), so the sampled SkelAnimation ends where it starts."""
    scene = bpy.context.scene
    action = wind_action(arm_ob)
    old = scene.frame_end
    if action is not None and action.use_frame_range:
        scene.frame_end = int(round(action.frame_end))
    try:
        yield
    finally:
        scene.frame_end = old


def write_usd(path: Path, fmt: str, arm_ob) -> None:
    """The tree through Blender's USD exporter (options.USD_WANTED): the wind, axis-angle
    in Blender, goes out as the exporter samples it, a SkelAnimation key every frame; the
    collision capsules stay out (USD has no Unreal naming convention to give them). A tree
    with several clips gets the others as SkelAnimations of their own, bound through the
    variant set ``clip`` (usd_clips.py); a tree with one clip is the exporter's file as
    it is. Where that cannot be done (bpy 4.2 has no pxr module) this fails before
    anything is written, rather than leave the clips out."""
    trees = usd_clips.trees_with_clips()
    if trees:
        usd_clips.usd_module()          # raises, saying why, where Blender has none
    with (_closing_frame_included(arm_ob), _usd_textures(path.parent),
          collision.out_of_the_scene(arm_ob)):
        result = bpy.ops.wm.usd_export(filepath=str(path), **usd_options())
    if 'FINISHED' not in result:
        raise RuntimeError(f"USD exporter returned {sorted(result)}")
    if trees:
        usd_clips.add_clips(path, trees)
