"""A tree with twigs (core/geometry/twigs.py) as Blender data and as a glb: the mesh is the model's,
the twigs' tubes wear the bark, every twig vertex is weighted to exactly the bones (and
weights) of its frond's leaves, and the export is clean under the Khronos validator."""

import bpy
import numpy as np

from treegen_addon.blender import build, export
from treegen_addon.core import FROND
from treegen_addon.formats import presets

from tests.helpers.gltf import validate_one

TWIGS = dict(twig_leaves=4, leaf_cards=2, twig_droop=0.4)


def _vertex_groups(ob, me):
    """Per vertex, the sorted (group name, weight rounded to 1e-5) pairs."""
    names = {g.index: g.name for g in ob.vertex_groups}
    return [tuple(sorted((names[g.group], round(g.weight, 5)) for g in v.groups))
            for v in me.vertices]


def test_twigged_tree_builds_skins_and_exports(scene, tmp_path):
    params = presets.load_preset("birch").replace(**TWIGS)
    arm_ob, model = build.create_tree(bpy.context, params, location=(0.0, 0.0, 0.0))
    (part,) = build.tree_parts(arm_ob)
    me = part.data
    assert len(me.vertices) == model.mesh.vertex_count
    assert len(me.polygons) == model.mesh.triangle_count
    assert not me.copy().validate(verbose=False), "the mesh needed fixing"
    assert len(arm_ob.data.bones) == model.stats["bones"]

    # The twigs' faces are bark: on a frond's vertices, the bark slot's faces.
    mat_index = np.empty(len(me.polygons), np.int32)
    me.polygons.foreach_get("material_index", mat_index)
    first_corner = np.array([p.vertices[0] for p in me.polygons])
    on_frond = model.nodes.type[model.mesh.vertex_node[first_corner]] == FROND
    twig_faces = on_frond & (mat_index == 0)
    assert twig_faces.sum() == (model.nodes.type == FROND).sum() * 2 * 9
    assert "bark" in part.material_slots[0].material.name.lower()
    assert "lea" in part.material_slots[1].material.name.lower()

    # Every vertex of a frond - twig or leaf - carries the same bones and weights.
    groups = _vertex_groups(part, me)
    by_node = {}
    for v, node in enumerate(model.mesh.vertex_node.tolist()):
        if model.nodes.type[node] == FROND:
            by_node.setdefault(node, set()).add(groups[v])
    assert by_node and all(len(g) == 1 and next(iter(g)) for g in by_node.values())

    path = tmp_path / "twigs.glb"
    with export.captured_output():
        export.write_gltf(path, "glb", arm_ob)
    report = validate_one(path)
    assert report["errors"] == 0 and report["warnings"] == 0, report["messages"][:5]
