"""One tree -> files on disk: an empty scene, the tree, then Blender's own exporters.

This is the work of ``treegen generate`` for one tree; the CLI runs it in its own process
(``--jobs 1``) or in spawned worker processes (``--jobs N``), and both give the same bytes
for the same task. Everything here starts from ``read_factory_settings(use_empty=True)``,
which also disables enabled extensions - so nothing relies on the add-on being registered:
the blender/ build functions are called directly and only the PropertyGroup that
``create_tree`` writes (``Object.treegen``) is registered, once per process.

Formats (``FORMATS``):

* ``glb`` / ``gltf``: ``bpy.ops.export_scene.gltf`` - one skin; TreeGen's axis-angle wind
  is left out of that export and written by ``gltf_clip`` as one rotation channel per bone
  at TreeGen's key times (first and last keys equal: the loop closes), the clip named
  ``Wind``; a rig the user animated further goes through the exporter's own animation
  export instead (see write_gltf). ``gltf`` is the embedded variant (one JSON file, data
  URIs).
* ``fbx``: ``bpy.ops.export_scene.fbx`` with the settings Unity and Unreal import as a
  skinned, animated mesh, textures embedded.
* ``blend``: a copy of the scene with ``save_as_mainfile(copy=True)``.
* ``usd`` / ``usda`` / ``usdc``: ``bpy.ops.wm.usd_export`` - a UsdSkel skeleton, the
  meshes bound to it, the wind sampled each frame as its SkelAnimation, UsdPreviewSurface
  materials reading the PNGs write_usd puts in ``textures/`` (see usd.py).

Every file is written under a temporary name in the output folder and renamed over the
final name (``os.replace``) only when complete, so an interrupted run never leaves a
truncated file under a final name. Exporter options are filtered by what the running
Blender's operator has (``get_rna_type().properties``): option names differ between 4.2
and 5.0, and a name that does not exist would be an error.

Reproducibility: the same task gives byte-identical .glb/.gltf files in any process. FBX:
the header's CreationTimeStamp is pinned (``FBX_CREATION_TIME``); object ids come from
Python's ``hash()`` of names, which is salted per process unless ``PYTHONHASHSEED`` is set
(``python -m treegen_addon`` sets it, see __main__.py), and embedded texture paths name the
output folder - so FBX bytes repeat with the same ``PYTHONHASHSEED`` and folder. .blend files embed memory addresses and are not compared.
"""

from .options import FBX_WANTED, GLTF_WANTED, fbx_options, gltf_options
from .process import exit_now, worker_init
from .scene import build, ensure_properties, reset_scene, tree_counts
from .task import captured_output, run_task
from .writers import (FBX_CREATION_TIME, GLTF_ANIMATION_NAME, WRITERS, temp_path,
                      write_blend, write_fbx, write_gltf, write_output)
from .usd import write_usd

__all__ = ["FBX_WANTED", "GLTF_WANTED", "fbx_options", "gltf_options", "exit_now",
           "worker_init", "build", "ensure_properties", "reset_scene", "tree_counts",
           "captured_output", "run_task", "FBX_CREATION_TIME", "GLTF_ANIMATION_NAME",
           "WRITERS", "temp_path", "write_blend", "write_fbx", "write_gltf", "write_output",
           "write_usd"]
