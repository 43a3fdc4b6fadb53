"""Animation clips on the rig (issue 22): every clip its own action, the first active and
the others on muted NLA tracks, the panel's operator switching them, regenerate keeping
them in step; the Grow clip as Blender plays it (from the root to the rest pose, only
taller, no branch floating free); and every clip exported as its own glTF animation and
FBX take, each looping exactly."""

import bpy
import numpy as np
import pytest

from tests.helpers.blender import (Y_UP, data_counts, evaluated_positions, joint_globals,
                                   largest_pose_difference, rotation_tracks, set_frame)
from tests.helpers.gltf import validate_one
from treegen_addon.blender import animation, build, clip_tracks, export
from treegen_addon.core.params import TreeGrowthProperties
from treegen_addon.formats import gltf_json

ALL = "calm,breeze,storm,grow"
PARAMS = dict(seed=11, max_iteration_count=14, two_split_chance=30.0, wind_period=2.0,
              calm_period=3.0, storm_period=1.0, grow_duration=2.0, grow_keys=13)


def make_tree(scene, clips=ALL, **overrides):
    scene.frame_start = 0   # as the command line's scene
    params = TreeGrowthProperties(**dict(PARAMS, animation_clips=clips, **overrides))
    arm_ob, _ = build.create_tree(bpy.context, params, location=(0.0, 0.0, 0.0))
    return arm_ob


def tracks_of(arm_ob):
    return [(t.name, t.mute, t.strips[0].action.name) for t in arm_ob.animation_data.nla_tracks]


def pose_matrices(arm_ob) -> np.ndarray:
    out = np.empty(len(arm_ob.pose.bones) * 16, np.float32)
    arm_ob.pose.bones.foreach_get("matrix", out)
    return out.reshape(-1, 4, 4).astype(np.float64)


def mesh_of(arm_ob):
    (ob,) = [o for o in arm_ob.children if o.type == 'MESH']
    return ob


def positions_at(mesh_ob, frame):
    set_frame(frame)
    return evaluated_positions(mesh_ob, bpy.context.evaluated_depsgraph_get())


# --- the rig -------------------------------------------------------------------------------

def test_the_first_clip_is_active_and_the_others_wait_on_muted_tracks(scene):
    arm_ob = make_tree(scene, "storm,calm,breeze,grow")
    adt = arm_ob.animation_data
    assert adt.action.name == "Tree_Storm"
    assert tracks_of(arm_ob) == [("Calm", True, "Tree_Calm"), ("Breeze", True, "Tree_Wind"),
                                 ("Grow", True, "Tree_Grow")]
    assert clip_tracks.clip_names(arm_ob) == ["storm", "calm", "breeze", "grow"]
    assert adt.action.use_cyclic and not bpy.data.actions["Tree_Grow"].use_cyclic


def test_the_panel_switches_the_active_clip(scene):
    arm_ob = make_tree(scene)
    bpy.context.view_layer.objects.active = arm_ob
    set_frame(7)
    calm = pose_matrices(arm_ob)
    assert bpy.ops.object.treegen_set_clip(clip="storm") == {'FINISHED'}
    assert arm_ob.animation_data.action.name == "Tree_Storm"
    assert ("Calm", True, "Tree_Calm") in tracks_of(arm_ob)
    assert "Storm" not in [t[0] for t in tracks_of(arm_ob)]
    action = arm_ob.animation_data.action
    assert (scene.frame_start, scene.frame_end) == (0, int(action.frame_range[1]) - 1)
    set_frame(7)
    assert np.abs(pose_matrices(arm_ob) - calm).max() > 1e-3     # another sway
    # Grow after a wind clip: at its last frame the rest pose, no angle left over
    assert bpy.ops.object.treegen_set_clip(clip="grow") == {'FINISHED'}
    set_frame(bpy.data.actions["Tree_Grow"].frame_range[1])
    rest = np.empty(len(arm_ob.data.bones) * 16, np.float32)
    arm_ob.data.bones.foreach_get("matrix_local", rest)
    rest = rest.reshape(-1, 4, 4)
    np.testing.assert_allclose(pose_matrices(arm_ob), rest, atol=1e-5)
    with pytest.raises(RuntimeError, match="no clip 'gale'"):
        bpy.ops.object.treegen_set_clip(clip="gale")
    assert arm_ob.animation_data.action.name == "Tree_Grow"


