"""The wind as one angle curve per bone: it moves the tree as the four quaternion curves did,
the command line's glTF writer (quaternion keys from the same keys) poses the tree as
Blender does, and what a user does with the rig afterwards - File > Export glTF or FBX by
hand, Convert to Plain Rig, keying their own animation on top - still works."""

import bpy
import numpy as np
import pytest

from tests.helpers.blender import largest_pose_difference, loop, rotation_tracks, set_frame
from tests.helpers.gltf import validate_one
from treegen_addon.blender import export
from treegen_addon.formats import gltf_json
from treegen_addon.blender import animation, build
from treegen_addon.core.params import TreeGrowthProperties

# A tree with many iterations sways further at its tips (the deepest bones swing the full
# wind_strength); a 2 s loop keeps the glTF small.
PARAMS = dict(seed=11, max_iteration_count=18, two_split_chance=30.0, wind_period=2.0)
POSE_TOLERANCE = 1e-5


def make_tree(scene, frame_start=0, **overrides):
    scene.frame_start = frame_start   # as the command line's scene (reset_scene)
    params = TreeGrowthProperties(**dict(PARAMS, **overrides))
    arm_ob, model = build.create_tree(bpy.context, params, location=(0.0, 0.0, 0.0))
    return arm_ob, model


def pose_matrices(arm_ob) -> np.ndarray:
    """(B, 16) armature-space pose matrices of every bone at the current frame."""
    out = np.empty(len(arm_ob.pose.bones) * 16, np.float32)
    arm_ob.pose.bones.foreach_get("matrix", out)
    return out.reshape(-1, 16).astype(np.float64)


def sampled_frames(first, last, count=61):
    """Whole frames and subframes over one loop and a little beyond (the cycle)."""
    frames = np.linspace(first, last + (last - first) / 4, count)
    return np.concatenate([np.round(frames), frames + 0.37])


# --- glTF, read back as an engine plays it -----------------------------------------------

def write_cli_gltf(arm_ob, path, fmt="glb"):
    with export.captured_output():
        export.write_gltf(path, fmt, arm_ob)
    return gltf_json.read(path, fmt, binary=True)


# --- the rig in Blender ------------------------------------------------------------------

def test_angle_curves_move_the_tree_as_the_quaternion_curves_did(scene):
    """The motion is unchanged: today's four quaternion curves per bone and the one angle
    curve per bone give the same pose matrices at whole frames and subframes."""
    arm_ob, model = make_tree(scene, frame_start=1)
    first, last, fps = loop(arm_ob)
    frames = sampled_frames(first, last)
    angle_layout = []
    for frame in frames:
        set_frame(frame)
        angle_layout.append(pose_matrices(arm_ob))
    action = arm_ob.animation_data.action
    animation.write_wind_action(arm_ob, model.bones.names, model.wind.times,
                                model.wind.quaternions, fps=fps, frame_start=first,
                                action=action, rotation='QUATERNION')
    assert len(animation.action_fcurves(action, arm_ob)) == 4 * len(model.bones)
    worst = 0.0
    for frame, expected in zip(frames, angle_layout):
        set_frame(frame)
        worst = max(worst, float(np.abs(pose_matrices(arm_ob) - expected).max()))
    # Float32 noise: the angle curves' handles reproduce the quaternion curves' motion
    # between keys (core/motion/sway_handles.py).
    assert worst < 2e-6
    # and the tree really sways in between
    set_frame(first + (last - first) / 3)
    assert np.abs(pose_matrices(arm_ob) - angle_layout[0]).max() > 1e-2


def test_sign_flipped_and_refilled_keys_stay_one_curve_per_bone(scene):
    arm_ob, model = make_tree(scene)
    first, _, fps = loop(arm_ob)
    quats = model.wind.quaternions.copy()
    quats[:, 3] *= -1.0          # the same rotations, other hemisphere
    action = animation.write_wind_action(
        arm_ob, model.bones.names, model.wind.times, quats, fps=fps, frame_start=first,
        action=arm_ob.animation_data.action, rotation='AXIS_ANGLE')
    curves = animation.action_fcurves(action, arm_ob)
    assert len(curves) == len(model.bones)
    for fc in curves:
        co = np.empty(2 * len(fc.keyframe_points), np.float32)
        fc.keyframe_points.foreach_get("co", co)
        assert np.abs(np.diff(co[1::2])).max() < 0.5    # no full turn between two keys


