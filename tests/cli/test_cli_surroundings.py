"""`treegen generate` with surroundings (issue 21): a grove as one task (one file, or one
file per tree, also across --jobs) and --obstacles."""

from __future__ import annotations

import numpy as np

from tests.helpers.cli import SMALL, digests, treegen
from tests.helpers.gltf import Glb, validate
from tests.helpers.surroundings import box
from treegen_addon.core import build_tree
from treegen_addon.core.grove import build_grove
from treegen_addon.formats import presets

GROVE = ["--preset", "lab_tree", *SMALL, "--set", "light=true", "--set", "grove_columns=2",
         "--set", "grove_spacing=2.5", "--format", "glb"]


def _joint_names(glb: Glb, skin: dict) -> list:
    return [glb.json["nodes"][j]["name"] for j in skin["joints"]]


def _params(**changes):
    return presets.load_preset("lab_tree").replace(wind_period=2.0, light=True, grove_columns=2,
                                                    grove_spacing=2.5, **changes)


def test_a_grove_is_one_file_with_a_rig_and_clip_per_tree(tmp_path):
    proc = treegen("generate", *GROVE, "--seeds", "3", "--out", str(tmp_path))
    assert proc.returncode == 0, proc.stderr
    path = tmp_path / "lab_tree_3.glb"
    assert sorted(p.name for p in tmp_path.glob("*.glb")) == [path.name]
    assert validate(path)[0]["errors"] == 0
    glb = Glb(path)
    grove = build_grove(_params(seed=3))
    assert len(glb.json["skins"]) == 2 and len(glb.json["animations"]) == 2
    assert sorted(_joint_names(glb, s) for s in glb.json["skins"]) == sorted(
        m.bones.names for m, _ in grove)


def test_a_grove_per_tree_across_jobs(tmp_path):
    one, two = tmp_path / "one", tmp_path / "two"
    for out, jobs in ((one, "1"), (two, "2")):
        proc = treegen("generate", *GROVE, "--set", "grove_files=per_tree", "--seeds", "1,2",
                       "--jobs", jobs, "--out", str(out))
        assert proc.returncode == 0, proc.stderr
    names = sorted(p.name for p in one.glob("*.glb"))
    assert names == ["lab_tree_1_1.glb", "lab_tree_1_2.glb", "lab_tree_2_1.glb",
                     "lab_tree_2_2.glb"]
    assert digests(one) == digests(two)
    for seed in (1, 2):
        for i, (model, place) in enumerate(build_grove(_params(seed=seed)), start=1):
            glb = Glb(one / f"lab_tree_{seed}_{i}.glb")
            (skin,) = glb.json["skins"]
            assert _joint_names(glb, skin) == model.bones.names
            root = glb.json["nodes"][skin["joints"][0]]
            # The tree stands at its grove place (glTF is Y up: X stays, Y becomes -Z).
            x, _, z = root.get("translation", [0.0, 0.0, 0.0])
            assert abs(x - place[0]) < 1e-5 and abs(-z - place[1]) < 1e-5


def test_obstacles_from_an_obj_file(tmp_path):
    wall = box((-1.2, -8.0, 0.0), (-1.0, 8.0, 12.0))
    obj = tmp_path / "wall.obj"
    y_up = np.stack([wall[..., 0], wall[..., 2], -wall[..., 1]], axis=-1).reshape(-1, 3)
    obj.write_text("".join(f"v {a} {b} {c}\n" for a, b, c in y_up)
                   + "".join(f"f {3 * i + 1} {3 * i + 2} {3 * i + 3}\n" for i in range(len(wall))))
    out = tmp_path / "out"
    proc = treegen("generate", "--preset", "broadleaf", *SMALL, "--set", "light=true",
                   "--set", "obstacle_response=stop", "--obstacles", str(obj), "--seeds", "1",
                   "--format", "glb", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    glb = Glb(out / "broadleaf_1.glb")
    params = presets.load_preset("broadleaf").replace(wind_period=2.0, light=True, seed=1,
                                                      obstacle_response="stop")
    expected = build_tree(params, wall)
    assert _joint_names(glb, glb.json["skins"][0]) == expected.bones.names
    assert expected.bones.names != build_tree(params).bones.names


def test_a_bad_obstacle_file_is_a_usage_error_and_writes_nothing(tmp_path):
    bad = tmp_path / "roof.obj"
    bad.write_text("v 0 0 0\n")
    out = tmp_path / "out"
    for arg in (str(bad), str(tmp_path / "missing.stl"), str(tmp_path / "x.ply")):
        proc = treegen("generate", "--preset", "lab_tree", "--obstacles", arg,
                       "--out", str(out))
        assert proc.returncode == 2, proc.stderr
        assert "--obstacles" in proc.stderr
        assert not out.exists()
