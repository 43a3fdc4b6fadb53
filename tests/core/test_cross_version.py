"""Determinism across Blender versions: the core gives the same arrays, bit for bit, under
every Blender line of the test matrix (each venv has its own bpy wheel, Python and numpy:
numpy 1.26 up to Blender 5.0, numpy 2 from 5.1 on).

`make test` creates every line's venv before running the suite (tests/helpers/lines.py).
"""

import hashlib

from tests.helpers.lines import clean_env, digest_under, digests_under_every_line, line_pythons

DIGEST = r"""
import hashlib, bpy
from tests.helpers.lines import print_digest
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
print_digest(h)
"""


def test_core_arrays_are_identical_under_every_blender_line():
    digests = digests_under_every_line(DIGEST)
    assert len(set(digests.values())) == 1, f"arrays differ between Blender lines: {digests}"


def test_a_child_of_another_line_gets_a_clean_environment(monkeypatch):
    """What a bpy parent sets for its own Blender (OCIO: its wheel's colour config) or a
    developer's shell sets (PYTHONPATH, Blender's resource folders) does not reach another
    line's child: it sees only the variables lines.KEPT names, as this process has them."""
    for name in ("OCIO", "BLENDER_SYSTEM_RESOURCES", "BLENDER_USER_RESOURCES", "PYTHONPATH",
                 "PYTHONHASHSEED", "VIRTUAL_ENV", "TREEGEN_PRESET_DIR"):
        monkeypatch.setenv(name, "/nowhere")
    names = r"""
import hashlib, os
from tests.helpers.lines import print_digest
print_digest(hashlib.sha256(repr(sorted(os.environ.items())).encode()))
"""
    expected = hashlib.sha256(repr(sorted(clean_env().items())).encode()).hexdigest()
    assert "OCIO" not in clean_env() and "PATH" in clean_env()
    for python in line_pythons():
        assert digest_under(python, names)[1] == expected, python
