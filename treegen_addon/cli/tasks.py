"""The tasks this command hands to a runner, and the results it makes itself: for a tree
whose worker died (:func:`failed_result`) and for files kept as they were. The task and
result dicts are formats/tree_task.py's; both runners (local.py, cluster.py) and run.py
import this module, and none of them imports another.

A runner is a function ``runner(trees, plan, finish, ctrl_c)``: it builds every tree of
``trees`` (each as :func:`task` describes it, with ``export.run_task``), calls
``finish(tree, result)`` in this process as each one ends (in any order; a tree whose
worker died gets :func:`failed_result`), starts no new tree once ``ctrl_c.is_set()``, and
raises KeyboardInterrupt when it stopped early. generate.py chooses the runner.
"""

from __future__ import annotations

from pathlib import Path

from ..formats import records
from ..formats.tree_task import result_header
from .plan import Plan, Tree


def task(tree: Tree, plan: Plan) -> dict:
    return {"index": tree.index, "name": tree.name, "preset": plan.label, "seed": tree.seed,
            "params": tree.params.to_dict(), "force": plan.force, "verbose": plan.verbose,
            "outputs": [(fmt, str(path)) for fmt, path in tree.outputs],
            "record": records.make_record(tree.params, plan.generator),
            "obstacles": list(plan.obstacles),
            "levels": {str(path): level for path, level in tree.levels.items()},
            "asset": ({"species": plan.label, "catalog": list(plan.catalog)}
                      if plan.catalog is not None else None)}


def header(tree: Tree, plan: Plan) -> dict:
    """The header of every result of ``tree`` (as the worker's would start)."""
    return result_header({"index": tree.index, "name": tree.name, "preset": plan.label,
                          "seed": tree.seed, "params": tree.params.to_dict()})


def failed_result(tree: Tree, plan: Plan, error: str) -> dict:
    """The result of a tree whose worker could not report one (it died). The files it
    finished before (complete: written atomically, and made from these parameters) are
    listed, so that the manifest names every file on disk."""
    files = []
    for fmt, path in tree.outputs:
        if path.is_file() and records.check(path, fmt, tree.params)[0] == records.SAME:
            files.append({"format": fmt, "path": str(path), "status": "written",
                          "bytes": path.stat().st_size})
    return dict(header(tree, plan), files=files, status="failed", error=error)


def kept_result(tree: Tree, plan: Plan) -> dict:
    """The result of a tree with nothing to build: every file kept (or in conflict)."""
    return dict(header(tree, plan), status="conflict" if tree.conflicts else "skipped",
                files=[kept_entry(*k) for k in tree.kept]
                + [conflict_entry(*c) for c in tree.conflicts])


def kept_entry(fmt, path: Path, verdict: str) -> dict:
    return {"format": fmt, "path": str(path), "status": "skipped", "reason": "exists",
            "record": verdict, "bytes": path.stat().st_size}


def conflict_entry(fmt, path: Path, diffs: list) -> dict:
    return {"format": fmt, "path": str(path), "status": "conflict",
            "reason": "made from other parameters", "bytes": path.stat().st_size,
            "differences": {name: {"file": old, "now": new} for name, old, new in diffs},
            "message": records.differences_text(diffs)}
