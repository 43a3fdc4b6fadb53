"""The life of a process that imported the bpy module and builds trees: a worker's set-up,
and an exit that the bpy module survives."""

from __future__ import annotations

import os

import bpy

from .scene import ensure_properties


def worker_init() -> None:
    """Initializer of a spawned worker process: register what builds need, and end the
    process with :func:`exit_now` (see there) once it is done."""
    import atexit
    ensure_properties()
    atexit.register(exit_now, 0)  # runs first (last registered), after the pool's cleanup


def exit_now(code: int) -> None:
    """End a process that imported the bpy module, skipping C++ static destructors.

    The bpy 4.2 module crashes at exit (SIGSEGV, status 139 instead of ours) once any class
    with Python methods was registered: Blender's SpaceType destructors run after Python is
    finalized and call back into it (bpy_class_free -> PyGILState_Ensure). bpy 4.5 does the
    same, and after a tree was built it can hang there instead of crashing (measured on
    4.5.18: a child that built one tree and returned from its script never ended); 5.0 and
    5.3 exit cleanly. Python's own
    exit handlers have run by the time this is called (or are run here); Blender's session
    temp folder, which a normal exit removes, is removed here."""
    import atexit
    import shutil
    import sys
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    atexit.unregister(exit_now)
    atexit._run_exitfuncs()
    tempdir = bpy.app.tempdir
    if tempdir and os.path.basename(os.path.normpath(tempdir)).startswith("blender_"):
        shutil.rmtree(tempdir, ignore_errors=True)
    os._exit(code)
