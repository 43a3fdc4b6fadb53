"""Wind keys -> a looping action on the armature, in bulk (and the Grow clip's scale keys,
``write_scale_action``, at the end; ``blender/clip_tracks.py`` puts a tree's clips together).

The sway turns each bone about one fixed axis (up x wind, in the bone's rest space), so one
animated channel per bone carries it. Two layouts (``rotation=``):

* ``'AXIS_ANGLE'`` (what the tree builder writes): the pose bone is in axis-angle rotation
  mode, its axis (``rotation_axis_angle[1:4]``) is set once and not animated, and one F-curve
  per bone, ``pose.bones["<name>"].rotation_axis_angle`` index 0, keys the angle. A quarter
  of the curves of the quaternion layout - and F-curve creation is quadratic (below).
* ``'QUATERNION'``: four F-curves ``pose.bones["<name>"].rotation_quaternion`` (w, x, y, z).

Both key the same seed keys at the same frames, Bezier (looping) or linear. The quaternion
layout's Bezier handles are Blender's own (auto-clamped, its default smoothing); the angle
curves get FREE handles placed so that between keys the bone turns as the four quaternion
curves turned it (``core/motion/sway_handles.py``; Blender computes the quaternion curves'
handles on one scratch curve, :func:`looping_curve_handles`). Measured on W-large seed 1,
4,642 bones, every frame and a subframe of the loop: armature-space pose matrices of the two
layouts differ by at most 3.8e-6, 6.6e-7 in the rotation part - float32 noise, the same as
at the keys themselves (with Blender's automatic handles on the angle: 1.0e-5 and 7.1e-6).
Because the handles are FREE, moving a wind key in the Graph Editor leaves its handles as
they are; set them to Auto Clamped (V) to let Blender smooth an edited curve. Linear keys
differ by the angle's straight line against the components' (slerp against nlerp). Curves
are grouped under the bone's name as Blender's own keying does. Keys go in with
``keyframe_points.add`` + ``foreach_set``; each curve gets a CYCLES modifier so the sway
loops forever, and the action is marked cyclic over one loop so exporters sample one
period. Blender's glTF exporter samples axis-angle bones every frame
(correct, larger); the command line's glTF writer (``blender/export``) writes quaternion keys
itself from the same keys.

Blender versions: 4.2/4.3 store F-curves on the action itself (legacy API). 4.4 introduced
slotted actions (slot -> layer -> keyframe strip -> channelbag -> F-curves) and 5.0 removed the
legacy ``action.fcurves``. The switch is made once, on ``bpy.app.version``, in
:func:`uses_slotted_actions`.

Cost: F-curve creation is the bottleneck and it is quadratic on every version. Each
``fcurves.new`` scans every existing curve for a duplicate (4.2 twice, walking a linked list),
and on 4.4+ regrows the channelbag's curve array by one and, with a group, re-walks all groups
and curves. Nothing in the Python API creates curves in bulk: ``fcurves.ensure`` and
``new_from_fcurve`` (which also refuses duplicates) take the same path, and so do keyframe
inserts. The scans are bound by memory latency, so all curves are created before any keys are
allocated (that alone made 2,000 bones 2.3x faster on 4.2). Keys, modifiers and handles are
linear: about 0.3 s per 32,000 curves. Whole write, 4 curves and 20 keys per bone, measured on
a 2-core machine that other jobs were loading (hence the spread), in seconds::

    bones    curves   Blender 4.2.23 (legacy)   Blender 5.0.1 (channelbag)
    2,000     8,000          0.6 - 1.4                  0.5 - 1.3
    8,000    32,000           78 - 135                   15 - 36

So 40,000 bones (160,000 curves) would take minutes on 5.0 and far longer on 4.2. The
axis-angle layout asks for a quarter of the curves: W-large (3,593 bones) writes its action
in 0.09-0.16 s instead of 0.7 s. Skipping
the per-bone groups (``group_curves=False``) makes creation about 3.5x cheaper on 5.0 and 2x
on 4.2, though still not linear; the tree builder groups small rigs only (see
``blender/build.py``), where the groups keep the Graph Editor navigable at no real cost.
"""

