"""Every clip of a tree in its USD file, not only the one Blender's exporter writes.

Blender's USD exporter writes one ``SkelAnimation`` per armature: its active action,
sampled every frame. A tree with several clips (``animation_clips``) gets the others here,
after the export, in the same file:

- one ``SkelAnimation`` prim per clip under the tree's ``Skeleton``, named after the clip
  (``Calm``, ``Breeze``, ``Storm``, ``Grow``: ``clip_list.export_names``, the glTF
  animation names); the prim Blender wrote for the default (first) clip is renamed so;
- each holds the skeleton's joints, in its order, and a time sample a frame from its own
  first to its closing key (time code = frame, as Blender writes the default one):
  rotations every frame, translations (and a wind clip's scales) once, as Blender's writes
  a value that does not change;
- a variant set ``clip`` on the stage's default prim (``/root``) binds them: variant
  ``Storm`` sets every tree's ``skel:animationSource`` to its ``Storm`` prim, and the
  selection is the default clip. A variant set is USD's way of offering alternatives: a
  pipeline that references the file picks a clip with ``variants = {string clip = "Storm"}``
  on its reference (or ``GetVariantSet("clip").SetVariantSelection``), without editing
  the file; the binding lives only in the variants, since a plain opinion in the file
  would be stronger than any variant's.

The poses are Blender's: each bone's F-curves are evaluated by Blender at every frame
(``FCurve.evaluate``, the same Bezier evaluation playback uses) and composed with the
bone's rest transform relative to its parent as Blender's exporter does
(``USDArmatureWriter``: the pose matrix relative to the parent's), then split into
translation, rotation and scale by ``UsdSkel.DecomposeTransforms``, the function
Blender's ``UsdSkelAnimation::SetTransforms`` uses. A channel a clip does not key is at
rest (angle 0, scale 1), as in Blender when that clip plays (``blender/clip_tracks.py``).

The USD library is Blender's own Python module (``pxr``, beside the bpy module's bundled
Python), which shares the USD libraries the exporter ran with: Pixar's usd-core (another
build of the same libraries) is never loaded into a Blender process. The bpy 4.2 module
ships no ``pxr`` (4.5 and later do), so there a tree with several clips cannot be
exported to USD: :func:`usd_module` raises :class:`UsdClipsUnsupported` saying so before
anything is written."""

from __future__ import annotations

import glob
import os
import re
import sys

import bpy
import numpy as np

from ...core.clip_list import export_names
from .. import clip_tracks
from ..animation import action_fcurves

VARIANT_SET = "clip"
CHANNEL = re.compile(r'^pose\.bones\["(.+)"\]\.(rotation_axis_angle|scale)$')


class UsdClipsUnsupported(RuntimeError):
    """This Blender cannot write a tree's other clips into its USD file."""


def trees_with_clips(scene=None) -> list:
    """``[(armature object, [(export name, action), ...])]`` of every armature in the
    scene that has more than one of TreeGen's clips, the default (active) clip first; the
    trees of a grove each have their own."""
    scene = scene or bpy.context.scene
    out = []
    for ob in sorted(scene.objects, key=lambda o: o.name):
        if ob.type != 'ARMATURE':
            continue
        names = clip_tracks.clip_names(ob)
        if len(names) < 2:
            continue
        actions = clip_tracks.clip_actions(ob)
        active = clip_tracks.active_clip(ob)
        if active != names[0]:
            # The exporter writes the active action: it must be the clip we call default.
            names.remove(active)
            names.insert(0, active)
        out.append((ob, list(zip(export_names(names), (actions[n] for n in names)))))
    return out


def _bundled_site_packages() -> str | None:
    """The site-packages of the Python bundled with this Blender that holds its ``pxr``
    (``<version>/python/lib/python3.X/site-packages``), or None when it has none."""
    local = bpy.utils.resource_path('LOCAL')
    for pattern in ("python/lib/python3*/site-packages", "python/lib/site-packages"):
        for folder in sorted(glob.glob(os.path.join(local, pattern))):
            if os.path.isfile(os.path.join(folder, "pxr", "__init__.py")):
                return folder
    return None


