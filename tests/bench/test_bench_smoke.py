"""Smoke test of the benchmark: bench/bench.py --quick runs and writes bench.json with the
documented keys. Timings are not asserted (speed is measured, not tested)."""

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
COUNT_KEYS = ("nodes", "branches", "bones", "fronds", "vertices", "triangles")
STAGES = ("core_grow", "core_skeleton", "core_mesh", "core_wind", "core_total",
          "op_armature", "op_mesh", "op_mesh_weights", "op_mesh_faces", "op_materials",
          "op_action", "op_total", "wind_frame", "export_glb", "export_usd", "core_colliders",
          "floor_mesh", "floor_bones", "floor_weights", "floor_keys", "floor_total")
SUMMARY_KEYS = ("median", "min", "max", "n")


def test_bench_quick_writes_documented_json(tmp_path):
    proc = subprocess.run([sys.executable, str(ROOT / "bench" / "bench.py"), "--quick",
                           "--out", str(tmp_path)],
                          cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert "op_total" in proc.stdout  # the table was printed

    entries = json.loads((tmp_path / "bench.json").read_text())
    assert isinstance(entries, list) and len(entries) == 1
    entry = entries[0]
    assert entry["workload"] == "W-default"
    assert entry["blender_version"]
    assert entry["n"] == 2
    for key in COUNT_KEYS:
        assert entry["counts"][key] > 0, key
    for stage in STAGES:
        s = entry["stages"][stage]
        for key in SUMMARY_KEYS:
            assert s[key] > 0, (stage, key, s)
        assert s["n"] == 2 or stage in ("export_glb", "export_usd")
        assert s["min"] <= s["median"] <= s["max"]
    assert entry["ratio_over_floor"]["median"] > 0
    assert all(isinstance(t["met"], bool) for t in entry["targets"])


def test_presets_table_writes_documented_json(tmp_path):
    """bench/presets.py on two presets: each row has the documented keys, the phases are
    times that fit inside their Regenerate, and the tree's counts are the preset's."""
    proc = subprocess.run([sys.executable, str(ROOT / "bench" / "presets.py"),
                           "--presets", "palm,lab_tree", "--out", str(tmp_path)],
                          cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert "regen" in proc.stdout and "lab_tree" in proc.stdout
    doc = json.loads((tmp_path / "bench-presets.json").read_text())
    assert list(doc["presets"]) == ["palm", "lab_tree"] and doc["regen_runs"] == 5
    for row in doc["presets"].values():
        assert row["add_cold"] > 0 and row["add"] > 0 and row["frame"] > 0
        assert 0 < row["regen_min"] <= row["regen"]
        phases = row["regen_phases"]
        assert set(phases) == {"growth", "foliage", "mesh_arrays", "blender_writes",
                               "view_layer", "other"}
        assert phases["growth"] > 0 and phases["blender_writes"] > 0
        assert sum(v for k, v in phases.items() if k != "other") <= row["regen"] * 1.5
    from treegen_addon.core import build_tree
    from treegen_addon.formats import presets
    for preset_id, row in doc["presets"].items():
        stats = build_tree(presets.load_preset(preset_id)).stats
        assert (row["triangles"], row["bones"]) == (stats["triangles"], stats["bones"])
