"""A tree's animation clips on its armature: one action per clip, the first the active
action, every other one on an NLA track of its own (named after the clip, muted), so an
artist can blend them in the NLA editor; switching the active clip swaps an action and a
track. The actions carry ``treegen_clip`` (the clip's name) and ``treegen_wind`` (TreeGen's
mark, which Convert to Plain Rig drops).

Wind clips key the bones' rotation angle (``animation.write_wind_action``), Grow keys
their scale (``animation.write_scale_action``): different channels, so a Grow track
unmuted under a wind clip plays both at once. A channel that no playing action animates
keeps its last value in Blender, so switching clips puts every bone back to rest first
(angle 0, scale 1)."""

from __future__ import annotations

import bpy

from ..core.clip_list import WIND_CLIPS, clip_title, export_names, parse_clip_list
from ..core.motion.wind import rest_space_axes
from . import animation

WIND_KEY = "treegen_wind"   # custom property on TreeGen's clip actions
CLIP_KEY = "treegen_clip"   # the clip's name (core/clip_list.py) on its action
# The wind's layout: one angle curve per bone about the bone's constant sway axis (a quarter
# of the quaternion layout's curves; see blender/animation.py).
WIND_ROTATION = 'AXIS_ANGLE'
# Breeze keeps the action name the single wind loop always had.
ACTION_NAMES = {"breeze": "Tree_Wind"}


def wind_axes(bones, clip):
    """(B, 3) the axis each bone of wind clip ``clip`` turns about, in its rest space: the
    layered wind's own (some bones turn across the wind), else up x wind."""
    if clip.local_axes is not None:
        return clip.local_axes
    return rest_space_axes(bones, clip.axis)


def action_name(clip: str) -> str:
    return ACTION_NAMES.get(clip, f"Tree_{clip_title(clip)}")


def clip_of(action) -> str | None:
    """The clip ``action`` holds, or None when it is not TreeGen's (an action marked
    before clips existed is Breeze)."""
    if action is None or WIND_KEY not in action:
        return None
    return str(action.get(CLIP_KEY, "breeze"))


def our_tracks(arm_ob) -> list:
    """The NLA tracks that hold one of TreeGen's clips (one strip, our action)."""
    adt = arm_ob.animation_data
    if adt is None:
        return []
    return [t for t in adt.nla_tracks
            if len(t.strips) == 1 and clip_of(t.strips[0].action) is not None]


def clip_actions(arm_ob) -> dict:
    """Clip name -> action, over the active action and TreeGen's NLA tracks."""
    adt = arm_ob.animation_data
    found = {}
    if adt is not None and clip_of(adt.action) is not None:
        found[clip_of(adt.action)] = adt.action
    for track in our_tracks(arm_ob):
        found.setdefault(clip_of(track.strips[0].action), track.strips[0].action)
    return found


def clip_names(arm_ob) -> list:
    """The tree's clips in its animation_clips order (the ones it has)."""
    found = clip_actions(arm_ob)
    try:
        order = parse_clip_list(arm_ob.treegen.animation_clips)
    except (AttributeError, ValueError):
        order = ()
    return [n for n in order if n in found] + [n for n in found if n not in order]


def active_clip(arm_ob) -> str | None:
    adt = arm_ob.animation_data
    return clip_of(adt.action) if adt is not None else None


def write_clips(context, arm_ob, model, ledger, group_curves: bool) -> None:
    """The model's clips onto ``arm_ob``: TreeGen's actions are refilled in place (their
    names and any references survive a regenerate), new ones made, ones no longer asked
    for removed; the first clip active, the others on muted tracks."""
    existing = clip_actions(arm_ob)
    _remember_layout(arm_ob, ledger)
    scene = context.scene
    fps = scene.render.fps / scene.render.fps_base
    written = []
    for clip in model.clips:
        action = existing.pop(clip.name, None)
        if clip.name in WIND_CLIPS:
            action_out = animation.write_wind_action(
                arm_ob, model.bones.names, clip.times, clip.quaternions, fps=fps,
                frame_start=scene.frame_start, name=action_name(clip.name), action=action,
                group_curves=group_curves, rotation=WIND_ROTATION,
                axes=wind_axes(model.bones, clip), rates=clip.rates)
        else:
            action_out = animation.write_scale_action(
                arm_ob, model.bones.names, clip.times, clip.scales, fps=fps,
                frame_start=scene.frame_start, name=action_name(clip.name), action=action,
                group_curves=group_curves)
        if action is None:
            ledger.add(action_out)
            action_out[WIND_KEY] = True
            action_out[CLIP_KEY] = clip.name
        written.append(action_out)
    _clear_tracks(arm_ob)
    adt = arm_ob.animation_data
    for action in existing.values():          # clips no longer asked for
        if adt is not None and adt.action == action:
            adt.action = None
        if action.users == 0:
            bpy.data.actions.remove(action)
    if not written:
        return
    for action in written[1:]:
        _push_to_track(arm_ob, action)
    # A wind clip's curve sets the angle; after Grow's the bones must be back at rest.
    _make_active(arm_ob, written[0], rest=model.clips[0].name not in WIND_CLIPS)


