"""Cycles' transparent bounces: Add Tree and Regenerate raise a scene's setting when the
tree's leaf cards need more, and say so; the sidebar offers it when the preference says
never; the exported .blend has it; and a crown rendered in Cycles at TreeGen's setting is
as bright as at 64 bounces, where Blender's default 8 leaves it black (blender/
render_settings.py)."""

import bpy

from tools import lookdev
from treegen_addon.blender.export import build as export_build
from treegen_addon.formats import presets
from treegen_addon.ui import live, operators

DEFAULT_BOUNCES = 8     # a factory scene's


def _needed(tree) -> int:
    return tree.treegen.stats()["transparent_bounces"]


def test_add_tree_raises_the_scenes_transparent_bounces_and_says_so(scene, capfd):
    assert scene.cycles.transparent_max_bounces == DEFAULT_BOUNCES
    assert bpy.ops.object.treegen_add(preset="pine") == {'FINISHED'}
    tree = bpy.context.active_object
    assert _needed(tree) > DEFAULT_BOUNCES
    assert scene.cycles.transparent_max_bounces == _needed(tree)
    out = capfd.readouterr()
    assert (f"Cycles transparent bounces raised from {DEFAULT_BOUNCES} to {_needed(tree)}"
            in out.out + out.err)


def test_a_scene_with_more_bounces_is_left_as_it_is(scene):
    scene.cycles.transparent_max_bounces = 300
    assert bpy.ops.object.treegen_add(preset="pine") == {'FINISHED'}
    assert scene.cycles.transparent_max_bounces == 300


def test_a_tree_without_leaves_asks_for_nothing(scene):
    assert bpy.ops.object.treegen_add(preset="dead_tree") == {'FINISHED'}
    assert _needed(bpy.context.active_object) == 0
    assert scene.cycles.transparent_max_bounces == DEFAULT_BOUNCES


def test_with_the_preference_off_the_sidebar_offers_the_change(scene, monkeypatch):
    monkeypatch.setattr(live, "may_raise_transparent_bounces", lambda context=None: False)
    assert bpy.ops.object.treegen_add(preset="weeping_willow") == {'FINISHED'}
    tree = bpy.context.active_object
    assert scene.cycles.transparent_max_bounces == DEFAULT_BOUNCES
    assert operators.needs_more_bounces(bpy.context, tree) == (DEFAULT_BOUNCES, _needed(tree))
    assert bpy.ops.object.treegen_regenerate() == {'FINISHED'}
    assert scene.cycles.transparent_max_bounces == DEFAULT_BOUNCES
    assert bpy.ops.object.treegen_fit_render_settings.poll()
    assert bpy.ops.object.treegen_fit_render_settings() == {'FINISHED'}
    assert scene.cycles.transparent_max_bounces == _needed(tree)
    assert operators.needs_more_bounces(bpy.context, tree) is None
    assert not bpy.ops.object.treegen_fit_render_settings.poll()


def test_regenerate_raises_it_for_the_tree_it_grew(scene):
    assert bpy.ops.object.treegen_add(max_iteration_count=6) == {'FINISHED'}
    tree = bpy.context.active_object
    small = scene.cycles.transparent_max_bounces
    tree.treegen.auto_regenerate = False
    tree.treegen.max_iteration_count = 21
    assert bpy.ops.object.treegen_regenerate() == {'FINISHED'}
    assert scene.cycles.transparent_max_bounces == _needed(tree) > small


def test_the_exported_scene_renders_its_crown(registered):
    arm_ob, _ = export_build(presets.load_preset("spruce"))
    assert bpy.context.scene.cycles.transparent_max_bounces == _needed(arm_ob) > DEFAULT_BOUNCES


def _crown_luma(scene) -> float:
    """The mean luma of the tree's pixels in an F12 render of the scene's camera."""
    return lookdev.crown_luma(scene, bpy.app.tempdir + "crown.png")[0]


def test_a_pine_crown_renders_in_cycles_as_bright_as_at_64_bounces(registered):
    """The issue's measurement, small: the pine's upper crown under a sun and a grey world,
    in a scene as Blender makes it (its camera), Cycles on the CPU. With the chapter's big
    cluster cards, whole (four a frond, no twigs, no cut-out): the preset's cut-out cards
    on twigs leave far fewer transparent crossings, and it renders nearly right at 8."""
    scene, tree, _ = lookdev.stage("pine", size=96, samples=8)
    tree.treegen.auto_regenerate = False
    tree.treegen.leaf_card_cutout = False
    tree.treegen.twig_leaves = 0
    tree.treegen.leaf_cards = 4
    scene.cycles.transparent_max_bounces = DEFAULT_BOUNCES
    assert bpy.ops.object.treegen_regenerate() == {'FINISHED'}
    ours = scene.cycles.transparent_max_bounces
    assert ours == _needed(tree) > DEFAULT_BOUNCES
    lookdev.upper_crown_view(scene, tree)

    at_ours = _crown_luma(scene)
    scene.cycles.transparent_max_bounces = 64
    at_64 = _crown_luma(scene)
    scene.cycles.transparent_max_bounces = DEFAULT_BOUNCES
    at_default = _crown_luma(scene)
    assert abs(at_ours - at_64) <= 0.10 * at_64, (at_ours, at_64)
    assert at_default < 0.7 * at_64, (at_default, at_64)     # what the setting fixes
