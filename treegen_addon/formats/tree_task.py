"""The task a tree build receives and the result it hands back: plain dicts, so that they
cross process boundaries as they are (spawned ``--jobs`` workers, Dask tasks).

A task: ``index``, ``name``, ``preset``, ``seed``, ``params`` (a ``to_dict()`` of the
parameters), ``outputs`` ([format, final path] pairs, the formats of ``FORMATS``),
``force``, ``verbose`` and ``record`` (what every file records it was made from). A result
starts with the task's header (:func:`result_header`), then ``files`` (one manifest entry
per file) and ``status`` (``written``, ``skipped``, ``failed`` or ``conflict``); a failed
one has ``error`` (one line), ``detail`` and ``log_tail``.
"""

from __future__ import annotations

# What `treegen generate --format` offers; blender/export/writers.py has a writer for each.
FORMATS = ("glb", "gltf", "fbx", "blend", "usd", "usda", "usdc")
HEADER = ("index", "name", "preset", "seed", "params")


def result_header(task: dict) -> dict:
    """The fields every result of ``task`` starts with (whoever builds the result: the
    worker that ran it, or the runner when the worker died or the files were kept)."""
    return {key: task[key] for key in HEADER}
