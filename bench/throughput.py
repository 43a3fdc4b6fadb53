"""Batch throughput of ``treegen generate``: trees per second for ``--jobs 2`` and for
``--cluster local:2`` (a Dask LocalCluster of two worker processes) on W-default (the
default tree, seeds 1-20, written as .glb), each a fresh command in a fresh folder.

    python bench/throughput.py             # alone; bench/bench.py runs it too (--batch)

Two numbers per mode: ``wall`` (the whole command, Python and bpy start-up and the
cluster's start included, as a user waits for it) and ``run`` (the manifest's
``summary.seconds``: from the first tree to the last, cluster start included). Written to
``out/bench-batch.json`` as ``{"workload": "W-default", "trees": 20, "cpus": ...,
"modes": {"--jobs 2": {"wall_s", "run_s", "trees_per_s", "run_trees_per_s"}, ...}}``.
A mode that cannot run (no Dask installed) is recorded with its ``error``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from common import ROOT, write_json

SEEDS = "1-20"
MODES = {"--jobs 2": ["--jobs", "2"], "--cluster local:2": ["--cluster", "local:2"]}


def run_mode(args: list, out: Path) -> dict:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    manifest = out / "manifest.json"
    started = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "treegen_addon", "generate", "--seeds", SEEDS,
                           "--format", "glb", "--out", str(out), "--manifest", str(manifest),
                           "--quiet", *args], cwd=ROOT, env=env, capture_output=True, text=True,
                          timeout=1800)
    wall = time.perf_counter() - started
    if proc.returncode != 0:
        return {"error": f"exit status {proc.returncode}: {proc.stderr.strip()[-500:]}"}
    summary = json.loads(manifest.read_text())["summary"]
    trees = summary["written"]
    return {"wall_s": round(wall, 3), "run_s": summary["seconds"],
            "trees_per_s": round(trees / wall, 3),
            "run_trees_per_s": round(trees / summary["seconds"], 3)}


def measure(out_dir: Path, log=print) -> dict:
    result = {"workload": "W-default", "trees": 20, "format": "glb", "cpus": os.cpu_count(),
              "load_average_1min": os.getloadavg()[0], "modes": {}}
    with tempfile.TemporaryDirectory() as tmp:
        for name, args in MODES.items():
            log(f"batch throughput: {name} (W-default, seeds {SEEDS})")
            result["modes"][name] = run_mode(args, Path(tmp) / name.strip("-").replace(" ", "_")
                                             .replace(":", "_"))
    write_json(out_dir / "bench-batch.json", result)
    return result


def table(result: dict) -> str:
    lines = [f"== batch throughput, W-default ({result['trees']} trees, .glb, "
             f"{result['cpus']} cpus)",
             f"{'mode':20} {'trees/s':>8} {'wall':>8} {'run trees/s':>12} {'run':>8}"]
    for name, m in result["modes"].items():
        if "error" in m:
            lines.append(f"{name:20} {m['error']}")
        else:
            lines.append(f"{name:20} {m['trees_per_s']:8.2f} {m['wall_s']:7.1f}s "
                         f"{m['run_trees_per_s']:12.2f} {m['run_s']:7.1f}s")
    return "\n".join(lines)


if __name__ == "__main__":
    print(table(measure(ROOT / "out")))
