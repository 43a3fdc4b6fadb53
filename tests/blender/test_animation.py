"""write_wind_action: curves, keys, looping, slot assignment and refills, on 4.2 and 5.0."""

import math

import bpy
import numpy as np
import pytest
from mathutils import Quaternion

from treegen_addon.blender import animation
from treegen_addon.blender.animation import action_fcurves, action_groups, write_wind_action
from treegen_addon.core.motion import sway_handles, sway_keys
from treegen_addon.core.motion.sway_keys import loop_frame_range

BONES = ["Trunk", "Branch_1", "Branch_2"]
FPS = 24.0
PERIOD = 2.0          # seconds: 48 frames
KEYS = 9              # a key every 6 frames


def make_armature(scene, names=BONES):
    """A small chain armature: Trunk -> Branch_1 -> Branch_2, up the Z axis."""
    arm = bpy.data.armatures.new("TestArm")
    ob = bpy.data.objects.new("TestArm", arm)
    scene.collection.objects.link(ob)
    bpy.context.view_layer.objects.active = ob
    bpy.ops.object.mode_set(mode='EDIT')
    parent = None
    for i, name in enumerate(names):
        bone = arm.edit_bones.new(name)
        bone.head = (0.0, 0.0, float(i))
        bone.tail = (0.0, 0.0, float(i + 1))
        bone.parent = parent
        parent = bone
    bpy.ops.object.mode_set(mode='OBJECT')
    for pose_bone in ob.pose.bones:
        pose_bone.rotation_mode = 'XYZ'   # as an artist may have left them
    return ob


def sway(bone_count, keys=KEYS, period=PERIOD, amplitude=0.3, phase=0.0):
    """(K,) times and (B, K, 4) quaternions: each bone swings about its own axis."""
    times = np.linspace(0.0, period, keys)
    angle = amplitude * np.sin(2 * np.pi * times / period + phase)          # (K,)
    quats = np.empty((bone_count, keys, 4))
    for b in range(bone_count):
        axis = np.array([1.0, 0.5 * b, 0.2])
        axis /= np.linalg.norm(axis)
        scale = 1.0 + 0.5 * b
        quats[b, :, 0] = np.cos(scale * angle / 2)
        quats[b, :, 1:] = axis * np.sin(scale * angle / 2)[:, None]
    quats[:, -1] = quats[:, 0]           # the loop closes exactly
    return times, quats


def curve_map(action, ob):
    """{(data_path, index): fcurve} of the action's curves for ``ob``."""
    return {(fc.data_path, fc.array_index): fc for fc in action_fcurves(action, ob)}


def keys_of(fcurve):
    """(K, 2) frames and values of a curve's keys."""
    co = np.empty(len(fcurve.keyframe_points) * 2, dtype=np.float32)
    fcurve.keyframe_points.foreach_get("co", co)
    return co.reshape(-1, 2)


def rotation_at(scene, ob, frame, bone):
    """The pose bone's animated quaternion after evaluating ``frame`` (may be fractional)."""
    scene.frame_set(int(math.floor(frame)), subframe=frame - math.floor(frame))
    return np.array(ob.pose.bones[bone].rotation_quaternion)


@pytest.fixture
def rig(clean_scene):
    scene = clean_scene
    scene.render.fps = int(FPS)
    scene.render.fps_base = 1.0
    return scene, make_armature(scene)


@pytest.fixture
def written(rig):
    scene, ob = rig
    times, quats = sway(len(BONES))
    action = write_wind_action(ob, BONES, times, quats, fps=FPS, frame_start=1)
    return scene, ob, action, times, quats


def test_four_quaternion_curves_per_bone_grouped_by_bone(written):
    _, ob, action, _, _ = written
    curves = action_fcurves(action, ob)
    assert len(curves) == 4 * len(BONES)
    expected = {(f'pose.bones["{b}"].rotation_quaternion', i) for b in BONES for i in range(4)}
    assert set(curve_map(action, ob)) == expected
    for fc in curves:
        bone = fc.data_path.split('"')[1]
        assert fc.group is not None and fc.group.name == bone
    assert sorted(g.name for g in action_groups(action, ob)) == sorted(BONES)