from __future__ import annotations

import math

import bpy
import numpy as np

from ..core.motion.sway_handles import angle_handles
from ..core.motion.sway_keys import (distinct_rows, hemisphere_continuous, key_frames,
                                     sway_axes_and_angles)

ROTATION_PATH = 'pose.bones["{}"].rotation_quaternion'
AXIS_ANGLE_PATH = 'pose.bones["{}"].rotation_axis_angle'
SCALE_PATH = 'pose.bones["{}"].scale'
ROTATIONS = ("AXIS_ANGLE", "QUATERNION")
SLOTTED_ACTIONS_VERSION = (4, 4, 0)


# --- Version switch ------------------------------------------------------------------------

def uses_slotted_actions() -> bool:
    """True where actions keep F-curves in slot channelbags (Blender 4.4 and later)."""
    return bpy.app.version >= SLOTTED_ACTIONS_VERSION


def action_slot(action, ob):
    """The slot of ``action`` that animates ``ob`` (4.4+), or None if it has none.

    Prefers the slot the object is assigned to, then one named after the object."""
    adt = ob.animation_data
    if adt is not None and adt.action == action and adt.action_slot is not None:
        return adt.action_slot
    identifier = "OB" + ob.name
    for slot in action.slots:
        if slot.identifier == identifier:
            return slot
    return None


def _channelbags(action, ob) -> list:
    """4.4+: the channelbags that hold ``ob``'s channels in ``action`` (one, in practice)."""
    slot = action_slot(action, ob)
    if slot is None:
        return []
    bags = (strip.channelbag(slot) for layer in action.layers for strip in layer.strips)
    return [bag for bag in bags if bag is not None]


def action_fcurves(action, ob) -> list:
    """Every F-curve of ``action`` that animates ``ob``, on any Blender version."""
    if not uses_slotted_actions():
        return list(action.fcurves)
    return [fcurve for bag in _channelbags(action, ob) for fcurve in bag.fcurves]


def action_groups(action, ob) -> list:
    """The channel groups of ``action`` that hold ``ob``'s curves, on any Blender version."""
    if not uses_slotted_actions():
        return list(action.groups)
    return [group for bag in _channelbags(action, ob) for group in bag.groups]


# --- Input checks --------------------------------------------------------------------------

def _checked_arrays(bone_names, times_seconds, quaternions, fps):
    """Validate shapes early, before anything in the file is touched."""
    times = np.asarray(times_seconds, dtype=np.float64)
    quats = np.asarray(quaternions, dtype=np.float64)
    if times.ndim != 1 or len(times) < 2:
        raise ValueError(f"times_seconds must be (K,) with K >= 2, got shape {times.shape}")
    if np.any(np.diff(times) <= 0):
        raise ValueError("times_seconds must be strictly increasing")
    expected = (len(bone_names), len(times), 4)
    if quats.shape != expected:
        raise ValueError(f"quaternions must have shape {expected}, got {quats.shape}")
    if not fps > 0:
        raise ValueError(f"fps must be positive, got {fps}")
    return times, quats


def _pose_bones(ob, bone_names):
    """The pose bones named ``bone_names``, in that order; a missing name is an error."""
    pose_bones = ob.pose.bones
    missing = [name for name in bone_names if name not in pose_bones]
    if missing:
        raise KeyError(f"{ob.name!r} has no pose bones {missing[:5]}"
                       f"{' ...' if len(missing) > 5 else ''}")
    return [pose_bones[name] for name in bone_names]


# --- Keys ----------------------------------------------------------------------------------

