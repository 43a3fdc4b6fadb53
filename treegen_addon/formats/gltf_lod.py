"""Levels of detail in a glTF file as the ``MSFT_lod`` extension: no bpy here.

Blender's exporter writes every level (``Tree_LOD0`` ... and the impostor) as a mesh node
at the scene root, so a viewer that does not know about levels (three.js' GLTFLoader, most
online viewers) draws them all at once, on top of each other. :func:`add_msft_lod` makes
the full-detail node the tree: it lists the lighter levels in its ``MSFT_lod`` extension
(``ids``, lightest last) with the screen coverage of each level in its ``extras``
(``MSFT_screencoverage``, as the extension asks), and takes the lighter levels out of the
scenes' node lists. The nodes themselves stay in ``nodes`` (with their skins, meshes and
materials) for the loaders that read the extension (Babylon.js, UnityGLTF) to find by
index; a loader that does not is left with LOD0 alone - what a plain viewer should show.
The extension is listed in ``extensionsUsed``, not ``extensionsRequired``: a loader
without it still shows the tree.
"""

from __future__ import annotations

EXTENSION = "MSFT_lod"
COVERAGE_KEY = "MSFT_screencoverage"
# The screen coverage (0..1, the share of the screen the tree covers, as Babylon.js
# measures it) from which the full-detail tree is shown; each lighter level takes over
# where it spends as many triangles per covered screen as LOD0 does at its threshold (its
# coverage is LOD0's scaled by its share of LOD0's triangles), so the impostor's few
# triangles make it the level for everything smaller than a few pixels.
LOD0_COVERAGE = 0.25


def screen_coverages(triangles: list[int]) -> list[float]:
    """The minimum screen coverage of each level, from the levels' triangle counts
    (LOD0 first): LOD0 from :data:`LOD0_COVERAGE`, level i from LOD0's times its
    triangles over LOD0's - descending, as the levels get lighter."""
    full = max(triangles[0], 1)
    return [round(LOD0_COVERAGE * min(t, full) / full, 6) for t in triangles]


def add_msft_lod(doc: dict, trees: list[list[tuple[str, int]]]) -> bool:
    """Give each tree's LOD0 node the ``MSFT_lod`` extension. ``trees``: per tree, its
    levels' (node name, triangles), LOD0 first (a glTF node is named after its object).
    Trees with one level are left alone. True if the document changed."""
    nodes = doc.get("nodes", [])
    index = {node.get("name"): i for i, node in enumerate(nodes)}
    changed = False
    for levels in trees:
        if len(levels) < 2:
            continue
        missing = [name for name, _ in levels if name not in index]
        if missing:
            raise ValueError(f"no glTF node for the level(s) {', '.join(missing)}")
        top, *lighter = (index[name] for name, _ in levels)
        node = nodes[top]
        node.setdefault("extensions", {})[EXTENSION] = {"ids": lighter}
        node.setdefault("extras", {})[COVERAGE_KEY] = screen_coverages(
            [t for _, t in levels])
        for i in lighter:
            _detach(doc, i)
        changed = True
    if changed:
        used = doc.setdefault("extensionsUsed", [])
        if EXTENSION not in used:
            used.append(EXTENSION)
    return changed


def _detach(doc: dict, i: int) -> None:
    """Node ``i`` out of every scene's root list and every node's children (it stays in
    ``nodes``, reached through the extension)."""
    for scene in doc.get("scenes", []):
        if i in scene.get("nodes", []):
            scene["nodes"].remove(i)
    for node in doc.get("nodes", []):
        if i in node.get("children", []):
            node["children"].remove(i)
            if not node["children"]:
                del node["children"]