def test_a_sway_that_is_not_about_one_axis_is_refused(scene):
    arm_ob, model = make_tree(scene)
    quats = model.wind.quaternions.copy()
    quats[:, 5, 1:] = np.roll(quats[:, 5, 1:], 1, axis=-1)   # key 5 turns about another axis
    with pytest.raises(ValueError, match="one fixed axis"):
        animation.write_wind_action(arm_ob, model.bones.names, model.wind.times, quats,
                                    fps=24.0, rotation='AXIS_ANGLE')


# --- the command line's glTF writer --------------------------------------------------------

@pytest.mark.parametrize("fmt, trunks", [("glb", 1), ("gltf", 1), ("glb", 2)])
def test_gltf_writer_poses_the_tree_as_blender_at_many_times(scene, tmp_path, fmt, trunks):
    """Two trunks: two root bones, so the exporter keeps the armature node above them."""
    arm_ob, model = make_tree(scene, initial_branch_count=trunks)
    doc, binary = write_cli_gltf(arm_ob, tmp_path / f"tree.{fmt}", fmt)
    first, last, fps = loop(arm_ob)
    period = (last - first) / fps
    tracks = rotation_tracks(doc, binary)
    joints = {j for skin in doc["skins"] for j in skin["joints"]}
    assert set(tracks) == joints and len(doc["animations"]) == 1
    assert doc["animations"][0]["name"] == "Wind"
    for times, out, kind in tracks.values():
        assert kind == "CUBICSPLINE" and len(times) == model.params.wind_keys
        assert times[0] == 0.0 and times[-1] == pytest.approx(period, rel=1e-6)
        values = out.reshape(-1, 3, 4)[:, 1]
        assert np.array_equal(values[0], values[-1])     # the loop closes exactly
    times = np.linspace(0.0, period, 97)                  # keys and between keys
    worst = largest_pose_difference(arm_ob, doc, binary, times, lambda t: first + t * fps)
    assert worst < POSE_TOLERANCE
    report = validate_one(tmp_path / f"tree.{fmt}")
    assert report["errors"] == 0, report["messages"][:5]
    assert {m["code"] for m in report["messages"] if m["severity"] <= 1} <= (
        set() if trunks == 1 else {"NODE_SKINNED_MESH_NON_ROOT"})


def test_gltf_writer_keys_are_the_keys_blender_exported_for_quaternion_curves(scene, tmp_path):
    """Same times and rotations at every key as Blender's exporter wrote for the four
    quaternion curves per bone (only the tangents follow the angle curve now)."""
    arm_ob, model = make_tree(scene)
    doc, binary = write_cli_gltf(arm_ob, tmp_path / "angle.glb")
    first, _, fps = loop(arm_ob)
    animation.write_wind_action(arm_ob, model.bones.names, model.wind.times,
                                model.wind.quaternions, fps=fps, frame_start=first,
                                action=arm_ob.animation_data.action, rotation='QUATERNION')
    assert animation.read_angle_keys(arm_ob) is None     # Blender's exporter writes these
    old_doc, old_binary = write_cli_gltf(arm_ob, tmp_path / "quaternion.glb")
    new, old = rotation_tracks(doc, binary), rotation_tracks(old_doc, old_binary)
    names = {i: n["name"] for i, n in enumerate(doc["nodes"])}
    old_by_name = {old_doc["nodes"][i]["name"]: track for i, track in old.items()}
    compared = 0
    for node, (times, out, _) in new.items():
        old_times, old_out, old_kind = old_by_name[names[node]]
        if len(old_times) == 2:                     # a bone the wind does not move
            continue
        assert old_kind == "CUBICSPLINE"
        np.testing.assert_allclose(times, old_times, atol=1e-6)
        a, b = out.reshape(-1, 3, 4)[:, 1], old_out.reshape(-1, 3, 4)[:, 1]
        b = b * np.sign(np.sum(a * b, axis=1))[:, None]
        np.testing.assert_allclose(a, b, atol=1e-6)
        compared += 1
    assert compared >= len(model.bones) - 1