def _key_coordinates(frames: np.ndarray, values: np.ndarray) -> np.ndarray:
    """(B, C, K*2) float32: per bone and channel, the flat (frame, value) pairs
    ``keyframe_points.foreach_set("co", ...)`` wants (float32 matches the C layout, so the
    set is a copy rather than a per-item conversion). ``values`` is (B, K, C)."""
    B, K, C = values.shape
    co = np.empty((B, C, K, 2), dtype=np.float32)
    co[..., 0] = frames
    co[..., 1] = values.transpose(0, 2, 1)
    return co.reshape(B, C, K * 2)


def _enum_value(struct, prop: str, identifier: str) -> int:
    """The integer behind an RNA enum item, for foreach_set (looked up, not hard-coded)."""
    return struct.bl_rna.properties[prop].enum_items[identifier].value


class _KeyFill:
    """Per-curve constant arrays for the bulk keyframe fill, built once per write.
    ``handle_type``: AUTO_CLAMPED (Blender places the handles) or FREE (``fill`` is given
    them)."""

    def __init__(self, key_count: int, interpolation: str, handle_type: str = 'AUTO_CLAMPED'):
        self.count = key_count
        # add() gives new keys the user's preferred interpolation and handle type; when those
        # are what we want, setting them again is skipped (3 of 7 calls per curve: W-large
        # 37 -> 27 ms of CPU for 3,593 curves).
        edit = bpy.context.preferences.edit
        self.interpolation_preset = edit.keyframe_new_interpolation_type == interpolation
        self.handle_preset = edit.keyframe_new_handle_type == handle_type
        # Keyframe enums are C chars: uint8 matches, as in Blender's own FBX importer.
        self.interpolation = np.full(
            key_count, _enum_value(bpy.types.Keyframe, "interpolation", interpolation), np.uint8)
        self.handle = np.full(
            key_count, _enum_value(bpy.types.Keyframe, "handle_left_type", handle_type),
            np.uint8)

    def fill(self, fcurve, co: np.ndarray, handles=None) -> None:
        """Write one curve's keys and make it loop. ``handles``: (left, right) flat
        float32 (frame, value) pairs for FREE handles."""
        points = fcurve.keyframe_points
        points.add(self.count)
        points.foreach_set("co", co)
        # add() took the user's preferences for new keys; set ours where they differ.
        if not self.interpolation_preset:
            points.foreach_set("interpolation", self.interpolation)
        if not self.handle_preset:
            points.foreach_set("handle_left_type", self.handle)
            points.foreach_set("handle_right_type", self.handle)
        if handles is not None:
            points.foreach_set("handle_left", handles[0])
            points.foreach_set("handle_right", handles[1])
        # With a CYCLES modifier as the first modifier, Blender computes the auto handles of
        # the first and last key from their neighbours across the seam, so the loop point is
        # as smooth as the rest; update() then sorts the keys and settles every handle.
        fcurve.modifiers.new('CYCLES')
        fcurve.update()


# --- Handles of looping curves, from Blender -----------------------------------------------

def looping_curve_handles(frames, rows):
    """The handle heights (left, right), each (R, K), that Blender gives looping
    auto-clamped Bezier curves keyed with ``rows`` (R, K) at ``frames`` (the last key equal
    to the first; a CYCLES modifier, as the wind's curves have; Blender's default smoothing,
    Continuous Acceleration, whatever the preferences say). Blender's smoothing couples
    every key of a curve and wraps around a cyclic one, so Blender computes them: one scratch
    curve, refilled with each row in turn (four calls a row: pass distinct rows)."""
    rows = np.ascontiguousarray(rows, np.float32)
    K = rows.shape[1]
    co = np.empty((K, 2), np.float32)
    co[:, 0] = frames
    flat = co.ravel()
    left = np.empty((len(rows), 2 * K), np.float32)
    right = np.empty((len(rows), 2 * K), np.float32)
    keys = _KeyFill(K, 'BEZIER')   # its auto-clamped handle type and Bezier interpolation
    action = bpy.data.actions.new("TreeGen_scratch")
    try:
        fcurve = _scratch_curve(action)
        # Blender's defaults, whatever the preferences gave the new curve and keys.
        fcurve.auto_smoothing = 'CONT_ACCEL'
        points = fcurve.keyframe_points
        points.add(K)
        points.foreach_set("interpolation", keys.interpolation)
        points.foreach_set("handle_left_type", keys.handle)
        points.foreach_set("handle_right_type", keys.handle)
        fcurve.modifiers.new('CYCLES')
        for r, values in enumerate(rows):
            co[:, 1] = values
            points.foreach_set("co", flat)
            fcurve.update()
            points.foreach_get("handle_left", left[r])
            points.foreach_get("handle_right", right[r])
    finally:
        bpy.data.actions.remove(action)
    return left[:, 1::2].astype(np.float64), right[:, 1::2].astype(np.float64)


