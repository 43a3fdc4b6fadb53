"""A tree task (formats/tree_task.py) run in this process: build the tree, write its
outputs, and say what happened - with what Blender printed captured on the way."""

from __future__ import annotations

import contextlib
import os
import tempfile
import time
from pathlib import Path

from ...core.grove import is_grove
from ...core.params import TreeGrowthProperties
from ...formats import failures
from ...formats.obstacle_files import read_obstacles
from ...formats.tree_task import result_header
from .scene import build, grove_scenes, tree_counts
from .writers import write_output


@contextlib.contextmanager
def captured_output(enabled: bool = True):
    """Send what Blender and its exporters print (fds 1 and 2, Python and C alike) to a
    temporary file while the block runs; yields a function returning that text."""
    if not enabled:
        yield lambda: ""
        return
    import sys
    for stream in (sys.stdout, sys.stderr):
        stream.flush()
    log = tempfile.TemporaryFile(mode="w+b")
    saved = [os.dup(1), os.dup(2)]
    try:
        os.dup2(log.fileno(), 1)
        os.dup2(log.fileno(), 2)

        def text() -> str:
            for stream in (sys.stdout, sys.stderr):
                stream.flush()
            log.seek(0)
            return log.read().decode("utf-8", "replace")

        yield text
    finally:
        for stream in (sys.stdout, sys.stderr):
            stream.flush()
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in saved:
            os.close(fd)
        log.close()


def run_task(task: dict) -> dict:
    """Build one tree and write its outputs. ``task``: index, name, preset, seed, params
    (a to_dict() of the parameters), outputs [(format, final path)], force, verbose,
    record (what every file records it was made from; optional), levels ({final path:
    level of detail} of the files that hold one level alone; optional), asset ({species,
    catalog} for the "asset" output of --asset-library; optional).
    Never raises for a failure of this tree: the result says what happened (``error``, one
    line; ``detail``, the traceback; ``stops_batch`` when every later tree would fail too)."""
    started = time.perf_counter()
    result = dict(result_header(task), files=[], status="written")
    fmt = final = None
    with captured_output(not task.get("verbose")) as log_text:
        try:
            params = TreeGrowthProperties.from_dict(task["params"])
            obstacles = read_obstacles(task["obstacles"]) if task.get("obstacles") else None
            levels = task.get("levels", {})
            for outputs, arm_ob, counts in _scenes(task, params, obstacles):
                result.setdefault("counts", counts)
                for fmt, final in outputs:
                    result["files"].append(write_output(fmt, Path(final), arm_ob,
                                                        force=task["force"],
                                                        record=task.get("record"),
                                                        level=levels.get(final),
                                                        asset=task.get("asset")))
            fmt = final = None
        except Exception as err:  # one tree failing must not stop the batch (see failures)
            failure = failures.describe(err, writing=final, writer=fmt)
            result.update(status="failed", error=failure.message, detail=failure.detail,
                          log_tail=_tail(log_text()))
            if failure.stops_batch:
                result["stops_batch"] = True
    if result["status"] == "written" and result["files"] and all(
            f["status"] == "skipped" for f in result["files"]):
        result["status"] = "skipped"
    result["seconds"] = round(time.perf_counter() - started, 3)
    return result


def _scenes(task: dict, params, obstacles):
    """(outputs, armature the writers export, counts) per scene to export: the one tree; a
    grove's trees together; or each grove tree with its ``<name>_<i>`` files."""
    if not is_grove(params):
        arm_ob, model = build(params, obstacles)
        yield task["outputs"], arm_ob, tree_counts(arm_ob, model)
        return
    for index, trees in grove_scenes(params, obstacles):
        arm_ob, model = trees[0]
        counts = dict(tree_counts(arm_ob, model), grove_trees=len(trees) if index is None else 1)
        if index is None:
            yield task["outputs"], arm_ob, counts
        else:
            stem = f"{task['name']}_{index + 1}"
            yield [(f, p) for f, p in task["outputs"] if Path(p).stem == stem], arm_ob, counts


def _tail(text: str, lines: int = 20) -> str:
    return "\n".join(text.strip().splitlines()[-lines:])
