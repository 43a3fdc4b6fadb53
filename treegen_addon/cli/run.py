"""Running a plan: the trees whose files already exist are reported as they are, the others
go to a runner (tasks.py says what a runner does; generate.py chooses it), which builds
them and hands back one result per tree; progress is one line per tree and Ctrl-C lets the
trees in progress finish.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from ..formats import records
from .common import PROG, UsageError
from .plan import Plan
from .tasks import kept_entry, kept_result


def require_bpy():
    try:
        import bpy  # noqa: F401
    except ImportError:
        raise UsageError("generate needs Blender: run `blender -b -c treegen generate ...` "
                         "with the extension enabled, or use a Python with the bpy module "
                         "(pip install bpy)") from None


class Progress:
    """One stderr line per tree: ``[3/50] broadleaf_3.glb  0.41 s  ETA 19 s``."""

    def __init__(self, total: int, to_build: int, jobs: int, quiet: bool,
                 verbose: bool = False):
        self.total, self.to_build, self.jobs, self.quiet = total, to_build, jobs, quiet
        self.verbose = verbose
        self.done = self.built = 0
        self.started = time.perf_counter()

    def _eta(self) -> str:
        remaining = self.to_build - self.built
        if remaining <= 0 or self.built == 0:
            return ""
        per_tree = (time.perf_counter() - self.started) / self.built
        return f"  ETA {per_tree * remaining:.0f} s"

    def report(self, result: dict, built: bool) -> None:
        self.done += 1
        self.built += built
        files = " ".join(Path(f["path"]).name for f in result["files"]) or result["name"]
        if result["status"] == "failed":   # one line; the traceback only with --verbose
            line = f"{result['name']}  FAILED  {result.get('error', '')}"
            if self.verbose and result.get("detail"):
                line += "\n  " + result["detail"].strip().replace("\n", "\n  ")
        elif result["status"] == "conflict":
            line = f"{files}  CONFLICT  {conflict_text(result)}"
        elif result["status"] == "skipped":
            same = all(f.get("record") == records.SAME for f in result["files"])
            line = f"{files}  skipped (" + (
                "exists, made from the same parameters)" if same
                else "exists; --force replaces it)")
        else:
            kept = [Path(f["path"]).name for f in result["files"] if f["status"] == "skipped"]
            written = " ".join(Path(f["path"]).name for f in result["files"]
                               if f["status"] == "written")
            line = f"{written}  {result['seconds']:.2f} s{self._eta()}"
            if kept:
                line += f"  (kept {' '.join(kept)})"
        if not self.quiet or result["status"] in ("failed", "conflict"):
            print(f"[{self.done}/{self.total}] {line}", file=sys.stderr, flush=True)


def conflict_text(result: dict) -> str:
    """Why a tree is in conflict: how its existing files' parameters differ (files named
    when they differ in different ways)."""
    groups = {}
    for f in result["files"]:
        if f["status"] == "conflict":
            groups.setdefault(f["message"], []).append(Path(f["path"]).name)
    if len(groups) == 1:
        (message,) = groups
        text = f"made from other parameters ({message})"
    else:
        text = "; ".join(f"{' '.join(names)} made from other parameters ({message})"
                         for message, names in groups.items())
    return text + "; nothing written (--force replaces the files)"


def run_plan(plan: Plan, open_runner) -> tuple[list, bool, str | None]:
    """Build and write every tree with the runner ``open_runner(plan, count)`` gives (a
    context manager); (results by index, interrupted by Ctrl-C, why the batch stopped by
    itself: the failure every later tree would share, such as a full disk)."""
    to_build = [t for t in plan.trees if t.outputs]
    with open_runner(plan, len(to_build)) as runner:
        return _run(plan, to_build, runner)


def _run(plan: Plan, to_build: list, runner) -> tuple[list, bool, str | None]:
    if plan.asset_library is not None:
        _file_the_catalog(plan)
    plan.out.mkdir(parents=True, exist_ok=True)
    progress = Progress(len(plan.trees), len(to_build), plan.jobs, plan.quiet, plan.verbose)
    results = {}
    for tree in plan.trees:
        if not tree.outputs:
            results[tree.index] = kept_result(tree, plan)
            progress.report(results[tree.index], built=False)

    def finish(tree, result):
        result["files"] = [kept_entry(*k) for k in tree.kept] + result["files"]
        results[tree.index] = result
        progress.report(result, built=True)
        if result.pop("stops_batch", False):
            ctrl_c.stop_for(result["error"])

    interrupted = False
    ctrl_c = CtrlC()
    try:
        runner(to_build, plan, finish, ctrl_c)
    except KeyboardInterrupt:
        interrupted = ctrl_c.reason is None
    finally:
        ctrl_c.restore()
    return [results[k] for k in sorted(results)], interrupted, ctrl_c.reason


def _file_the_catalog(plan: Plan) -> None:
    """The asset library's folder, and the species' catalog merged into its catalog file
    (the user's catalogs kept), before the first asset refers to it."""
    from ..formats import asset_catalogs
    try:
        plan.asset_library.mkdir(parents=True, exist_ok=True)
        asset_catalogs.update(plan.asset_library, [plan.catalog])
    except (OSError, asset_catalogs.CatalogError) as err:
        raise UsageError(f"--asset-library: {str(plan.asset_library)!r}: "
                         f"{getattr(err, 'strerror', None) or err}") from None


class CtrlC:
    """Ctrl-C during a batch: the first one lets the trees in progress finish (so every
    file on disk is complete and in the manifest) and stops the batch after them; a second
    one stops at once, as a KeyboardInterrupt. A failure that every later tree would share
    (a full disk) stops the batch the same way, through :meth:`stop_for`."""

    def __init__(self):
        import signal
        self._signal = signal
        self._seen = False
        self.reason = None
        try:
            self._previous = signal.signal(signal.SIGINT, self._handle)
        except ValueError:   # not the main thread: leave Python's default in place
            self._previous = None

    def _handle(self, signum, frame):
        if self._seen:
            raise KeyboardInterrupt
        self._seen = True
        print(f"{PROG}: interrupted: finishing the trees in progress (Ctrl-C again to stop "
              "at once)", file=sys.stderr, flush=True)

    def stop_for(self, reason: str) -> None:
        if self.reason is None:
            self.reason = reason

    def is_set(self) -> bool:
        return self._seen or self.reason is not None

    def restore(self):
        if self._previous is not None:
            self._signal.signal(self._signal.SIGINT, self._previous)