def test_keys_at_the_right_frames_with_the_right_values(written):
    _, ob, action, times, quats = written
    curves = curve_map(action, ob)
    expected_frames = 1 + times * FPS
    for b, bone in enumerate(BONES):
        for i in range(4):
            co = keys_of(curves[(f'pose.bones["{bone}"].rotation_quaternion', i)])
            assert co.shape == (KEYS, 2)
            np.testing.assert_allclose(co[:, 0], expected_frames, atol=1e-4)
            np.testing.assert_allclose(co[:, 1], quats[b, :, i], atol=1e-6)


def test_every_curve_loops_with_a_cycles_modifier_and_bezier_keys(written):
    _, ob, action, _, _ = written
    for fc in action_fcurves(action, ob):
        assert [m.type for m in fc.modifiers] == ['CYCLES']
        assert fc.modifiers[0].mode_before == 'REPEAT' and fc.modifiers[0].mode_after == 'REPEAT'
        assert {k.interpolation for k in fc.keyframe_points} == {'BEZIER'}
        assert {k.handle_left_type for k in fc.keyframe_points} == {'AUTO_CLAMPED'}


def test_action_is_assigned_and_pose_bones_use_quaternions(written):
    _, ob, action, _, _ = written
    assert ob.animation_data.action == action
    if animation.uses_slotted_actions():
        slot = ob.animation_data.action_slot
        assert slot is not None and slot.target_id_type == 'OBJECT'
        assert slot.identifier == "OB" + ob.name
        assert list(action.slots) == [slot]
    for bone in BONES:
        assert ob.pose.bones[bone].rotation_mode == 'QUATERNION'


def test_action_frame_range_is_one_cyclic_loop(written):
    _, _, action, _, _ = written
    assert action.use_frame_range and action.use_cyclic
    assert action.frame_start == pytest.approx(1.0)
    assert action.frame_end == pytest.approx(1.0 + PERIOD * FPS)


def test_pose_at_keys_matches_and_repeats_one_period_later(written):
    scene, ob, _, times, quats = written
    period_frames = PERIOD * FPS
    for k in (0, 3, 5):
        frame = 1 + times[k] * FPS
        for b, bone in enumerate(BONES):
            here = rotation_at(scene, ob, frame, bone)
            np.testing.assert_allclose(here, quats[b, k], atol=1e-5)
            for shift in (period_frames, 3 * period_frames, -period_frames):
                np.testing.assert_allclose(rotation_at(scene, ob, frame + shift, bone), here,
                                           atol=1e-5)


def test_pose_matrix_beyond_the_range_equals_the_first_loop(written):
    scene, ob, _, _, _ = written
    period_frames = int(PERIOD * FPS)
    frame = 8  # between keys
    scene.frame_set(frame)
    first = [np.array(ob.pose.bones[b].matrix) for b in BONES]
    scene.frame_set(frame + 2 * period_frames)
    later = [np.array(ob.pose.bones[b].matrix) for b in BONES]
    for a, b in zip(first, later):
        np.testing.assert_allclose(a, b, atol=1e-5)
    # and the pose really moved away from rest there
    assert not np.allclose(first[2][:3, :3], np.array(ob.data.bones[BONES[2]].matrix_local)[:3, :3],
                           atol=1e-3)


def test_between_keys_bezier_is_smooth_and_stays_near_the_keys(written):
    scene, ob, action, times, quats = written
    bone = BONES[1]
    fc = curve_map(action, ob)[(f'pose.bones["{bone}"].rotation_quaternion', 1)]
    # Mid frame between keys 1 and 2: between their values (monotone stretch of the sine).
    mid = 1 + (times[1] + times[2]) / 2 * FPS
    value = rotation_at(scene, ob, mid, bone)[1]
    lo, hi = sorted((quats[1, 1, 1], quats[1, 2, 1]))
    assert lo < value < hi
    # The loop seam is smooth: the slope just before the closing key equals the slope just
    # after the first key (cyclic auto handles), and the value is continuous.
    last = 1 + times[-1] * FPS
    eps = 1e-2
    slope_before = (fc.evaluate(last) - fc.evaluate(last - eps)) / eps
    slope_after = (fc.evaluate(1 + eps) - fc.evaluate(1)) / eps
    assert slope_after == pytest.approx(slope_before, rel=0.05, abs=1e-4)
    assert abs(slope_after) > 1e-3  # a sine crosses zero steeply at t=0