def _scratch_curve(action):
    """One F-curve in ``action``, on any Blender version."""
    if not uses_slotted_actions():
        return action.fcurves.new("location", index=0)
    slot = action.slots.new(id_type='OBJECT', name="scratch")
    strip = action.layers.new("Layer").strips.new(type='KEYFRAME')
    return strip.channelbag(slot, ensure=True).fcurves.new("location", index=0)


def _rate_handles(frames, angles, rates, fps):
    """FREE handles (left, right) as flat float32 (frame, value) pairs per bone for angle
    curves whose slope at every key is known: ``rates`` (B, K) radians per second (the
    layered wind's, core/motion/layered_wind.py). A third of the way to the neighbouring
    keys, as Blender's own handles, at the heights the slope gives: each segment is then the
    cubic Hermite through both keys and their slopes (the frame is linear in the Bezier
    parameter). Across the seam the first and the last key are one key."""
    frames = np.asarray(frames, np.float64)
    gap = np.diff(frames) / 3.0
    before = np.concatenate([gap[-1:], gap])
    after = np.concatenate([gap, gap[:1]])
    slope = np.asarray(rates, np.float64) / fps          # radians per frame
    B, K = angles.shape
    left = np.empty((B, K, 2), np.float32)
    right = np.empty((B, K, 2), np.float32)
    left[..., 0] = frames - before
    left[..., 1] = angles - slope * before
    right[..., 0] = frames + after
    right[..., 1] = angles + slope * after
    return left.reshape(B, 2 * K), right.reshape(B, 2 * K)


def _angle_handles(frames, quats, axes, angles):
    """The angle curves' FREE handles (core/motion/sway_handles.py) as flat float32
    (frame, value) pairs per bone, (left, right). The quaternion layout's curves are w and
    the axis times s (the vector part's length along the axis), whose handles are the axis
    times s's handles. Bones that sway alike (the same angle keys: every bone of one
    iteration) share their handles, so the fit runs once per distinct sway."""
    first, inverse = distinct_rows(angles)
    q = hemisphere_continuous(quats[first])
    w, s = q[..., 0], np.einsum("bki,bi->bk", q[..., 1:], axes[first])
    left, right = looping_curve_handles(frames, np.concatenate([w, s]))   # one scratch curve
    n = len(first)
    left, right = angle_handles(frames, angles[first], w, s,
                                              (left[:n], right[:n]), (left[n:], right[n:]))
    return tuple(h.astype(np.float32).reshape(len(h), -1)[inverse] for h in (left, right))


# --- Curve containers, per version ---------------------------------------------------------

def _clear_legacy(action) -> None:
    """Empty a 4.2/4.3 action: curves, then the groups that clear() leaves behind."""
    action.fcurves.clear()
    for group in list(action.groups):
        action.groups.remove(group)


def _legacy_curve_factory(action, ob, group_curves, channels):
    """4.2/4.3: F-curves live on the action; ``action_group`` files them under the bone.
    ``channels``: (path template, indices) of the curves each bone gets."""
    _clear_legacy(action)
    action.id_root = 'OBJECT'
    template, indices = channels

    def new_curves(bone_name):
        path = template.format(bone_name)
        if not group_curves:
            return [action.fcurves.new(path, index=i) for i in indices]
        return [action.fcurves.new(path, index=i, action_group=bone_name) for i in indices]

    return new_curves, None