def set_active_clip(arm_ob, name: str) -> None:
    """Make clip ``name`` the active action; the one active before goes to a muted track
    of its own. Raises KeyError for a clip the tree does not have, and ValueError (nothing
    changed) when the active action is the user's own: switching would leave it without a
    user, to be lost when the file is saved."""
    found = clip_actions(arm_ob)
    if name not in found:
        raise KeyError(f"{arm_ob.name!r} has no clip {name!r}; it has "
                       f"{', '.join(clip_names(arm_ob)) or 'none'}")
    adt = arm_ob.animation_data
    target, current = found[name], adt.action
    if target == current:
        return
    if current is not None and clip_of(current) is None:
        raise ValueError(f"the active action {current.name!r} is not one of TreeGen's clips; "
                         "push it down into the NLA first")
    for track in our_tracks(arm_ob):
        if track.strips[0].action == target:
            adt.nla_tracks.remove(track)
    if clip_of(current) is not None:
        adt.action = None
        _push_to_track(arm_ob, current)
    _make_active(arm_ob, target, rest=True)


def _make_active(arm_ob, action, rest: bool) -> None:
    adt = arm_ob.animation_data or arm_ob.animation_data_create()
    adt.action = action
    if animation.uses_slotted_actions():
        slot = animation.action_slot(action, arm_ob)
        if slot is not None:
            adt.action_slot = slot
    if rest:
        _rest_pose_channels(arm_ob)


def _rest_pose_channels(arm_ob) -> None:
    """Angle 0 (axes kept) and scale 1 on every pose bone: the values a channel keeps when
    the active clip does not animate it."""
    for pose_bone in arm_ob.pose.bones:
        if pose_bone.rotation_mode == 'AXIS_ANGLE':
            axis = tuple(pose_bone.rotation_axis_angle)[1:]
            pose_bone.rotation_axis_angle = (0.0, *axis)
        pose_bone.scale = (1.0, 1.0, 1.0)


def _push_to_track(arm_ob, action) -> None:
    """``action`` on a new muted NLA track named after its clip, from its first frame."""
    adt = arm_ob.animation_data or arm_ob.animation_data_create()
    track = adt.nla_tracks.new()
    track.name = clip_title(clip_of(action))
    strip = track.strips.new(track.name, int(round(action.frame_range[0])), action)
    if animation.uses_slotted_actions():
        slot = animation.action_slot(action, arm_ob)
        if slot is not None and strip.action_slot != slot:
            strip.action_slot = slot
    track.mute = True


def _clear_tracks(arm_ob) -> None:
    adt = arm_ob.animation_data
    for track in our_tracks(arm_ob):
        adt.nla_tracks.remove(track)


def _remember_layout(arm_ob, ledger) -> None:
    """On rollback, the active action and TreeGen's tracks go back to what they were."""
    adt = arm_ob.animation_data
    if adt is None:
        return
    active = adt.action
    tracks = [t.strips[0].action for t in our_tracks(arm_ob)]

    def restore():
        _clear_tracks(arm_ob)
        for action in tracks:
            if action.name in bpy.data.actions:
                _push_to_track(arm_ob, action)
        if active is None or active.name in bpy.data.actions:
            adt.action = active

    ledger.undo(restore)


def convert_to_plain(arm_ob) -> None:
    """Drop TreeGen's marks from the clip actions (they stay ordinary actions)."""
    for action in clip_actions(arm_ob).values():
        action.pop(WIND_KEY, None)
        action.pop(CLIP_KEY, None)


def export_clips(arm_ob):
    """What the command line's glTF writer writes itself: ``[(export name, keys)]``, one
    per clip in the tree's order (``animation.AngleKeys`` for a wind clip,
    ``animation.ScaleKeys`` for Grow), when the rig's animation is exactly TreeGen's
    clips - the active action and TreeGen's muted tracks, nothing else, no drivers; else
    None (the rig goes through Blender's exporter). A rig with one action and no tracks
    (a plain rig, too) is read as its one wind clip."""
    adt = arm_ob.animation_data
    if adt is None or adt.action is None or len(adt.drivers):
        return None
    if not len(adt.nla_tracks):
        name = clip_of(adt.action)
        keys = (animation.scale_keys_of(adt.action, arm_ob) if name == "grow"
                else animation.angle_keys_of(adt.action, arm_ob))
        return None if keys is None else [(export_names([name or "breeze"])[0], keys)]
    tracks = our_tracks(arm_ob)
    if (len(tracks) != len(adt.nla_tracks) or clip_of(adt.action) is None
            or any(not t.mute or t.strips[0].mute for t in tracks)):
        return None
    found = clip_actions(arm_ob)
    names = clip_names(arm_ob)
    out = []
    for name, title in zip(names, export_names(names)):
        action = found[name]
        keys = (animation.scale_keys_of(action, arm_ob) if name == "grow"
                else animation.angle_keys_of(action, arm_ob))
        if keys is None:
            return None
        out.append((title, keys))
    return out


def renamed_for_export(arm_ob):
    """``[(action, export name)]`` of the tree's clips (the FBX takes are named after the
    actions); a rig with one untagged action: that action, ``Wind``."""
    found = clip_actions(arm_ob)
    if not found:
        adt = arm_ob.animation_data
        return [(adt.action, "Wind")] if adt is not None and adt.action else []
    names = clip_names(arm_ob)
    return list(zip((found[n] for n in names), export_names(names)))