def test_linear_interpolation_between_keys_is_the_weighted_mean(rig):
    scene, ob = rig
    times, quats = sway(len(BONES))
    write_wind_action(ob, BONES, times, quats, fps=FPS, interpolation='LINEAR')
    for k in (0, 2, KEYS - 2):
        for w in (0.5, 0.25):      # a whole frame (3 of 6) and a subframe (1.5 of 6)
            frame = 1 + ((1 - w) * times[k] + w * times[k + 1]) * FPS
            for b, bone in enumerate(BONES):
                np.testing.assert_allclose(rotation_at(scene, ob, frame, bone),
                                           (1 - w) * quats[b, k] + w * quats[b, k + 1],
                                           atol=1e-5)


def test_frame_start_and_fractional_fps_shift_the_keys(rig):
    _, ob = rig
    times, quats = sway(len(BONES))
    fps = 30000 / 1001
    action = write_wind_action(ob, BONES, times, quats, fps=fps, frame_start=10)
    co = keys_of(action_fcurves(action, ob)[0])
    np.testing.assert_allclose(co[:, 0], 10 + times * fps, rtol=1e-6)
    assert action.frame_end == pytest.approx(10 + PERIOD * fps, rel=1e-6)


def test_refill_keeps_the_datablock_and_leaves_nothing_behind(rig):
    scene, ob = rig
    times, quats = sway(len(BONES))
    action = write_wind_action(ob, BONES, times, quats, fps=FPS, name="Tree_Wind")
    pointer, name = action.as_pointer(), action.name
    slot_handle = ob.animation_data.action_slot.handle if animation.uses_slotted_actions() else None

    # Regenerate with fewer bones, more keys, another shape.
    times2, quats2 = sway(2, keys=13, phase=1.0, amplitude=0.1)
    again = write_wind_action(ob, BONES[:2], times2, quats2, fps=FPS, action=action)

    assert again.as_pointer() == pointer and again.name == name
    assert len(bpy.data.actions) == 1
    assert ob.animation_data.action == again
    curves = curve_map(again, ob)
    assert set(curves) == {(f'pose.bones["{b}"].rotation_quaternion', i)
                           for b in BONES[:2] for i in range(4)}
    assert sorted(g.name for g in action_groups(again, ob)) == sorted(BONES[:2])
    for b, bone in enumerate(BONES[:2]):
        for i in range(4):
            fc = curves[(f'pose.bones["{bone}"].rotation_quaternion', i)]
            co = keys_of(fc)
            np.testing.assert_allclose(co[:, 1], quats2[b, :, i], atol=1e-6)
            assert len(fc.modifiers) == 1
    if animation.uses_slotted_actions():
        assert len(again.slots) == 1 and len(again.layers) == 1
        assert len(again.layers[0].strips) == 1
        assert ob.animation_data.action_slot.handle == slot_handle
    # The dropped bone is no longer animated: it stays where it is posed.
    ob.pose.bones[BONES[2]].rotation_quaternion = (1.0, 0.0, 0.0, 0.0)
    rotation = rotation_at(scene, ob, 7, BONES[2])
    np.testing.assert_allclose(rotation, (1.0, 0.0, 0.0, 0.0), atol=1e-6)


def test_sign_flipped_key_is_made_continuous(rig):
    scene, ob = rig
    times, quats = sway(1)
    flipped = quats.copy()
    flipped[0, 4] *= -1.0          # same rotation, other hemisphere
    write_wind_action(ob, BONES[:1], times, flipped, fps=FPS, interpolation='LINEAR')
    mid = 1 + (times[3] + times[4]) / 2 * FPS
    got = Quaternion(rotation_at(scene, ob, mid, BONES[0])).normalized()
    want = Quaternion((quats[0, 3] + quats[0, 4]) / 2).normalized()
    assert got.rotation_difference(want).angle < 1e-4


def test_loop_frame_range_plays_one_period_without_repeating_the_seam():
    times = np.linspace(0.0, PERIOD, KEYS)
    assert loop_frame_range(times, FPS, 1) == (1, 48)
    assert loop_frame_range(times, 25.0, 0) == (0, 49)
    assert loop_frame_range(times, 30000 / 1001, 1) == (1, 60)


def test_bad_input_is_rejected_before_anything_is_written(rig):
    _, ob = rig
    times, quats = sway(len(BONES))
    with pytest.raises(ValueError):
        write_wind_action(ob, BONES, times, quats[:, :-1], fps=FPS)
    with pytest.raises(KeyError):
        write_wind_action(ob, BONES + ["Nope"], times, sway(4)[1], fps=FPS)
    assert len(bpy.data.actions) == 0
    assert ob.animation_data is None