def test_regenerate_keeps_adds_and_drops_clips(scene):
    arm_ob = make_tree(scene, "breeze,storm")
    breeze = arm_ob.animation_data.action
    arm_ob.treegen.animation_clips = "breeze"
    build.regenerate_tree(bpy.context, arm_ob, TreeGrowthProperties(**PARAMS))
    assert arm_ob.animation_data.action == breeze and breeze.name == "Tree_Wind"
    assert tracks_of(arm_ob) == [] and "Tree_Storm" not in bpy.data.actions
    build.regenerate_tree(bpy.context, arm_ob,
                          TreeGrowthProperties(**dict(PARAMS, animation_clips="grow,calm")))
    assert arm_ob.animation_data.action.name == "Tree_Grow"
    assert tracks_of(arm_ob) == [("Calm", True, "Tree_Calm")]
    assert "Tree_Wind" not in bpy.data.actions


def test_a_bad_clip_list_leaves_the_scene_as_it_was(scene):
    before = data_counts()
    with pytest.raises(Exception, match="animation_clips"):
        make_tree(scene, "breeze,gale")
    assert data_counts() == before


def test_switching_keeps_a_users_own_active_action(scene):
    arm_ob = make_tree(scene, "calm,storm")
    own = bpy.data.actions.new("MyAction")
    arm_ob.animation_data.action = own
    with pytest.raises(ValueError, match="'MyAction' is not one of TreeGen's clips"):
        clip_tracks.set_active_clip(arm_ob, "storm")
    assert arm_ob.animation_data.action == own
    assert tracks_of(arm_ob) == [("Storm", True, "Tree_Storm")]


@pytest.mark.parametrize("bad", [np.nan, 0.0, -1.0])
def test_scale_keys_that_are_not_positive_numbers_are_refused(scene, bad):
    arm_ob = make_tree(scene, "breeze")
    names = [b.name for b in arm_ob.pose.bones]
    scales = np.ones((len(names), 3))
    scales[1, 1] = bad
    before = data_counts()
    with pytest.raises(ValueError, match="scales must be finite and positive"):
        animation.write_scale_action(arm_ob, names, [0.0, 1.0, 2.0], scales, fps=24.0)
    assert data_counts() == before
    assert arm_ob.animation_data.action.name == "Tree_Wind"


def test_wind_and_grow_play_together_from_the_nla(scene):
    """Different channels: Grow's track unmuted under a wind clip scales the swaying tree."""
    arm_ob = make_tree(scene, "breeze,grow")
    frame = 12
    set_frame(frame)
    swaying = pose_matrices(arm_ob)
    arm_ob.animation_data.nla_tracks["Grow"].mute = False
    set_frame(frame + 1)
    set_frame(frame)
    both = pose_matrices(arm_ob)
    scale = np.linalg.norm(both[:, :3, :3], axis=1)           # column lengths
    assert scale.max() < 0.99                                   # still growing
    rotation = both[:, :3, :3] / scale[:, None, :]
    swing = swaying[:, :3, :3]
    np.testing.assert_allclose(rotation, swing, atol=1e-4)      # and swaying as before


# --- Grow, as Blender plays it --------------------------------------------------------------

def test_grow_from_the_root_to_the_rest_pose_only_taller_never_floating(scene):
    arm_ob = make_tree(scene, "grow")
    mesh_ob = mesh_of(arm_ob)
    first, last = (int(f) for f in arm_ob.animation_data.action.frame_range)
    rest = np.array([v.co for v in mesh_ob.data.vertices], np.float64)
    start = positions_at(mesh_ob, first)
    assert np.linalg.norm(start, axis=1).max() < 3e-3           # within 3 mm of the root
    np.testing.assert_allclose(positions_at(mesh_ob, last), rest, atol=1e-6)
    heights = []
    bones = arm_ob.pose.bones
    index = {b.name: i for i, b in enumerate(bones)}
    parents = [(i, index[b.parent.name]) for i, b in enumerate(bones) if b.parent]
    for frame in np.linspace(first, last, 41):
        co = positions_at(mesh_ob, frame)
        heights.append(np.ptp(co[:, 2]))
        # every bone's head stays where it was born on its parent, in the parent's
        # (scaled) frame: no branch floats free
        for child, parent in parents:
            born = (arm_ob.data.bones[parent].matrix_local.inverted()
                    @ arm_ob.data.bones[child].head_local)
            there = bones[parent].matrix @ born
            assert (bones[child].head - there).length < 1e-5, frame
    assert np.all(np.diff(heights) > 0), heights


