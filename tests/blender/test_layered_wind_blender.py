"""The layered wind (issue 31) in Blender and in the glTF: the same one-angle-curve rig as the
chapter's wind, every clip's action looping over its period at 12 keys a second, the file
valid, its clips closing exactly and posing the joints as Blender poses the bones."""

import bpy
import numpy as np
import pytest

from tests.helpers.blender import largest_pose_difference, rotation_tracks
from tests.helpers.gltf import validate_one
from treegen_addon.blender import animation, build, clip_tracks, export
from treegen_addon.core.params import TreeGrowthProperties
from treegen_addon.formats import gltf_json

PARAMS = dict(seed=11, max_iteration_count=14, two_split_chance=30.0, wind_model="layered",
              wind_period=2.0, calm_period=3.0, storm_period=1.0, wind_gustiness=0.4,
              animation_clips="calm,breeze,storm")
LOOPS = {"calm": 3.0, "breeze": 6.0, "storm": 3.0}      # gusty: three periods a loop


@pytest.fixture
def tree(scene):
    scene.frame_start = 0   # as the command line's scene
    arm_ob, _ = build.create_tree(bpy.context, TreeGrowthProperties(**PARAMS),
                                  location=(0.0, 0.0, 0.0))
    return arm_ob


def test_each_clip_is_one_angle_curve_a_bone_looping_at_12_keys_a_second(tree):
    for name, loop in LOOPS.items():
        clip_tracks.set_active_clip(tree, name)
        keys = animation.angle_keys_of(tree.animation_data.action, tree)
        assert len(keys.bones) == len(tree.pose.bones)
        assert keys.angles.shape[1] == round(loop * 12) + 1, name
        np.testing.assert_array_equal(keys.angles[:, 0], keys.angles[:, -1])
        assert np.ptp(keys.angles, axis=1).min() > 0.0     # every bone moves
        assert tree.animation_data.action.use_cyclic


def test_gltf_clips_are_valid_loop_and_pose_as_blender(tree, scene, tmp_path):
    path = tmp_path / "layered.glb"
    with export.captured_output():
        export.write_gltf(path, "glb", tree)
    doc, binary = gltf_json.read(path, "glb", binary=True)
    assert [a["name"] for a in doc["animations"]] == ["Calm", "Breeze", "Storm"]
    report = validate_one(path)
    assert report["errors"] == 0, report["messages"][:5]
    fps = scene.render.fps / scene.render.fps_base
    for index, (name, loop) in enumerate(LOOPS.items()):
        for times, out, kind in rotation_tracks(doc, binary, index).values():
            values = out.reshape(-1, 3, 4)[:, 1]
            assert np.array_equal(values[0], values[-1])
            assert times[-1] == pytest.approx(loop, rel=1e-6)
        clip_tracks.set_active_clip(tree, name)
        first = tree.animation_data.action.frame_range[0]
        worst = largest_pose_difference(tree, doc, binary, np.linspace(0, loop, 13),
                                        lambda t: first + t * fps, animation=index)
        assert worst < 1e-5, name


def test_between_keys_blender_plays_the_band_limited_sway(tree, scene):
    """Halfway between two keys Blender's angle curves (FREE handles from the keys' exact
    slopes) pass within 3% of each bone's RMS sway of the band-limited signal its keys
    sample; and some bones turn about another axis than others (the cross-wind sway)."""
    clip_tracks.set_active_clip(tree, "breeze")
    action = tree.animation_data.action
    keys = animation.angle_keys_of(action, tree)
    angles = keys.angles[:, :-1]
    count = angles.shape[1]
    halfway = np.fft.irfft(np.fft.rfft(angles, axis=1), n=2 * count, axis=1)[:, 1::2] * 2.0
    mid = (keys.frames[:-1] + keys.frames[1:]) / 2.0
    curves = {fc.data_path: fc for fc in animation.action_fcurves(action, tree)}
    played = np.array([[curves[animation.AXIS_ANGLE_PATH.format(name)].evaluate(f)
                        for f in mid] for name in keys.bones])
    rms = np.sqrt(np.mean((angles - angles.mean(axis=1, keepdims=True)) ** 2, axis=1))
    miss = np.sqrt(np.mean((played - halfway) ** 2, axis=1)) / rms
    assert miss.max() < 0.03, miss.max()
    # In the armature's space every bone turns about up x wind or about the horizontal
    # downwind axis, and both kinds are there.
    bones = tree.data.bones
    world = np.array([np.array(bones[name].matrix_local.to_3x3()) @ axis
                      for name, axis in zip(keys.bones, keys.axes)])
    along = np.abs(world @ np.array([-1.0, 0.0, 0.0]))      # wind +Y: up x wind is -X
    across = np.abs(world @ np.array([0.0, 1.0, 0.0]))
    assert np.all(np.maximum(along, across) > 1.0 - 1e-5)
    assert along.sum() > across.sum() > 0.1 * len(world)
