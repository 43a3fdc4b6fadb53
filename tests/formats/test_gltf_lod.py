"""formats/gltf_lod.py on hand-made documents: MSFT_lod on each tree's LOD0 node, the
screen coverages, the lighter levels out of the scene (and of any parent), trees with one
level left alone, a level without a node refused."""

from __future__ import annotations

import pytest

from treegen_addon.formats import gltf_lod


def document() -> dict:
    """Two trees: A with three levels at the scene root, B with two, B's LOD1 under a
    group node; a bone node (0) at the root as the exporter leaves it."""
    names = ["Bone", "A_LOD0", "A_LOD1", "A_LOD2", "Group", "B_LOD0", "B_LOD1"]
    nodes = [{"name": n} for n in names]
    nodes[4]["children"] = [6]
    return {"nodes": nodes, "scenes": [{"nodes": [0, 1, 2, 3, 4, 5]}], "scene": 0,
            "extensionsUsed": ["KHR_materials_transmission"]}


def test_each_tree_gets_msft_lod_on_lod0_and_the_lighter_levels_leave_the_scene():
    doc = document()
    changed = gltf_lod.add_msft_lod(doc, [[("A_LOD0", 1000), ("A_LOD1", 400), ("A_LOD2", 8)],
                                          [("B_LOD0", 500), ("B_LOD1", 250)]])
    assert changed
    nodes = doc["nodes"]
    assert nodes[1]["extensions"]["MSFT_lod"] == {"ids": [2, 3]}
    assert nodes[5]["extensions"]["MSFT_lod"] == {"ids": [6]}
    assert nodes[1]["extras"]["MSFT_screencoverage"] == pytest.approx(
        [gltf_lod.LOD0_COVERAGE, gltf_lod.LOD0_COVERAGE * 0.4, gltf_lod.LOD0_COVERAGE * 0.008])
    assert nodes[5]["extras"]["MSFT_screencoverage"] == pytest.approx(
        [gltf_lod.LOD0_COVERAGE, gltf_lod.LOD0_COVERAGE / 2])
    assert doc["scenes"][0]["nodes"] == [0, 1, 4, 5]
    assert "children" not in nodes[4]          # its only child went
    assert len(nodes) == 7                     # every node is still there, by index
    assert doc["extensionsUsed"] == ["KHR_materials_transmission", "MSFT_lod"]
    assert "extensionsRequired" not in doc     # a loader without it still shows LOD0


def test_coverages_fall_as_the_levels_lighten():
    cov = gltf_lod.screen_coverages([68619, 10966, 2863, 1185, 8])
    assert cov == sorted(cov, reverse=True) and len(set(cov)) == 5
    assert cov[0] == gltf_lod.LOD0_COVERAGE and 0 < cov[-1] < 1e-3


def test_a_tree_with_one_level_is_left_alone():
    doc = document()
    before = repr(doc)
    assert not gltf_lod.add_msft_lod(doc, [[("A_LOD0", 1000)], []])
    assert repr(doc) == before


def test_the_extension_is_listed_once_when_run_twice():
    doc = document()
    gltf_lod.add_msft_lod(doc, [[("A_LOD0", 10), ("A_LOD1", 5)]])
    gltf_lod.add_msft_lod(doc, [[("B_LOD0", 10), ("B_LOD1", 5)]])
    assert doc["extensionsUsed"].count("MSFT_lod") == 1


def test_a_level_without_a_node_is_refused_by_name():
    with pytest.raises(ValueError, match="Tree_LOD7"):
        gltf_lod.add_msft_lod(document(), [[("A_LOD0", 10), ("Tree_LOD7", 5)]])
