"""--jobs N writes the same bytes as --jobs 1, FBX included (python -m treegen_addon fixes
Python's hash salt, from which Blender's FBX writer derives object ids)."""

import hashlib
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
ARGS = ["--seeds", "1-2", "--format", "glb,fbx", "--set", "wind_period=2.0", "--force"]


def run(out: Path, jobs: int):
    env = {k: v for k, v in os.environ.items() if k != "PYTHONHASHSEED"}
    env["PYTHONPATH"] = str(ROOT)
    proc = subprocess.run([sys.executable, "-m", "treegen_addon", "generate", "--out", str(out),
                           "--jobs", str(jobs), *ARGS], capture_output=True, text=True,
                          timeout=300, cwd=ROOT, env=env)
    assert proc.returncode == 0, proc.stderr
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(out.iterdir())}


def test_parallel_runs_write_identical_glb_and_fbx(tmp_path):
    # Same folder both times: the FBX records its textures' paths.
    first = run(tmp_path, 1)
    second = run(tmp_path, 2)
    assert sorted(first) == [".default_1.fbx.treegen.json", ".default_2.fbx.treegen.json",
                             "default_1.fbx", "default_1.glb", "default_2.fbx", "default_2.glb"]
    assert first == second