# --- export --------------------------------------------------------------------------------

def test_gltf_has_every_clip_named_looping_and_posed_as_blender(scene, tmp_path):
    arm_ob = make_tree(scene)
    path = tmp_path / "clips.glb"
    with export.captured_output():
        export.write_gltf(path, "glb", arm_ob)
    doc, binary = gltf_json.read(path, "glb", binary=True)
    assert [a["name"] for a in doc["animations"]] == ["Calm", "Breeze", "Storm", "Grow"]
    report = validate_one(path)
    assert report["errors"] == 0, report["messages"][:5]
    fps = scene.render.fps / scene.render.fps_base
    joints = {j for skin in doc["skins"] for j in skin["joints"]}
    for index, (name, loop) in enumerate([("calm", 3.0), ("breeze", 2.0), ("storm", 3.0)]):
        tracks = rotation_tracks(doc, binary, index)
        assert set(tracks) == joints
        for times, out, kind in tracks.values():
            values = out.reshape(-1, 3, 4)[:, 1]
            assert np.array_equal(values[0], values[-1])     # the loop closes exactly
            assert times[-1] == pytest.approx(loop, rel=1e-6)
        clip_tracks.set_active_clip(arm_ob, name)
        first = arm_ob.animation_data.action.frame_range[0]
        worst = largest_pose_difference(arm_ob, doc, binary, np.linspace(0, loop, 31),
                                        lambda t: first + t * fps, animation=index)
        assert worst < 1e-5, name
    # Grow: scale channels only; the joints as Blender poses them
    scales = rotation_tracks(doc, binary, 3, path="scale")
    assert set(scales) == joints and not rotation_tracks(doc, binary, 3)
    clip_tracks.set_active_clip(arm_ob, "grow")
    for t in np.linspace(0.0, 2.0, 9):
        set_frame(t * fps)
        got = joint_globals(doc, {}, t, scales)
        for pose_bone in arm_ob.pose.bones:
            blender = np.array(Y_UP @ arm_ob.matrix_world @ pose_bone.matrix)
            assert np.abs(blender - got[pose_bone.name]).max() < 1e-5, (t, pose_bone.name)


def world_deforms(arm_ob) -> np.ndarray:
    """Per bone (by name): what its pose does to a vertex it skins, in world space (pose
    times rest inverse). Blender's glTF importer turns bones to its own rest orientation;
    this does not change with that, so two rigs that move their meshes alike agree on it."""
    world = np.array(arm_ob.matrix_world)
    return {pb.name: world @ np.array(pb.matrix) @ np.linalg.inv(
        world @ np.array(pb.bone.matrix_local)) for pb in arm_ob.pose.bones}