def test_curves_can_be_left_ungrouped(rig):
    """Large rigs skip the per-bone groups (they make Blender's curve creation dearer)."""
    scene, ob = rig
    times, quats = sway(len(BONES))
    action = write_wind_action(ob, BONES, times, quats, fps=FPS, group_curves=False)
    curves = action_fcurves(action, ob)
    assert len(curves) == 4 * len(BONES)
    assert all(fc.group is None for fc in curves)
    assert action_groups(action, ob) == []


@pytest.mark.parametrize("rotation", ["QUATERNION", "AXIS_ANGLE"])
def test_keys_ignore_the_users_preferences_for_new_keys(rig, rotation):
    """add() takes the preferred interpolation and handles; ours are set whatever they are."""
    _, ob = rig
    edit = bpy.context.preferences.edit
    saved = edit.keyframe_new_interpolation_type, edit.keyframe_new_handle_type
    edit.keyframe_new_interpolation_type, edit.keyframe_new_handle_type = 'CONSTANT', 'VECTOR'
    try:
        times, quats = sway(len(BONES))
        action = write_wind_action(ob, BONES, times, quats, fps=FPS, rotation=rotation)
    finally:
        edit.keyframe_new_interpolation_type, edit.keyframe_new_handle_type = saved
    # The angle curves' handles are placed by TreeGen (FREE), the quaternions' by Blender.
    handles = 'FREE' if rotation == 'AXIS_ANGLE' else 'AUTO_CLAMPED'
    for fc in action_fcurves(action, ob):
        assert {k.interpolation for k in fc.keyframe_points} == {'BEZIER'}
        assert {k.handle_left_type for k in fc.keyframe_points} == {handles}
        assert {k.handle_right_type for k in fc.keyframe_points} == {handles}


def test_axis_angle_layout_is_one_angle_curve_per_bone_posed_as_the_quaternions(rig):
    scene, ob = rig
    times, quats = sway(len(BONES))
    action = write_wind_action(ob, BONES, times, quats, fps=FPS, rotation='AXIS_ANGLE')
    curves = curve_map(action, ob)
    assert set(curves) == {(f'pose.bones["{b}"].rotation_axis_angle', 0) for b in BONES}
    for fc in curves.values():
        assert [m.type for m in fc.modifiers] == ['CYCLES']
        assert fc.group is not None and fc.group.name == fc.data_path.split('"')[1]
    for b, bone in enumerate(BONES):
        assert ob.pose.bones[bone].rotation_mode == 'AXIS_ANGLE'
        co = keys_of(curves[(f'pose.bones["{bone}"].rotation_axis_angle', 0)])
        np.testing.assert_allclose(co[:, 0], 1 + times * FPS, atol=1e-4)
        for k in (0, 3, 5):
            scene.frame_set(int(co[k, 0]), subframe=float(co[k, 0] % 1))
            got = ob.pose.bones[bone].matrix_basis.to_quaternion()
            assert got.rotation_difference(Quaternion(quats[b, k])).angle < 1e-5
    # The exporters read the layout back: one angle curve a bone, at the written keys.
    keys = animation.read_angle_keys(ob)
    assert keys is not None and keys.bones == BONES and keys.interpolation == 'BEZIER'
    np.testing.assert_allclose(keys.frames, 1 + times * FPS, atol=1e-4)


# --- The angle curves' handles: the quaternion curves' motion between keys -----------------

def pose_matrices_at(scene, ob, frames) -> np.ndarray:
    """(F, B, 16) armature-space pose matrices at ``frames`` (fractional allowed)."""
    out = []
    for frame in frames:
        scene.frame_set(int(math.floor(frame)), subframe=frame - math.floor(frame))
        m = np.empty(len(ob.pose.bones) * 16, np.float32)
        ob.pose.bones.foreach_get("matrix", m)
        out.append(m.reshape(-1, 16))
    return np.array(out, np.float64)


def handle_heights(action, ob) -> np.ndarray:
    out = []
    for fc in action_fcurves(action, ob):
        for prop in ("handle_left", "handle_right"):
            h = np.empty(2 * len(fc.keyframe_points), np.float32)
            fc.keyframe_points.foreach_get(prop, h)
            out.append(h)
    return np.array(out)