def _reset_slotted(action, ob):
    """Empty a 4.4+ action down to one slot for ``ob`` and return that slot.

    The slot is reused when there is one, so its handle (which NLA strips and other
    references store) survives a regenerate; any other slot and all layers are removed."""
    slot = action_slot(action, ob)
    for layer in list(action.layers):
        action.layers.remove(layer)
    for other in [s for s in action.slots if s != slot]:
        action.slots.remove(other)
    if slot is None:
        slot = action.slots.new(id_type='OBJECT', name=ob.name)
    return slot


def _slotted_curve_factory(action, ob, group_curves, channels):
    """4.4+: F-curves live in the channelbag of the object's slot on a keyframe strip."""
    slot = _reset_slotted(action, ob)
    strip = action.layers.new("Layer").strips.new(type='KEYFRAME')
    bag = strip.channelbag(slot, ensure=True)
    template, indices = channels

    def new_curves(bone_name):
        path = template.format(bone_name)
        if not group_curves:
            return [bag.fcurves.new(path, index=i) for i in indices]
        # groups.new + FCurve.group works from 4.4 on; fcurves.new(group_name=) only from 5.0.
        # It costs the same on 5.0, and one path for all slotted versions is one path tested.
        group = bag.groups.new(bone_name)
        curves = [bag.fcurves.new(path, index=i) for i in indices]
        for fcurve in curves:
            fcurve.group = group
        return curves

    return new_curves, slot


def _assign(ob, action, slot) -> None:
    """Make ``action`` (and on 4.4+ its slot) the object's active animation."""
    adt = ob.animation_data or ob.animation_data_create()
    adt.action = action
    if slot is not None:
        adt.action_slot = slot


def _set_loop_range(action, frame_first: float, frame_last: float) -> None:
    """Mark the action as one cycle from the first key to the closing key."""
    action.use_frame_range = True
    # Setting the start clamps the end up to it, so set the start first.
    action.frame_start = frame_first
    action.frame_end = frame_last
    action.use_cyclic = True


# --- Entry point ---------------------------------------------------------------------------