def test_linear_angle_keys_export_as_linear_rotation(scene, tmp_path):
    arm_ob, model = make_tree(scene)
    first, last, fps = loop(arm_ob)
    animation.write_wind_action(arm_ob, model.bones.names, model.wind.times,
                                model.wind.quaternions, fps=fps, frame_start=first,
                                action=arm_ob.animation_data.action, rotation='AXIS_ANGLE',
                                interpolation='LINEAR')
    doc, binary = write_cli_gltf(arm_ob, tmp_path / "linear.glb")
    assert {s["interpolation"] for s in doc["animations"][0]["samplers"]} == {"LINEAR"}
    times = np.linspace(0.0, (last - first) / fps, 41)
    worst = largest_pose_difference(arm_ob, doc, binary, times, lambda t: first + t * fps)
    assert worst < POSE_TOLERANCE


# --- what a user does with the rig afterwards ------------------------------------------

def test_file_export_gltf_by_hand_samples_the_same_motion(scene, tmp_path):
    """Blender's exporter with its own defaults (every frame sampled for axis-angle bones)."""
    arm_ob, _ = make_tree(scene, frame_start=1)
    first, last, fps = loop(arm_ob)
    path = tmp_path / "by_hand.glb"
    with export.captured_output():
        assert bpy.ops.export_scene.gltf(filepath=str(path), export_format='GLB') == {
            'FINISHED'}
    doc, binary = gltf_json.read(path, "glb", binary=True)
    tracks = rotation_tracks(doc, binary)
    assert len(tracks) == len(arm_ob.pose.bones)
    times = max((track[0] for track in tracks.values()), key=len)
    assert len(times) >= last - first                  # one sample per frame
    frames = np.arange(first, last + 1, 3.0)
    worst = largest_pose_difference(arm_ob, doc, binary, (frames - first) / fps + times[0],
                                    lambda t: first + (t - times[0]) * fps)
    assert worst < POSE_TOLERANCE
    assert validate_one(path)["errors"] == 0


def bone_heads(arm_ob) -> dict:
    return {pb.name: np.array(arm_ob.matrix_world @ pb.head) for pb in arm_ob.pose.bones}


