"""The task a tree build receives and the result it hands back: plain dicts, so that they
cross process boundaries as they are (spawned ``--jobs`` workers, Dask tasks).

A task: ``index``, ``name``, ``preset``, ``seed``, ``params`` (a ``to_dict()`` of the
parameters), ``outputs`` ([format, final path] pairs, the formats of ``FORMATS``),
``force``, ``verbose``, ``record`` (what every file records it was made from) and
``levels`` (``--lod-files per-level``: {final path: level of detail it holds}) and
``asset`` (``--asset-library``: {species, catalog} of the "asset" output, a .blend in the
library). A result
starts with the task's header (:func:`result_header`), then ``files`` (one manifest entry
per file) and ``status`` (``written``, ``skipped``, ``failed`` or ``conflict``); a failed
one has ``error`` (one line), ``detail`` and ``log_tail``.
"""

from __future__ import annotations

# What `treegen generate --format` offers; blender/export/writers.py has a writer for each.
FORMATS = ("glb", "gltf", "fbx", "blend", "usd", "usda", "usdc")
# The output `--asset-library DIR` adds: DIR/<name>.blend, the tree marked as an asset.
ASSET_OUTPUT = "asset"
HEADER = ("index", "name", "preset", "seed", "params")


def result_header(task: dict) -> dict:
    """The fields every result of ``task`` starts with (whoever builds the result: the
    worker that ran it, or the runner when the worker died or the files were kept)."""
    return {key: task[key] for key in HEADER}

# The formats `--lod-files per-level` writes one file per level of detail of (the writers
# that export a selection); the others keep every level in one file.
LEVEL_FORMATS = ("glb", "gltf", "fbx")
LOD_FILES = ("one", "per-level")


def level_file_name(name: str, level: int, fmt: str) -> str:
    """The file of one level of detail: ``<name>_LOD<level>.<fmt>``."""
    return f"{name}_LOD{level}.{fmt}"