def test_gltf_clips_come_back_from_blenders_importer_as_actions_that_pose_alike(scene,
                                                                              tmp_path):
    """The .glb of a tree with every clip, opened with Blender's own glTF importer: each
    clip is an action of its own (on a muted NLA track named after the clip, as the
    importer lays animations out), and playing it moves every bone as the tree's own clip
    does, at the clip's keys."""
    arm_ob = make_tree(scene)
    path = tmp_path / "clips.glb"
    with export.captured_output():
        export.write_gltf(path, "glb", arm_ob)
    doc, binary = gltf_json.read(path, "glb", binary=True)
    fps = scene.render.fps / scene.render.fps_base
    titles = ["Calm", "Breeze", "Storm", "Grow"]
    expected = {}
    for index, (name, title) in enumerate(zip(ALL.split(","), titles)):
        tracks = rotation_tracks(doc, binary, index, path="scale" if name == "grow" else
                                 "rotation")
        times = next(iter(tracks.values()))[0]
        keys = times[np.linspace(0, len(times) - 1, 7).round().astype(int)]  # first to last
        clip_tracks.set_active_clip(arm_ob, name)
        first = arm_ob.animation_data.action.frame_range[0]
        expected[title] = []
        for t in keys:
            set_frame(first + t * fps)
            expected[title].append((t, world_deforms(arm_ob)))

    bpy.ops.wm.read_factory_settings(use_empty=True)
    with export.captured_output():
        assert bpy.ops.import_scene.gltf(filepath=str(path)) == {'FINISHED'}
    (imported,) = [o for o in bpy.data.objects if o.type == 'ARMATURE']
    adt = imported.animation_data
    clips = {t.name: t.strips[0].action for t in adt.nla_tracks}
    assert sorted(clips) == sorted(titles) and len(set(clips.values())) == len(titles)
    # The actions are named after the clips (4.2's importer adds the object's name: Calm_Tree).
    assert all(action.name in (title, f"{title}_{imported.name}")
               for title, action in clips.items())
    for title in titles:
        for pb in imported.pose.bones:     # the channels the clip leaves alone at rest
            pb.rotation_quaternion = (1.0, 0.0, 0.0, 0.0)
            pb.scale = (1.0, 1.0, 1.0)
        action = clips[title]
        adt.action = action
        if animation.uses_slotted_actions():
            adt.action_slot = animation.action_slot(action, imported) or action.slots[0]
        first = action.frame_range[0]
        moved = 0.0
        for t, deforms in expected[title]:
            set_frame(first + t * fps)
            got = world_deforms(imported)
            assert set(got) == set(deforms), title
            worst = max(np.abs(got[b] - deforms[b]).max() for b in deforms)
            assert worst < 1e-5, (title, t, worst)
            moved = max(moved, max(np.abs(deforms[b] - np.eye(4)).max() for b in deforms))
        assert moved > 1e-2, title                      # and the clip does move the tree


def test_fbx_has_a_take_per_clip_each_looping(scene, tmp_path):
    arm_ob = make_tree(scene, "calm,storm,grow")
    path = tmp_path / "clips.fbx"
    with export.captured_output():
        export.write_fbx(path, "fbx", arm_ob)
        bpy.ops.wm.read_factory_settings(use_empty=True)
        assert bpy.ops.import_scene.fbx(filepath=str(path)) == {'FINISHED'}
    takes = {a.name.split("|")[-1]: a for a in bpy.data.actions}
    assert set(takes) == {"Calm", "Storm", "Grow"}
    (imported,) = [o for o in bpy.data.objects if o.type == 'ARMATURE']
    for name in ("Calm", "Storm"):
        imported.animation_data.action = takes[name]
        if hasattr(imported.animation_data, "action_slot") and takes[name].slots:
            imported.animation_data.action_slot = takes[name].slots[0]
        first, last = (int(f) for f in takes[name].frame_range)
        set_frame(first)
        start = pose_matrices(imported)
        set_frame((first + last) // 2)
        assert np.abs(pose_matrices(imported) - start).max() > 1e-3, name   # it sways
        set_frame(last)
        np.testing.assert_allclose(pose_matrices(imported), start, atol=1e-4, err_msg=name)


def test_the_command_lines_scene_plays_the_first_clip_to_its_end(clean_scene):
    """A wind loop wraps one frame before its closing key; Grow plays to its last key."""
    from treegen_addon.blender.export import scene as export_scene
    for clips, cyclic in (("storm,grow", True), ("grow,storm", False)):
        arm_ob, _ = export_scene.build(TreeGrowthProperties(**dict(PARAMS, animation_clips=clips)))
        action = arm_ob.animation_data.action
        last = int(round(action.frame_range[1]))
        assert action.use_cyclic == cyclic
        assert (bpy.context.scene.frame_start, bpy.context.scene.frame_end) == (
            0, last - 1 if cyclic else last)


def test_a_tree_with_only_grow_exports_one_grow_animation(scene, tmp_path):
    arm_ob = make_tree(scene, "grow")
    path = tmp_path / "grow.glb"
    with export.captured_output():
        export.write_gltf(path, "glb", arm_ob)
    doc, binary = gltf_json.read(path, "glb", binary=True)
    assert [a["name"] for a in doc["animations"]] == ["Grow"]
    scales = rotation_tracks(doc, binary, 0, path="scale")
    assert len(scales) == len(arm_ob.pose.bones)
    for times, out, kind in scales.values():
        assert kind == "LINEAR" and times[-1] == pytest.approx(2.0, rel=1e-6)
        assert np.all(out[-1] == 1.0) and np.all(out[0] <= 1e-4 * (1 + 1e-6))
    assert validate_one(path)["errors"] == 0