def test_angle_curves_turn_the_bones_as_the_quaternion_curves_did_between_keys(rig):
    """A sway of up to 0.2 rad with up to 0.14 rad between keys (W-large's tree: 0.08): the
    angle curve with TreeGen's handles poses the bones as the four quaternion curves did, at
    whole frames, subframes and past the loop point; the same angle keys with Blender's
    automatic handles miss by ten times more. (The fit's remainder grows with the cube of
    the turn between keys: 3.7e-5 at 0.4 rad.)"""
    scene, ob = rig
    times, quats = sway(len(BONES), amplitude=0.1)
    frames = np.concatenate([np.arange(1.0, 62.0), np.arange(1.0, 62.0) + 0.37])
    action = write_wind_action(ob, BONES, times, quats, fps=FPS, rotation='QUATERNION')
    expected = pose_matrices_at(scene, ob, frames)
    write_wind_action(ob, BONES, times, quats, fps=FPS, action=action, rotation='AXIS_ANGLE')
    fitted = np.abs(pose_matrices_at(scene, ob, frames) - expected).max()
    assert fitted < 3e-6
    for fc in action_fcurves(action, ob):
        for key in fc.keyframe_points:
            key.handle_left_type = key.handle_right_type = 'AUTO_CLAMPED'
        fc.update()
    automatic = np.abs(pose_matrices_at(scene, ob, frames) - expected).max()
    assert automatic > 10 * fitted and automatic > 1e-5


def test_looping_curve_handles_are_the_handles_blender_gives_looping_curves(rig):
    _, ob = rig
    times, quats = sway(len(BONES), amplitude=0.6)
    action = write_wind_action(ob, BONES, times, quats, fps=FPS, rotation='QUATERNION')
    curves = action_fcurves(action, ob)
    rows = np.array([keys_of(fc)[:, 1] for fc in curves])
    left, right = animation.looping_curve_handles(1 + times * FPS, rows)
    for fc, l, r in zip(curves, left, right):
        for prop, expected in (("handle_left", l), ("handle_right", r)):
            h = np.empty(2 * len(fc.keyframe_points), np.float32)
            fc.keyframe_points.foreach_get(prop, h)
            np.testing.assert_array_equal(h[1::2], expected.astype(np.float32))


def test_angle_handles_do_not_depend_on_the_preferences(rig):
    """Same keys, same curve, whatever the preferences give new curves (auto smoothing) and
    new keys (handle type): the tree is deterministic."""
    _, ob = rig
    times, quats = sway(len(BONES), amplitude=0.6)
    action = write_wind_action(ob, BONES, times, quats, fps=FPS, rotation='AXIS_ANGLE')
    default = handle_heights(action, ob)
    edit = bpy.context.preferences.edit
    saved = edit.fcurve_new_auto_smoothing, edit.keyframe_new_handle_type
    edit.fcurve_new_auto_smoothing, edit.keyframe_new_handle_type = 'NONE', 'VECTOR'
    try:
        write_wind_action(ob, BONES, times, quats, fps=FPS, action=action,
                          rotation='AXIS_ANGLE')
    finally:
        edit.fcurve_new_auto_smoothing, edit.keyframe_new_handle_type = saved
    np.testing.assert_array_equal(handle_heights(action, ob), default)


# Recorded under bpy 5.0.1 and checked under every supported version (both venvs run it):
# Blender's smoothing and TreeGen's fit give the same bits on 4.2 and 5.0.
ANGLE_HANDLES_SHA256 = "ae246d239e36a68b"


def test_angle_handles_are_the_same_bits_on_every_blender_version():
    import hashlib
    from treegen_addon.core import build_tree
    from treegen_addon.core.params import TreeGrowthProperties
    from treegen_addon.core.motion.wind import rest_space_axes
    model = build_tree(TreeGrowthProperties(max_iteration_count=30, two_split_chance=40.0))
    frames = sway_keys.key_frames(model.wind.times, 24.0, 1)
    q = sway_keys.hemisphere_continuous(model.wind.quaternions)
    axes, angles = sway_keys.sway_axes_and_angles(q, rest_space_axes(model.bones,
                                                                      model.wind.axis))
    w, s = q[..., 0], np.einsum("bki,bi->bk", q[..., 1:], axes)
    left, right = sway_handles.angle_handles(
        frames, angles, w, s, animation.looping_curve_handles(frames, w),
        animation.looping_curve_handles(frames, s))
    digest = hashlib.sha256(left.astype(np.float32).tobytes()
                            + right.astype(np.float32).tobytes()).hexdigest()
    assert digest[:16] == ANGLE_HANDLES_SHA256
