"""Presets through the Blender doors: Add > Tree with a preset, loading into a tree,
saving and deleting your own, and bad preset files refused with nothing changed."""

import json
from pathlib import Path

import bpy
import pytest

from tests.helpers.blender import data_counts
from treegen_addon.formats import presets
from treegen_addon.blender import build
from treegen_addon.blender.properties import params_from
from treegen_addon.ui import preset_paths

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = ROOT / "treegen_addon" / "presets"      # the preset files the add-on ships
BUILTINS = [p.id for p in presets.list_presets(user_dir="/nonexistent")]


@pytest.fixture
def user_presets(tmp_path, monkeypatch):
    monkeypatch.setenv(presets.PRESET_DIR_ENV, str(tmp_path))
    return tmp_path


def test_the_builtin_presets_are_the_shipped_preset_files(user_presets):
    """Every file of treegen_addon/presets/ is a built-in preset (sorted by id), and nothing
    else; Add > Tree and Load Preset offer the defaults and then each of them (the operator
    test below builds every one)."""
    shipped = sorted(p.stem for p in SHIPPED.glob("*.json"))
    assert shipped, f"no preset files in {SHIPPED}"
    assert BUILTINS == shipped
    assert all(p.builtin for p in presets.list_presets(user_dir="/nonexistent"))
    offered = [item[0] for item in preset_paths.preset_enum_items(None, bpy.context)]
    assert offered == [preset_paths.DEFAULTS_ID] + shipped


@pytest.mark.parametrize("preset_id", BUILTINS)
def test_each_builtin_preset_builds_through_the_operator(scene, preset_id):
    assert bpy.ops.object.treegen_add(preset=preset_id) == {'FINISHED'}
    arm_ob = bpy.context.active_object
    expected = presets.load_preset(preset_id).single_precision()
    got = params_from(arm_ob.treegen)
    for name, value in expected.to_dict().items():
        if name == "seed" and value == 0:
            continue
        assert got.to_dict()[name] == pytest.approx(value), name
    assert len(arm_ob.data.bones) > 0 and build.tree_parts(arm_ob)


def test_bad_preset_is_refused_and_the_scene_is_unchanged(scene, user_presets):
    (user_presets / "broken_oak.json").write_text(json.dumps(
        {"name": "Broken", "params": {"two_split_chance": 250, "no_such_field": 1}}))
    before = data_counts()
    with pytest.raises(RuntimeError) as info:
        bpy.ops.object.treegen_add(preset="broken_oak")
    message = str(info.value)
    assert "broken_oak.json" in message
    assert "two_split_chance" in message and "no_such_field" in message
    assert data_counts() == before


def test_save_load_and_delete_a_user_preset(scene, user_presets):
    assert bpy.ops.object.treegen_add(seed=3, max_iteration_count=12) == {'FINISHED'}
    arm_ob = bpy.context.active_object
    assert bpy.ops.object.treegen_save_preset(name="my_tree", description="mine") == {'FINISHED'}
    assert (user_presets / "my_tree.json").is_file()

    arm_ob.treegen.max_iteration_count = 20
    assert bpy.ops.object.treegen_load_preset(preset="my_tree") == {'FINISHED'}
    assert arm_ob.treegen.max_iteration_count == 12
    # Built-ins are not even offered for deletion.
    with pytest.raises(TypeError):
        bpy.ops.object.treegen_delete_preset(preset=BUILTINS[0])
    assert bpy.ops.object.treegen_delete_preset(preset="my_tree") == {'FINISHED'}
    assert not (user_presets / "my_tree.json").exists()


def test_loading_a_bad_preset_into_a_tree_keeps_it(scene, user_presets):
    assert bpy.ops.object.treegen_add(seed=3) == {'FINISHED'}
    arm_ob = bpy.context.active_object
    bones = [b.name for b in arm_ob.data.bones]
    (user_presets / "bad.json").write_text("{not json")
    with pytest.raises(RuntimeError, match="bad.json"):
        bpy.ops.object.treegen_load_preset(preset="bad")
    assert [b.name for b in arm_ob.data.bones] == bones
    assert arm_ob.treegen.seed == 3


def test_values_passed_with_the_default_preset_are_kept(scene):
    assert bpy.ops.object.treegen_add(seed=3, max_iteration_count=12) == {'FINISHED'}
    assert bpy.context.active_object.treegen.max_iteration_count == 12


def test_loading_defaults_into_a_tree_resets_its_parameters(scene):
    assert bpy.ops.object.treegen_add(preset=BUILTINS[0], seed=3) == {'FINISHED'}
    arm_ob = bpy.context.active_object
    arm_ob.treegen.max_iteration_count = 9
    assert bpy.ops.object.treegen_load_preset(preset="NONE") == {'FINISHED'}
    assert arm_ob.treegen.max_iteration_count == 21


def test_delete_with_no_saved_presets_says_so(scene, user_presets):
    assert bpy.ops.object.treegen_add(seed=3) == {'FINISHED'}
    with pytest.raises(RuntimeError, match="no saved presets"):
        bpy.ops.object.treegen_delete_preset(preset="NONE")


def test_the_preset_menu_reads_the_files_once_until_they_change(scene, user_presets,
                                                                monkeypatch):
    """The menus ask for their items on every redraw: the preset files are read once and
    read again only when the user folder's presets change or a preset is saved or deleted."""
    reads = []
    list_presets = presets.list_presets
    monkeypatch.setattr(presets, "list_presets",
                        lambda **kw: reads.append(kw) or list_presets(**kw))

    def offered():
        return [item[0] for item in preset_paths.preset_enum_items(None, bpy.context)]

    first = offered()
    for _ in range(5):
        assert offered() == first
    assert len(reads) <= 1                  # at most the first draw read them
    reads.clear()

    (user_presets / "copied_in.json").write_text(json.dumps({"name": "Copied", "params": {}}))
    assert "copied_in" in offered() and len(reads) == 1
    assert bpy.ops.object.treegen_add(seed=3) == {'FINISHED'}
    assert bpy.ops.object.treegen_save_preset(name="saved_one") == {'FINISHED'}
    assert "saved_one" in offered()
    assert bpy.ops.object.treegen_delete_preset(preset="saved_one") == {'FINISHED'}
    assert "saved_one" not in offered() and "copied_in" in offered()
