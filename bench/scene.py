"""Blender's side of every measuring module: a clean factory scene with the add-on
registered from source, the tree the operator made, Blender's messages kept out of the
tables, and a clean exit."""

from __future__ import annotations

import contextlib
import sys

import common  # noqa: F401  (first: puts the repository root on sys.path)

import bpy  # noqa: E402

import treegen_addon  # noqa: E402
from treegen_addon.blender import export  # noqa: E402


def clean_scene():
    """An empty factory scene. The add-on registered from source survives it (checked)."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    if not hasattr(bpy.types, "OBJECT_OT_treegen_add"):
        treegen_addon.register()


def register_addon():
    if not hasattr(bpy.types, "OBJECT_OT_treegen_add"):
        treegen_addon.register()
    clean_scene()
    if not hasattr(bpy.types, "OBJECT_OT_treegen_add") or not hasattr(bpy.types.Object, "treegen"):
        raise RuntimeError("TreeGen is not registered after read_factory_settings")


def tree_objects():
    """The armature the operator just made (the active object) and its mesh objects."""
    arm = bpy.context.view_layer.objects.active
    meshes = [c for c in arm.children if c.type == 'MESH']
    return arm, meshes


@contextlib.contextmanager
def quiet():
    """Blender's and the exporters' own messages go to a temporary file while the block
    runs (export.captured_output); they are printed if the block fails."""
    with export.captured_output() as text:
        try:
            yield
        except BaseException as err:
            failure, log = err, text()
        else:
            failure = None
    if failure is not None:
        sys.stderr.write(log[-4000:])
        raise failure


def exit_process(rc: int):
    """Leave with status ``rc`` at once: the bpy 4.2 and 4.5 modules crash (or hang) at exit
    once classes were registered (blender/export/process.py); 5.0 and later would exit
    cleanly either way."""
    export.exit_now(rc)