def write_wind_action(arm_obj, bone_names, times_seconds, quaternions, *, fps,
                      frame_start=1, name="Tree_Wind", action=None,
                      interpolation='BEZIER', group_curves=True, rotation='QUATERNION',
                      axes=None, rates=None) -> bpy.types.Action:
    """Write looping rotation keys for ``bone_names`` into an action on ``arm_obj``.

    ``times_seconds`` (K,) run 0..period; ``quaternions`` (B, K, 4) are (w, x, y, z) pose-bone
    rotations, the last key equal to the first. Keys land at ``frame_start + t * fps``.

    ``rotation`` picks the layout (see the module docstring): ``'QUATERNION'``, four curves
    per bone, or ``'AXIS_ANGLE'``, one angle curve per bone about a constant axis (the
    rotations of each bone must turn about one axis; ``axes`` (B, 3) may name it, see
    :func:`sway_axes_and_angles`). The named pose bones are switched to that rotation mode.

    With ``action`` given, that action is emptied and refilled (it keeps its name and any
    references to it); otherwise a new action called ``name`` is made. ``interpolation`` is a
    Keyframe interpolation identifier: BEZIER (a smooth sway, seamless at the loop point:
    auto-clamped cyclic handles on the quaternion curves, and on the angle curves FREE
    handles that turn the bones as those would) or LINEAR (straight segments between keys,
    as sampled). ``rates`` (B, K), with ``'AXIS_ANGLE'`` and BEZIER: the exact slope of each
    bone's angle at each key in radians per second; the FREE handles are then placed from
    it directly (:func:`_rate_handles`) instead of fitted to Blender's quaternion curves.
    Returns the action."""
    if rotation not in ROTATIONS:
        raise ValueError(f"rotation must be one of {ROTATIONS}, got {rotation!r}")
    times, quats = _checked_arrays(bone_names, times_seconds, quaternions, fps)
    pose_bones = _pose_bones(arm_obj, bone_names)
    frames = key_frames(times, fps, frame_start)
    handles = None
    if rotation == 'AXIS_ANGLE':
        bone_axes, angles = sway_axes_and_angles(quats, axes)
        co = _key_coordinates(frames, angles[..., None])
        channels = (AXIS_ANGLE_PATH, (0,))
        if interpolation == 'BEZIER' and rates is not None:
            handles = _rate_handles(frames, angles, rates, fps)
        elif interpolation == 'BEZIER':
            handles = _angle_handles(frames, quats, bone_axes, angles)
    else:
        co = _key_coordinates(frames, hemisphere_continuous(quats))
        channels = (ROTATION_PATH, (0, 1, 2, 3))

    if action is None:
        action = bpy.data.actions.new(name)
    factory = _slotted_curve_factory if uses_slotted_actions() else _legacy_curve_factory
    new_curves, slot = factory(action, arm_obj, group_curves, channels)

    # All curves first, keys second: creating a curve scans every existing one, and with
    # key arrays allocated in between, those scans miss the cache (4.2: 2.3x slower at
    # 2,000 bones).
    curves = [new_curves(bone_name) for bone_name in bone_names]
    keys = _KeyFill(len(times), interpolation, 'AUTO_CLAMPED' if handles is None else 'FREE')
    for b, bone_curves in enumerate(curves):
        for i, fcurve in enumerate(bone_curves):
            keys.fill(fcurve, co[b, i], None if handles is None else (handles[0][b],
                                                                      handles[1][b]))

    for b, pose_bone in enumerate(pose_bones):
        pose_bone.rotation_mode = rotation
        if rotation == 'AXIS_ANGLE':
            # The axis is the bone's own (not animated); the angle curve overrides [0].
            pose_bone.rotation_axis_angle = (float(angles[b, 0]), *bone_axes[b].tolist())
    _set_loop_range(action, float(frames[0]), float(frames[-1]))
    _assign(arm_obj, action, slot)
    return action


# --- Reading the angle layout back (the command line's glTF writer) -------------------------

class AngleKeys:
    """The keys of an axis-angle wind action as Blender plays them, per bone: ``bones`` (B,)
    names, ``frames`` (K,) key frames (the same for every bone), ``axes`` (B, 3) the pose
    bones' constant axes, ``angles`` (B, K) radians, ``slope_in`` / ``slope_out`` (B, K) the
    angle's slope (radians per frame) arriving at and leaving each key, from the Bezier
    handles (LINEAR: the neighbouring chords), and ``interpolation`` ('BEZIER' or
    'LINEAR')."""

    def __init__(self, bones, frames, axes, angles, slope_in, slope_out, interpolation):
        self.bones, self.frames, self.axes = bones, frames, axes
        self.angles, self.slope_in, self.slope_out = angles, slope_in, slope_out
        self.interpolation = interpolation


def _curve_array(points, prop: str, count: int) -> np.ndarray:
    out = np.empty(2 * count, np.float32)
    points.foreach_get(prop, out)
    return out.reshape(count, 2).astype(np.float64)


def _keys(points, count: int) -> tuple[np.ndarray, np.ndarray]:
    """A curve's keyframe (frame, value) pairs (count, 2) and interpolation codes."""
    interp = np.empty(count, np.uint8)
    points.foreach_get("interpolation", interp)
    return _curve_array(points, "co", count), interp