def usd_module():
    """Blender's own ``pxr`` package (its Sdf, Usd, UsdSkel and Vt loaded). Raises
    UsdClipsUnsupported when this Blender has none (the bpy 4.2 module), or when another
    ``pxr`` (Pixar's usd-core, say) is already loaded in this process: two builds of the
    USD libraries in one process do not share their registries."""
    site = _bundled_site_packages()
    if site is None:
        raise UsdClipsUnsupported(
            f"Blender {bpy.app.version_string} has no USD Python module (pxr), which "
            "TreeGen needs to write every clip into a USD file (Blender 4.5 and later "
            "have it); export USD with one clip (--set animation_clips=<one clip>), or "
            "take the clips from the glb or fbx")
    loaded = sys.modules.get("pxr")
    if loaded is None:
        sys.path.insert(0, site)
        try:
            import pxr
            from pxr import Sdf, Tf, Usd, UsdSkel, Vt  # noqa: F401  (loaded while on the path)
        finally:
            sys.path.remove(site)
        loaded = pxr
    where = os.path.realpath(os.path.dirname(os.path.dirname(loaded.__file__)))
    if where != os.path.realpath(site):
        raise UsdClipsUnsupported(
            f"another USD library is loaded in this process ({loaded.__file__}); TreeGen "
            f"writes the clips with Blender's own ({site}), which cannot load beside it")
    return loaded


# --- The poses: Blender's F-curves, Blender's pose composition ------------------------------

def _clip_frames(action) -> np.ndarray:
    """Every frame of the clip, its first key to its closing key (a wind clip's last key
    equals its first, so the samples loop as the default clip's do)."""
    first, last = (int(round(f)) for f in action.frame_range)
    return np.arange(first, last + 1)


def _rest_relative(bones) -> np.ndarray:
    """(B, 4, 4) each bone's rest matrix relative to its parent's (the armature's, for a
    root), in Blender's column-vector convention."""
    out = np.empty((len(bones), 4, 4))
    for i, bone in enumerate(bones):
        rest = np.array(bone.matrix_local, np.float64)
        if bone.parent is not None:
            rest = np.linalg.inv(np.array(bone.parent.matrix_local, np.float64)) @ rest
        out[i] = rest
    return out


def _sampled_channels(arm_ob, action, bones, frames):
    """The clip's channels at ``frames``: axis-angle (F, B, 4) and scale (F, B, 3), Blender
    evaluating each F-curve; unkeyed channels at rest (angle 0 about the bone's current
    axis, scale 1). A channel TreeGen's clips never key (location, say) is refused rather
    than left out."""
    index = {bone.name: i for i, bone in enumerate(bones)}
    pose_bones = arm_ob.pose.bones
    axis_angle = np.zeros((len(frames), len(bones), 4))
    for i, bone in enumerate(bones):
        pose_bone = pose_bones[bone.name]
        axis_angle[:, i, 1:] = tuple(pose_bone.rotation_axis_angle)[1:]
    scale = np.ones((len(frames), len(bones), 3))
    for fcurve in action_fcurves(action, arm_ob):
        if fcurve.mute:
            continue
        match = CHANNEL.match(fcurve.data_path)
        if match is None or match.group(1) not in pose_bones:
            raise ValueError(f"action {action.name!r} keys {fcurve.data_path}"
                             f"[{fcurve.array_index}], which TreeGen cannot write to USD "
                             "(its clips key bone rotation angles and scales only)")
        name, channel = match.groups()
        if name not in index:                # not a deform bone: not a joint
            continue
        if channel == "rotation_axis_angle" and pose_bones[name].rotation_mode != 'AXIS_ANGLE':
            raise ValueError(f"action {action.name!r} keys {name}'s axis-angle rotation, "
                             f"but the bone turns in {pose_bones[name].rotation_mode} mode")
        values = np.array([fcurve.evaluate(float(f)) for f in frames])
        if channel == "scale":
            scale[:, index[name], fcurve.array_index] = values
        else:
            axis_angle[:, index[name], fcurve.array_index] = values
    return axis_angle, scale


