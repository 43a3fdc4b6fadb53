"""USD through the command (Blender's own exporter), read back with Pixar's library
(usd-core, a test dependency): the skeleton's joints are the bones, every vertex of every
mesh (levels of detail and impostor included) is bound to it, the wind is a SkelAnimation
that loops and matches Blender's pose at several frames, the materials are
UsdPreviewSurface reading textures that resolve; the three encodings, and the records."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tests.helpers.cli import SMALL, blender_child, child_result, env, treegen
from treegen_addon.core import TreeGrowthProperties

SEED = 4
TREE = ["--seed", SEED, "--lod", "1", "--set", "impostor=true", "--set",
        "impostor_resolution=64", *SMALL]
FRAMES = (0, 7, 19, 30, 48)       # 48: the closing key of the 2 s loop at 24 fps

# Run without bpy: Pixar's USD libraries are not loaded next to Blender's own.
READ_USD = r'''
    import json, sys
    from pxr import Usd, UsdGeom, UsdShade, UsdSkel
    stage = Usd.Stage.Open(sys.argv[1])
    (skel_prim,) = [p for p in stage.Traverse() if p.IsA(UsdSkel.Skeleton)]
    skel = UsdSkel.Skeleton(skel_prim)
    cache = UsdSkel.Cache()
    cache.Populate(UsdSkel.Root.Find(skel_prim), Usd.TraverseInstanceProxies())
    query = cache.GetSkelQuery(skel)
    anim = query.GetAnimQuery()
    out = {"up": UsdGeom.GetStageUpAxis(stage), "meters": UsdGeom.GetStageMetersPerUnit(stage),
           "fps": stage.GetTimeCodesPerSecond(), "joints": list(skel.GetJointsAttr().Get()),
           "anim_times": [float(t) for t in anim.GetJointTransformTimeSamples()],
           "meshes": {}, "surfaces": {}, "textures": []}
    for prim in stage.Traverse():
        if prim.IsA(UsdGeom.Mesh):
            binding = UsdSkel.BindingAPI(prim)
            idx, w = binding.GetJointIndicesPrimvar(), binding.GetJointWeightsPrimvar()
            points = len(UsdGeom.Mesh(prim).GetPointsAttr().Get())
            n = idx.GetElementSize()
            weights = list(w.Get())
            out["meshes"][prim.GetName()] = {
                "points": points, "interpolation": idx.GetInterpolation(),
                "indices": list(idx.Get()), "element": n,
                "weight_sums": [sum(weights[k * n:(k + 1) * n]) for k in range(points)],
                "skeleton": [str(t) for t in binding.GetSkeletonRel().GetTargets()]}
        if prim.IsA(UsdShade.Shader):
            shader = UsdShade.Shader(prim)
            if shader.GetIdAttr().Get() == "UsdPreviewSurface":
                colour = shader.GetInput("diffuseColor")
                source = colour.GetConnectedSources()[0]
                out["surfaces"][str(prim.GetPath())] = [
                    UsdShade.Shader(s.source.GetPrim()).GetIdAttr().Get() for s in source]
            elif shader.GetIdAttr().Get() == "UsdUVTexture":
                f = shader.GetInput("file").Get()
                out["textures"].append([f.path, f.resolvedPath])
    out["poses"] = {str(t): [[list(r) for r in m]
                             for m in query.ComputeJointSkelTransforms(Usd.TimeCode(t))]
                    for t in map(float, sys.argv[2:])}
    print("TREEGEN_RESULT " + json.dumps(out), flush=True)
'''

# The same tree in Blender, built the way the exporter's process builds it: the bones'
# armature-space pose matrices at the frames.
BLENDER_POSES = r'''
    import json, sys
    import bpy
    from treegen_addon.blender.export import scene
    from treegen_addon.core import TreeGrowthProperties
    params = TreeGrowthProperties.from_dict(json.loads(sys.argv[1]))
    arm_ob, model = scene.build(params)
    out = {"bones": {b.name: (b.parent.name if b.parent else None) for b in arm_ob.data.bones},
           "poses": {}}
    for frame in map(int, sys.argv[2:]):
        bpy.context.scene.frame_set(frame)
        out["poses"][str(float(frame))] = {pb.name: [list(r) for r in pb.matrix]
                                           for pb in arm_ob.pose.bones}
    print("TREEGEN_RESULT " + json.dumps(out), flush=True)
    import os
    os._exit(0)
'''


def read_usd(path, *times) -> dict:
    import subprocess
    import sys
    import textwrap
    proc = subprocess.run([sys.executable, "-c", textwrap.dedent(READ_USD), str(path),
                           *map(str, times)], capture_output=True, text=True, timeout=120,
                          env=env())
    return child_result(proc)


@pytest.fixture(scope="module")
def usd_files(tmp_path_factory):
    out = tmp_path_factory.mktemp("usd")
    proc = treegen("generate", *TREE, "--format", "usd,usda,usdc", "--out", out,
                   "--manifest", out / "run" / "manifest.json")
    assert proc.returncode == 0, proc.stderr
    return out


@pytest.fixture(scope="module")
def blender_poses():
    params = {"seed": SEED, "lod": 1, "impostor": True, "impostor_resolution": 64,
              "wind_period": 2.0}
    return blender_child(BLENDER_POSES, json.dumps(params), *FRAMES)


@pytest.mark.parametrize("fmt", ["usd", "usda", "usdc"])
def test_usd_reads_back_with_its_skeleton_skin_wind_and_materials(usd_files, blender_poses,
                                                                  fmt):
    facts = read_usd(usd_files / f"default_{SEED}.{fmt}", *FRAMES)
    assert facts["up"] == "Z" and facts["meters"] == 1.0 and facts["fps"] == 24.0
    # joints are the bones, with their hierarchy
    joints = {path.rsplit("/", 1)[-1]: path for path in facts["joints"]}
    bones = blender_poses["bones"]
    assert set(joints) == set(bones) and len(joints) == len(facts["joints"])
    for name, path in joints.items():
        parent = path.rsplit("/", 2)[-2] if "/" in path else None
        assert parent == bones[name], name
    # every mesh, each vertex bound to a joint with its weights summing to 1
    assert set(facts["meshes"]) == {"Tree_LOD0", "Tree_LOD1", "Tree_LOD2"}
    for name, mesh in facts["meshes"].items():
        assert mesh["interpolation"] == "vertex" and mesh["skeleton"], name
        assert len(mesh["indices"]) == mesh["points"] * mesh["element"]
        assert 0 <= min(mesh["indices"]) and max(mesh["indices"]) < len(joints)
        assert np.allclose(mesh["weight_sums"], 1.0, atol=1e-5), name
    # the wind: a sample per frame over the loop, the last equal to the first, and the
    # poses Blender's within float32 noise
    assert facts["anim_times"] == [float(f) for f in range(FRAMES[-1] + 1)]
    first, last = (np.array(facts["poses"][str(float(f))]) for f in (FRAMES[0], FRAMES[-1]))
    assert np.abs(first - last).max() < 1e-6
    order = list(joints)
    moved = 0.0
    for frame in FRAMES:
        usd = np.array(facts["poses"][str(float(frame))])
        blender = np.array([blender_poses["poses"][str(float(frame))][b] for b in order])
        assert np.abs(usd - np.transpose(blender, (0, 2, 1))).max() < 2e-5, frame
        moved = max(moved, float(np.abs(usd - first).max()))
    assert moved > 0.01                                     # and the wind does move them
    # materials: UsdPreviewSurface with its colour from a texture file that exists
    assert len(facts["surfaces"]) >= 3                      # bark, leaves, impostor
    assert all(ids == ["UsdUVTexture"] for ids in facts["surfaces"].values())
    assert facts["textures"]
    for path, resolved in facts["textures"]:
        assert resolved and path.lstrip("./").startswith("textures/"), path
        with open(resolved, "rb") as f:
            assert f.read(8) == b"\x89PNG\r\n\x1a\n", path


def test_usd_files_are_recorded_skipped_and_guarded_like_the_others(usd_files):
    manifest = json.loads((usd_files / "run" / "manifest.json").read_text())
    (tree,) = manifest["trees"]
    assert sorted(f["format"] for f in tree["files"]) == ["usd", "usda", "usdc"]
    assert all(f["status"] == "written" for f in tree["files"])
    for fmt in ("usd", "usda", "usdc"):
        record = json.loads((usd_files / f".default_{SEED}.{fmt}.treegen.json").read_text())
        assert record["params"]["seed"] == SEED and record["file"] == f"default_{SEED}.{fmt}"
    files = lambda: {p.name: p.stat().st_mtime_ns for p in usd_files.iterdir() if p.is_file()}
    before = files()
    again = ["generate", *TREE, "--format", "usd,usda,usdc", "--out", usd_files]
    proc = treegen(*again, "--only-missing", usd_files / "run" / "manifest.json")
    assert proc.returncode == 0, proc.stderr
    proc = treegen(*again)                       # same parameters: skipped, not rewritten
    assert proc.returncode == 0 and "made from the same parameters" in proc.stderr, proc.stderr
    assert files() == before
    proc = treegen(*again, "--set", "max_iteration_count=12")
    assert proc.returncode == 1 and "CONFLICT" in proc.stderr, proc.stderr
    assert files() == before


# Per prim: its type and a digest of every attribute and relationship, time samples
# included - the stage's content whatever order the file lists sibling prims in.
USD_CONTENT = r'''
    import hashlib, json, sys
    from pxr import Sdf, Usd
    stage = Usd.Stage.Open(sys.argv[1])
    out = {}
    def text(value):   # an asset path as written, not as resolved in this folder
        return repr(value.path if isinstance(value, Sdf.AssetPath) else value).encode()
    for prim in stage.Traverse():
        h = hashlib.sha256()
        for attr in sorted(prim.GetAttributes(), key=lambda a: a.GetName()):
            h.update(attr.GetName().encode() + text(attr.Get()))
            for t in attr.GetTimeSamples():
                h.update(repr(t).encode() + text(attr.Get(t)))
        for rel in sorted(prim.GetRelationships(), key=lambda r: r.GetName()):
            h.update(rel.GetName().encode() + repr(rel.GetTargets()).encode())
        out[str(prim.GetPath())] = [prim.GetTypeName(), h.hexdigest()]
    print("TREEGEN_RESULT " + json.dumps(out), flush=True)
'''


def usd_content(path) -> dict:
    import subprocess
    import sys
    import textwrap
    proc = subprocess.run([sys.executable, "-c", textwrap.dedent(USD_CONTENT), str(path)],
                          capture_output=True, text=True, timeout=120, env=env())
    return child_result(proc)


def test_the_same_tree_gives_the_same_usd_content_and_textures(usd_files, tmp_path):
    """Blender's exporter orders sibling prims (the levels of detail under the SkelRoot) by
    their objects' memory addresses, so the bytes may list them in another order; what
    the stage holds is the same, value for value."""
    proc = treegen("generate", *TREE, "--format", "usda,usdc", "--out", tmp_path)
    assert proc.returncode == 0, proc.stderr
    for name in (f"default_{SEED}.usda", f"default_{SEED}.usdc"):
        again, first = usd_content(tmp_path / name), usd_content(usd_files / name)
        assert len(first) > 20 and again == first, name
    for texture in (usd_files / "textures").iterdir():
        assert (tmp_path / "textures" / texture.name).read_bytes() == texture.read_bytes()


# --- Several clips (issue 33): one SkelAnimation per clip, the default bound -------------------

CLIPS = "calm,storm,grow"
# Short loops keep the files small; Storm's 57 key intervals over 18 frames put keys 19 and
# 38 on whole frames (6, 12), where the file's samples are exactly Blender's keys.
CLIP_TREE = ["--seed", SEED, *SMALL, "--set", f"animation_clips={CLIPS}",
             "--set", "calm_period=1.5", "--set", "storm_period=0.25",
             "--set", "grow_duration=1"]
CLIP_PARAMS = {"seed": SEED, "wind_period": 2.0, "animation_clips": CLIPS, "calm_period": 1.5,
               "storm_period": 0.25, "grow_duration": 1.0}


def bpy_line() -> tuple:
    from importlib.metadata import version
    return tuple(int(p) for p in version("bpy").split(".")[:2])


# bpy 4.2 ships no pxr module, which the clips are written with (usd_clips.py).
WRITES_CLIPS = bpy_line() >= (4, 5)

READ_CLIPS = r'''
    import json, sys
    import numpy as np
    from pxr import Usd, UsdSkel
    stage = Usd.Stage.Open(sys.argv[1])
    skels = [p for p in stage.Traverse() if p.IsA(UsdSkel.Skeleton)]
    anims = [p for p in stage.Traverse() if p.IsA(UsdSkel.Animation)]
    (skel_prim,) = skels
    skel = UsdSkel.Skeleton(skel_prim)
    def bound():
        return [str(t) for t in
                UsdSkel.BindingAPI(skel_prim).GetAnimationSourceRel().GetTargets()]
    root = stage.GetDefaultPrim()
    out = {"skeleton": str(skel_prim.GetPath()), "joints": list(skel.GetJointsAttr().Get()),
           "bind": np.array(skel.GetBindTransformsAttr().Get()).tolist(),
           "bound": bound(), "variant_sets": list(root.GetVariantSets().GetNames()),
           "anims": {}}
    for prim in anims:
        anim = UsdSkel.Animation(prim)
        entry = {"path": str(prim.GetPath()), "joints": list(anim.GetJointsAttr().Get())}
        for name, attr in (("rotations", anim.GetRotationsAttr()),
                           ("scales", anim.GetScalesAttr()),
                           ("translations", anim.GetTranslationsAttr())):
            times = attr.GetTimeSamples()
            entry[name + "_times"] = times
            at = times or [Usd.TimeCode.Default()]
            entry[name] = {str(float(t) if times else "default"):
                           np.array(attr.Get(t), np.float64).tolist() for t in at}
        out["anims"][prim.GetName()] = entry
    if out["variant_sets"]:
        clip = root.GetVariantSet("clip")
        out["selection"] = clip.GetVariantSelection()
        out["variants"] = {}
        for name in clip.GetVariantNames():
            clip.SetVariantSelection(name)
            out["variants"][name] = bound()
    print("TREEGEN_RESULT " + json.dumps(out), flush=True)
'''


def read_clips(path) -> dict:
    import subprocess
    import sys
    import textwrap
    proc = subprocess.run([sys.executable, "-c", textwrap.dedent(READ_CLIPS), str(path)],
                          capture_output=True, text=True, timeout=120, env=env())
    return child_result(proc)


@pytest.fixture(scope="module")
def clip_files(tmp_path_factory):
    """The clip tree as usda and usdc: written on the lines whose bpy has pxr, refused on the
    others (4.2), which the tests below then check instead of the file."""
    out = tmp_path_factory.mktemp("usd_clips")
    proc = treegen("generate", *CLIP_TREE, "--format", "usda,usdc", "--out", out)
    return out, proc


def written(clip_files) -> bool:
    """Whether this line wrote the clip files; where it cannot (no pxr), that it refused them
    as a usage error (exit status 2) while planning, before any tree was built, saying why
    and writing nothing."""
    out, proc = clip_files
    if WRITES_CLIPS:
        assert proc.returncode == 0, proc.stderr
        return True
    assert proc.returncode == 2, proc.stderr
    assert "no USD Python module (pxr)" in proc.stderr and "animation_clips" in proc.stderr
    assert [p.name for p in out.rglob("*") if p.is_file()] == []
    return False


@pytest.fixture(scope="module")
def clip_model():
    from treegen_addon.core import build_tree
    return build_tree(TreeGrowthProperties.from_dict(CLIP_PARAMS))


def _quat_matrix(xyzw) -> np.ndarray:
    x, y, z, w = np.asarray(xyzw, np.float64) / np.linalg.norm(xyzw)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _rest_relative(facts, joint: int) -> np.ndarray:
    """A joint's rest rotation relative to its parent's, from the skeleton's bind
    transforms (armature space, USD's row-vector layout: transposed to column vectors)."""
    joints = facts["joints"]
    bind = np.transpose(np.array(facts["bind"]), (0, 2, 1))
    path = joints[joint]
    if "/" not in path:
        return bind[joint][:3, :3]
    parent = joints.index(path.rsplit("/", 1)[0])
    return (np.linalg.inv(bind[parent]) @ bind[joint])[:3, :3]


@pytest.mark.parametrize("fmt", ["usda", "usdc"])
def test_every_clip_is_a_skel_animation_and_the_default_one_is_bound(clip_files, clip_model,
                                                                    fmt):
    if not written(clip_files):
        return
    out = clip_files[0]
    facts = read_clips(out / f"default_{SEED}.{fmt}")
    titles = [c.name.capitalize() for c in clip_model.clips]
    assert list(facts["anims"]) == titles                  # one prim per clip, in order
    skel = facts["skeleton"]
    assert all(a["path"] == f"{skel}/{name}" for name, a in facts["anims"].items())
    # the default (first) clip is bound; the variant set "clip" switches to each other one
    assert facts["bound"] == [f"{skel}/{titles[0]}"]
    assert facts["variant_sets"] == ["clip"] and facts["selection"] == titles[0]
    assert facts["variants"] == {t: [f"{skel}/{t}"] for t in titles}
    fps = 24.0
    for clip in clip_model.clips:
        anim = facts["anims"][clip.name.capitalize()]
        assert anim["joints"] == facts["joints"], clip.name
        # a sample a frame over the clip's own loop (Grow moves its scales only)
        moving = "scales" if clip.name == "grow" else "rotations"
        last = int(round(clip.times[-1] * fps))
        assert anim[moving + "_times"] == [float(f) for f in range(last + 1)], clip.name
        if clip.name != "grow":      # each wind loop closes: its last sample is its first
            first, end = (np.array(anim["rotations"][str(float(f))]) for f in (0, last))
            assert np.abs(first - end).max() < 1e-6, clip.name


def test_a_non_default_clip_holds_its_keys(clip_files, clip_model):
    """Storm (not the default) at a key that falls on a frame: each joint's rotation is
    its rest relative to its parent times the core's key; and it is not Calm's pose."""
    if not written(clip_files):
        return
    out = clip_files[0]
    facts = read_clips(out / f"default_{SEED}.usdc")
    storm = next(c for c in clip_model.clips if c.name == "storm")
    frames = storm.times * 24.0
    (key,) = [k for k in range(1, len(frames) - 1) if abs(frames[k] - 12.0) < 1e-9]
    names = list(clip_model.bones.names)
    angles = 2 * np.arccos(np.clip(np.abs(storm.quaternions[:, key, 0]), 0, 1))
    bone = int(np.argmax(angles))                           # the bone turned the most there
    assert angles[bone] > np.radians(2)
    joint = [p.rsplit("/", 1)[-1] for p in facts["joints"]].index(names[bone])
    w, x, y, z = storm.quaternions[bone, key]
    expected = _rest_relative(facts, joint) @ _quat_matrix([x, y, z, w])
    got = _quat_matrix(facts["anims"]["Storm"]["rotations"]["12.0"][joint])
    assert np.abs(got - expected).max() < 1e-5
    calm = _quat_matrix(facts["anims"]["Calm"]["rotations"]["12.0"][joint])
    assert np.abs(calm - expected).max() > 1e-3
    # Grow, at a key: its scales are the core's (half floats, as Blender writes them)
    grow = next(c for c in clip_model.clips if c.name == "grow")
    for k in (0, len(grow.times) // 2, len(grow.times) - 1):
        scales = np.array(facts["anims"]["Grow"]["scales"][str(float(grow.times[k] * 24))])
        want = grow.scales[[names.index(p.rsplit("/", 1)[-1]) for p in facts["joints"]], k]
        assert np.allclose(scales, want[:, None], rtol=2e-3, atol=1e-7), k


def test_a_clip_written_by_treegen_poses_the_tree_as_blenders_exporter_does(clip_files,
                                                                           tmp_path):
    """The same tree with Storm first: Blender's exporter samples Storm itself; TreeGen's
    Storm of the calm-first file is that, within float32 noise. And the same tree gives
    the same stage again."""
    if not written(clip_files):
        return
    out = clip_files[0]
    swapped = [a if a != f"animation_clips={CLIPS}" else "animation_clips=storm,calm"
               for a in map(str, CLIP_TREE)]
    proc = treegen("generate", *swapped, "--format", "usdc", "--out", tmp_path / "swapped")
    assert proc.returncode == 0, proc.stderr
    proc = treegen("generate", *CLIP_TREE, "--format", "usdc", "--out", tmp_path / "again")
    assert proc.returncode == 0, proc.stderr
    ours = read_clips(out / f"default_{SEED}.usdc")["anims"]
    blenders = read_clips(tmp_path / "swapped" / f"default_{SEED}.usdc")["anims"]
    for clip in ("Storm", "Calm"):
        assert ours[clip]["rotations_times"] == blenders[clip]["rotations_times"]
        for part in ("rotations", "translations"):
            assert ours[clip][part].keys() == blenders[clip][part].keys(), (clip, part)
            for t, value in ours[clip][part].items():
                diff = np.abs(np.array(value) - np.array(blenders[clip][part][t])).max()
                assert diff < 2e-6, (clip, part, t)
    name = f"default_{SEED}.usdc"
    assert usd_content(tmp_path / "again" / name) == usd_content(out / name)


def test_a_single_clip_file_is_the_exporters_own(usd_files):
    """One clip: the one SkelAnimation Blender writes, bound in place, no variant set."""
    facts = read_clips(usd_files / f"default_{SEED}.usdc")
    (name,) = facts["anims"]
    assert facts["bound"] == [f"{facts['skeleton']}/{name}"]
    assert name in ("Tree_Wind", "Anim") and facts["variant_sets"] == []


def test_without_pxr_several_clips_in_usd_are_refused_while_planning(monkeypatch):
    """On every line, as on 4.2: a Blender without its USD module refuses a USD format with
    several clips when the run is planned, naming the parameter; one clip is planned."""
    from treegen_addon.blender.export import usd_clips
    from treegen_addon.cli.common import UsageError
    from treegen_addon.cli.plan import check_usd_clips
    monkeypatch.setattr(usd_clips, "_bundled_site_packages", lambda: None)
    several = TreeGrowthProperties.from_dict(CLIP_PARAMS)
    with pytest.raises(UsageError, match=r"--format usdc with animation_clips=.*no USD Python"):
        check_usd_clips(several, ["glb", "usdc"])
    check_usd_clips(several, ["glb", "fbx"])                  # no USD: nothing to refuse
    check_usd_clips(several.replace(animation_clips="storm"), ["usdc"])