def read_angle_keys(arm_ob):
    """The active action's keys when it is exactly the axis-angle layout
    :func:`write_wind_action` writes (one ``rotation_axis_angle[0]`` curve per bone, pose
    bones in AXIS_ANGLE mode, the same key frames on every curve, one interpolation, at most
    a CYCLES modifier, the action's frame range from the first to the last key, no NLA
    tracks and no drivers); else None - a rig the user changed, for instance by keying
    other channels on top."""
    adt = arm_ob.animation_data
    action = adt.action if adt is not None else None
    if action is None or len(adt.nla_tracks) or len(adt.drivers):
        return None
    return angle_keys_of(action, arm_ob)


def angle_keys_of(action, arm_ob):
    """The keys of ``action`` (active or not) when it is exactly the axis-angle layout
    :func:`write_wind_action` writes; else None (see :func:`read_angle_keys`)."""
    prefix, suffix = 'pose.bones["', '"].rotation_axis_angle'
    pose_bones = arm_ob.pose.bones
    names, rows = [], []
    modes = {_enum_value(bpy.types.Keyframe, "interpolation", m): m
             for m in ('BEZIER', 'LINEAR')}
    frames = kinds = None
    for fcurve in action_fcurves(action, arm_ob):
        path = fcurve.data_path
        if (fcurve.array_index != 0 or not path.startswith(prefix)
                or not path.endswith(suffix) or fcurve.mute):
            return None
        name = path[len(prefix):-len(suffix)]
        bone = pose_bones.get(name)
        if bone is None or bone.rotation_mode != 'AXIS_ANGLE':
            return None
        if any(m.type != 'CYCLES' or m.mute for m in fcurve.modifiers) or len(fcurve.modifiers) > 1:
            return None
        points = fcurve.keyframe_points
        count = len(points)
        co, interp = _keys(points, count)
        if frames is None:
            frames, kinds = co[:, 0], set(interp[:-1].tolist()) if count > 1 else set()
            if count < 2 or len(kinds) != 1 or not kinds <= set(modes):
                return None
        elif (count != len(frames) or not np.array_equal(co[:, 0], frames)
              or set(interp[:-1].tolist()) != kinds):
            return None
        names.append(name)
        rows.append((co[:, 1], _curve_array(points, "handle_left", count),
                     _curve_array(points, "handle_right", count)))
    if not names or len(set(names)) != len(names):
        return None
    if action.use_frame_range and not (
            math.isclose(action.frame_start, frames[0], abs_tol=1e-3)
            and math.isclose(action.frame_end, frames[-1], abs_tol=1e-3)):
        return None
    interpolation = modes[next(iter(kinds))]
    angles = np.array([r[0] for r in rows])
    if interpolation == 'BEZIER':
        left = np.array([r[1] for r in rows])
        right = np.array([r[2] for r in rows])
        with np.errstate(divide="ignore", invalid="ignore"):
            slope_in = (angles - left[..., 1]) / (frames - left[..., 0])
            slope_out = (right[..., 1] - angles) / (right[..., 0] - frames)
        slope_in, slope_out = np.nan_to_num(slope_in), np.nan_to_num(slope_out)
    else:
        chord = np.diff(angles, axis=1) / np.diff(frames)
        slope_in = np.concatenate([chord[:, :1], chord], axis=1)
        slope_out = np.concatenate([chord, chord[:, -1:]], axis=1)
    axis_angle = np.empty(4 * len(pose_bones), np.float32)
    pose_bones.foreach_get("rotation_axis_angle", axis_angle)
    index = {b.name: i for i, b in enumerate(pose_bones)}
    axes = axis_angle.reshape(-1, 4)[[index[n] for n in names], 1:].astype(np.float64)
    norms = np.linalg.norm(axes, axis=1, keepdims=True)
    if not np.all(norms > 0):
        return None
    return AngleKeys(names, frames, axes / norms, angles, slope_in, slope_out, interpolation)


# --- The Grow clip: uniform scale keys --------------------------------------------------------