def _rotation_matrices(axis_angle: np.ndarray) -> np.ndarray:
    """(..., 3, 3) from (..., 4) (angle, axis), the axis normalised (a zero axis: no
    turn), as Blender's axis_angle_to_mat3."""
    angle = axis_angle[..., 0]
    axis = axis_angle[..., 1:]
    norm = np.linalg.norm(axis, axis=-1, keepdims=True)
    axis = np.divide(axis, norm, out=np.zeros_like(axis), where=norm > 0)
    angle = np.where(norm[..., 0] > 0, angle, 0.0)
    x, y, z = np.moveaxis(axis, -1, 0)
    c, s = np.cos(angle), np.sin(angle)
    t = 1.0 - c
    return np.stack([np.stack([t * x * x + c, t * x * y - s * z, t * x * z + s * y], -1),
                     np.stack([t * x * y + s * z, t * y * y + c, t * y * z - s * x], -1),
                     np.stack([t * x * z - s * y, t * y * z + s * x, t * z * z + c], -1)],
                    -2)


def joint_local_transforms(arm_ob, action, bones, frames):
    """Each joint's transform relative to its parent joint at each frame, as Blender's
    exporter computes it from the pose - the rest relative to the parent, times the pose
    basis (rotation, then scale; TreeGen's bones are never translated) - in two parts:
    (F, B, 4, 4) the rest times the rotation, in USD's row-vector layout (Blender's matrix
    transposed), and (F, B, 3) the scales. Split so that a bone at Grow's 1/10,000 scale
    stays exact: the whole matrix is too near singular for UsdSkel to decompose (Blender's
    own export of a Grow clip drops those frames, warning so)."""
    axis_angle, scale = _sampled_channels(arm_ob, action, bones, frames)
    turn = np.zeros(axis_angle.shape[:2] + (4, 4))
    turn[..., :3, :3] = _rotation_matrices(axis_angle)
    turn[..., 3, 3] = 1.0
    local = _rest_relative(bones)[None] @ turn
    return np.swapaxes(local, -1, -2), scale


# --- The file -------------------------------------------------------------------------------

def _skeletons(stage, pxr, trees) -> list:
    """``[(Skeleton prim, armature object, clips)]``: each tree's skeleton, found by its
    SkelRoot, the prim Blender names after the armature object."""
    Tf, UsdSkel = pxr.Tf, pxr.UsdSkel
    by_root = {Tf.MakeValidIdentifier(ob.name): (ob, clips) for ob, clips in trees}
    found = {}
    for prim in stage.Traverse():
        if prim.IsA(UsdSkel.Skeleton):
            root = UsdSkel.Root.Find(prim)
            name = root.GetPrim().GetName() if root else None
            if name in by_root:
                if name in found:
                    raise RuntimeError(f"two USD skeletons under the SkelRoot {name!r}")
                found[name] = prim
    missing = sorted(set(by_root) - set(found))
    if missing:
        raise RuntimeError(f"the USD exporter wrote no skeleton for {', '.join(missing)}")
    return [(found[name], *by_root[name]) for name in sorted(by_root)]


def _joint_bones(skel, arm_ob, pxr) -> list:
    """The armature's bones in the order of the skeleton's joints (a joint path's last
    element is its bone's name, as Blender makes it valid)."""
    Tf = pxr.Tf
    by_name = {Tf.MakeValidIdentifier(b.name): b for b in arm_ob.data.bones}
    bones = []
    for joint in skel.GetJointsAttr().Get():
        bone = by_name.get(str(joint).rsplit("/", 1)[-1])
        if bone is None:
            raise RuntimeError(f"USD joint {joint} is no bone of {arm_ob.name!r}")
        bones.append(bone)
    return bones