def test_file_export_fbx_by_hand_bakes_the_motion(scene, tmp_path):
    arm_ob, _ = make_tree(scene, frame_start=1)
    first, last, _ = loop(arm_ob)
    frame = int(first + (last - first) // 3)
    set_frame(frame)
    expected = bone_heads(arm_ob)
    set_frame(first)
    rest = bone_heads(arm_ob)
    path = tmp_path / "by_hand.fbx"
    with export.captured_output():
        # simplify 0: every baked frame kept (the default 1.0 thins keys, at up to 2 mm here)
        assert bpy.ops.export_scene.fbx(filepath=str(path), bake_anim=True,
                                        bake_anim_simplify_factor=0.0) == {'FINISHED'}
        bpy.ops.wm.read_factory_settings(use_empty=True)
        assert bpy.ops.import_scene.fbx(filepath=str(path)) == {'FINISHED'}
    (imported,) = [o for o in bpy.data.objects if o.type == 'ARMATURE']
    assert imported.animation_data and imported.animation_data.action
    set_frame(frame)
    got = bone_heads(imported)
    moved = max(np.abs(expected[n] - rest[n]).max() for n in expected)
    assert moved > 1e-2
    assert max(np.abs(got[n] - expected[n]).max() for n in expected) < 1e-4


def test_convert_to_plain_rig_keeps_the_sway_and_the_writer(scene, tmp_path):
    arm_ob, _ = make_tree(scene)
    first, last, fps = loop(arm_ob)
    frame = first + (last - first) / 3
    set_frame(frame)
    before = pose_matrices(arm_ob)
    build.convert_to_plain_rig(arm_ob)
    assert not arm_ob.treegen.is_tree
    set_frame(first)
    set_frame(frame)
    np.testing.assert_allclose(pose_matrices(arm_ob), before, atol=1e-6)
    doc, binary = write_cli_gltf(arm_ob, tmp_path / "plain.glb")
    worst = largest_pose_difference(arm_ob, doc, binary, [0.1, 0.55],
                                    lambda t: first + t * fps)
    assert worst < POSE_TOLERANCE


def test_keying_a_bone_on_top_of_the_wind(scene, tmp_path):
    """A user keys one bone's rotation into the wind action: that bone takes the key, the
    others keep swaying, and the writer hands the changed action to Blender's exporter."""
    arm_ob, _ = make_tree(scene)
    first, last, fps = loop(arm_ob)
    frame = int(first + (last - first) // 2)
    set_frame(frame)
    before = pose_matrices(arm_ob)
    pose_bone = arm_ob.pose.bones[len(arm_ob.pose.bones) // 2]
    pose_bone.rotation_axis_angle = (0.5, 0.0, 0.0, 1.0)
    assert pose_bone.keyframe_insert("rotation_axis_angle", frame=frame)
    action = arm_ob.animation_data.action
    assert action.name == "Tree_Wind"
    set_frame(first)
    set_frame(frame)
    after = pose_matrices(arm_ob)
    index = list(arm_ob.pose.bones).index(pose_bone)
    assert not np.allclose(after[index], before[index], atol=1e-3)
    np.testing.assert_allclose(np.array(pose_bone.rotation_axis_angle), (0.5, 0, 0, 1),
                               atol=1e-6)
    unaffected = [i for i, pb in enumerate(arm_ob.pose.bones)
                  if pb != pose_bone and pose_bone.name not in [p.name for p in pb.parent_recursive]]
    np.testing.assert_allclose(after[unaffected], before[unaffected], atol=1e-6)
    assert animation.read_angle_keys(arm_ob) is None
    doc, binary = write_cli_gltf(arm_ob, tmp_path / "keyed.glb")
    assert validate_one(tmp_path / "keyed.glb")["errors"] == 0
    tracks = rotation_tracks(doc, binary)
    assert len(tracks) == len(arm_ob.pose.bones)
    t = (frame - first) / fps
    worst = largest_pose_difference(arm_ob, doc, binary, [t], lambda t: first + t * fps)
    assert worst < 1e-4


def test_an_action_of_the_users_own_over_the_wind_in_the_nla(scene, tmp_path):
    arm_ob, _ = make_tree(scene)
    first, last, fps = loop(arm_ob)
    frame = int(first + (last - first) // 2)
    set_frame(frame)
    swaying = pose_matrices(arm_ob)
    adt = arm_ob.animation_data
    wind = adt.action
    track = adt.nla_tracks.new()
    track.strips.new(wind.name, int(first), wind)
    adt.action = None
    pose_bone = arm_ob.pose.bones[0]
    pose_bone.location = (0.0, 0.25, 0.0)
    assert pose_bone.keyframe_insert("location", frame=frame)
    assert adt.action is not None and adt.action != wind
    set_frame(first)
    set_frame(frame)
    both = pose_matrices(arm_ob)
    # every bone follows the root's offset and still sways: the offset is a translation
    offset = both[:, 12:15] - swaying[:, 12:15]   # column-major: the translation
    assert np.abs(offset - offset[0]).max() < 1e-5 and np.abs(offset[0]).max() > 0.1
    np.testing.assert_allclose(both.reshape(-1, 4, 4)[:, :3, :3],
                               swaying.reshape(-1, 4, 4)[:, :3, :3], atol=1e-6)
    assert animation.read_angle_keys(arm_ob) is None
    write_cli_gltf(arm_ob, tmp_path / "nla.glb")
    assert validate_one(tmp_path / "nla.glb")["errors"] == 0
