"""Determinism across Blender versions: the core gives the same arrays, bit for bit, under
every Blender line of the test matrix (each venv has its own bpy wheel and numpy build).

`make test` creates both venvs before running the suite, so both interpreters exist here.
"""

import pathlib
import subprocess

ROOT = pathlib.Path(__file__).resolve().parents[2]
PYTHONS = [ROOT / ".venv" / "bin" / "python", ROOT / ".venv42" / "bin" / "python"]

DIGEST = r"""
import hashlib, bpy
from treegen_addon.core import TreeGrowthProperties, build_tree
h = hashlib.sha256()
for kw in ({}, {"seed": 9, "initial_branch_count": 3, "lod": 2, "max_bones": 20},
           {"seed": 4, "max_iteration_count": 30, "two_split_chance": 30,
            "segdev_parent_weight": 0.5, "wind_direction": (0.3, -0.8, 0.1)},
           {"seed": 5, "gravity": 20.0, "length_ratio_1": 0.5, "crown_shape": "conical",
            "branch_placement": "spiral", "base_flare": 0.5, "leaf_cards": 3,
            "leaf_orientation": "hanging", "two_split_chance": 40,
            "split_chance_by_order": 0.5},
           {"seed": 6, "branch_placement": "whorl", "whorl_branches": 4, "dominant_trunk": True,
            "two_split_chance": 100, "gravity": -10.0, "leaf_orientation": "upward",
            "leaf_scale": 0.7, "crown_shape": "flame"},
           {"seed": 7, "leaf_card_cutout": True, "leaf_kind": "palm", "leaf_cards": 2,
            "lod": 1, "leaf_orientation": "hanging"},
           {"seed": 8, "twig_leaves": 7, "leaf_cards": 3, "twig_droop": 0.3,
            "leaf_card_cutout": True, "twig_leaf_angle": 65.0, "lod": 1}):
    m = build_tree(TreeGrowthProperties(**kw))
    arrays = [m.nodes.position, m.nodes.direction, m.nodes.right, m.nodes.dimensions,
              m.bones.matrix, m.mesh.positions, m.mesh.triangles, m.mesh.corner_uv,
              m.mesh.vertex_bone, m.wind.quaternions] + [l.positions for l in m.lods]
    for a in arrays:
        h.update(a.tobytes())
print(bpy.app.version_string, h.hexdigest())
"""


def test_core_arrays_are_identical_under_every_blender_line():
    missing = [str(p) for p in PYTHONS if not p.exists()]
    assert not missing, f"make test creates these venvs first; missing: {missing}"
    results = [subprocess.run([str(p), "-c", DIGEST], cwd=ROOT, capture_output=True, text=True,
                              check=True).stdout.split()[-2:] for p in PYTHONS]
    versions = [r[0] for r in results]
    assert len(set(versions)) == len(PYTHONS), f"expected different Blender lines: {versions}"
    assert len({r[1] for r in results}) == 1, f"arrays differ between Blender lines: {results}"