def _author_animation(stage, pxr, path, joints, turns, scales, frames) -> None:
    """A SkelAnimation at ``path``: ``joints``, and translations and rotations decomposed
    from ``turns`` (F, B, 4, 4) with ``scales`` (F, B, 3) - the first frame's as the
    default value, and a time sample a frame when the attribute changes over the clip."""
    UsdSkel, Vt, Usd = pxr.UsdSkel, pxr.Vt, pxr.Usd
    anim = UsdSkel.Animation.Define(stage, path)
    anim.CreateJointsAttr().Set(joints)
    parts = [UsdSkel.DecomposeTransforms(Vt.Matrix4dArray.FromNumpy(np.ascontiguousarray(m)))
             for m in turns]
    half = [Vt.Vec3hArray.FromNumpy(np.ascontiguousarray(s, np.float16)) for s in scales]
    columns = ([p[0] for p in parts], [p[1] for p in parts], half)
    attrs = (anim.CreateTranslationsAttr(), anim.CreateRotationsAttr(),
             anim.CreateScalesAttr())
    for attr, values in zip(attrs, columns):
        attr.Set(values[0], Usd.TimeCode.Default())
        first = np.array(values[0])
        if all(np.array_equal(np.array(v), first) for v in values[1:]):
            continue
        for frame, value in zip(frames, values):
            attr.Set(value, Usd.TimeCode(float(frame)))


def _bind_by_variants(stage, pxr, bindings, default: str) -> None:
    """The variant set ``clip`` on the default prim: each variant points every skeleton's
    ``skel:animationSource`` at its prim of that clip; the exporter's own binding is
    removed (a plain opinion would win over every variant)."""
    Sdf, UsdSkel = pxr.Sdf, pxr.UsdSkel
    layer = stage.GetRootLayer()
    for skel_path in bindings:
        spec = layer.GetPrimAtPath(skel_path)
        rel = spec.relationships.get("skel:animationSource") if spec else None
        if rel is not None:
            spec.RemoveProperty(rel)
    owner = stage.GetDefaultPrim()
    if not owner:
        raise RuntimeError("the USD file has no default prim to hold the clip variants")
    titles = list(next(iter(bindings.values())))
    variants = owner.GetVariantSets().AddVariantSet(VARIANT_SET)
    for title in titles:
        variants.AddVariant(title)
        variants.SetVariantSelection(title)
        with variants.GetVariantEditContext():
            for skel_path, anims in bindings.items():
                prim = stage.GetPrimAtPath(skel_path)
                UsdSkel.BindingAPI(prim).CreateAnimationSourceRel().SetTargets(
                    [Sdf.Path(anims[title])])
    variants.SetVariantSelection(default)


def add_clips(path, trees) -> None:
    """Write every clip of ``trees`` (:func:`trees_with_clips`) into the USD file at
    ``path``, which Blender's exporter has just written with each tree's default clip."""
    pxr = usd_module()
    Usd, UsdSkel = pxr.Usd, pxr.UsdSkel
    stage = Usd.Stage.Open(str(path))
    layer = stage.GetRootLayer()
    bindings = {}
    titles = None
    for skel_prim, arm_ob, clips in _skeletons(stage, pxr, trees):
        names = [title for title, _ in clips]
        if titles is not None and names != titles:
            raise RuntimeError(f"the trees of one USD file have different clips: "
                               f"{', '.join(titles)} and {', '.join(names)}")
        titles = names
        skel = UsdSkel.Skeleton(skel_prim)
        bound = UsdSkel.BindingAPI(skel_prim).GetAnimationSourceRel().GetTargets()
        if len(bound) != 1:
            raise RuntimeError(f"{skel_prim.GetPath()} has no animation from the exporter")
        # Blender named the default clip's prim after its action: name it after the clip.
        exported = layer.GetPrimAtPath(bound[0])
        default_path = skel_prim.GetPath().AppendChild(names[0])
        if exported.path != default_path:
            exported.name = names[0]
        joints = skel.GetJointsAttr().Get()
        bones = _joint_bones(skel, arm_ob, pxr)
        anims = {names[0]: default_path}
        for title, action in clips[1:]:
            frames = _clip_frames(action)
            turns, scales = joint_local_transforms(arm_ob, action, bones, frames)
            anims[title] = skel_prim.GetPath().AppendChild(title)
            _author_animation(stage, pxr, anims[title], joints, turns, scales, frames)
        bindings[skel_prim.GetPath()] = anims
    _bind_by_variants(stage, pxr, bindings, titles[0])
    if not layer.Save():
        raise RuntimeError(f"USD could not save {path}")