def write_scale_action(arm_obj, bone_names, times_seconds, scales, *, fps, frame_start=1,
                       name="Tree_Grow", action=None, group_curves=True):
    """Write uniform pose-bone scale keys ``scales`` (B, K) at ``times_seconds`` (K,) into
    an action on ``arm_obj``: three LINEAR curves per bone (scale x, y, z keyed alike; glTF
    plays LINEAR scale keys the same way), no cycle - growth plays once. The action's
    frame range is the keys'. Refills ``action`` when given, like
    :func:`write_wind_action`. Returns the action."""
    times = np.asarray(times_seconds, dtype=np.float64)
    values = np.asarray(scales, dtype=np.float64)
    if times.ndim != 1 or len(times) < 2 or np.any(np.diff(times) <= 0):
        raise ValueError("times_seconds must be (K,) strictly increasing with K >= 2")
    if values.shape != (len(bone_names), len(times)):
        raise ValueError(f"scales must have shape {(len(bone_names), len(times))}, "
                         f"got {values.shape}")
    if not np.all(np.isfinite(values)) or not np.all(values > 0):
        raise ValueError("scales must be finite and positive")
    if not fps > 0:
        raise ValueError(f"fps must be positive, got {fps}")
    _pose_bones(arm_obj, bone_names)
    frames = key_frames(times, fps, frame_start)
    co = _key_coordinates(frames, np.repeat(values[..., None], 3, axis=-1))
    if action is None:
        action = bpy.data.actions.new(name)
    factory = _slotted_curve_factory if uses_slotted_actions() else _legacy_curve_factory
    new_curves, slot = factory(action, arm_obj, group_curves, (SCALE_PATH, (0, 1, 2)))
    curves = [new_curves(bone_name) for bone_name in bone_names]
    keys = _KeyFill(len(times), 'LINEAR')
    for b, bone_curves in enumerate(curves):
        for i, fcurve in enumerate(bone_curves):
            points = fcurve.keyframe_points
            points.add(keys.count)
            points.foreach_set("co", co[b, i])
            if not keys.interpolation_preset:
                points.foreach_set("interpolation", keys.interpolation)
            fcurve.update()
    action.use_frame_range = True
    action.frame_start = float(frames[0])
    action.frame_end = float(frames[-1])
    action.use_cyclic = False
    _assign(arm_obj, action, slot)
    return action


class ScaleKeys:
    """The keys of a Grow action: ``bones`` (B,) names, ``frames`` (K,), ``scales`` (B, K)
    uniform scale, LINEAR."""

    def __init__(self, bones, frames, scales):
        self.bones, self.frames, self.scales = bones, frames, scales


def scale_keys_of(action, arm_ob):
    """The keys of ``action`` when it is exactly the layout :func:`write_scale_action`
    writes (three LINEAR scale curves per bone keyed alike at the same frames on every
    bone, no modifiers); else None."""
    prefix, suffix = 'pose.bones["', '"].scale'
    linear = _enum_value(bpy.types.Keyframe, "interpolation", 'LINEAR')
    per_bone, frames = {}, None
    for fcurve in action_fcurves(action, arm_ob):
        path = fcurve.data_path
        if (not path.startswith(prefix) or not path.endswith(suffix) or fcurve.mute
                or len(fcurve.modifiers) or fcurve.array_index not in (0, 1, 2)):
            return None
        name = path[len(prefix):-len(suffix)]
        if name not in arm_ob.pose.bones:
            return None
        points = fcurve.keyframe_points
        count = len(points)
        co, interp = _keys(points, count)
        if count < 2 or np.any(interp[:-1] != linear):
            return None
        if frames is None:
            frames = co[:, 0]
        elif not np.array_equal(co[:, 0], frames):
            return None
        per_bone.setdefault(name, {})[fcurve.array_index] = co[:, 1]
    if not per_bone:
        return None
    names, rows = [], []
    for name, channels in per_bone.items():
        if len(channels) != 3 or not (np.array_equal(channels[0], channels[1])
                                      and np.array_equal(channels[0], channels[2])):
            return None
        names.append(name)
        rows.append(channels[0])
    return ScaleKeys(names, frames, np.array(rows))
