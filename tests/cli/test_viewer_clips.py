"""`treegen view` with a tree of several clips (issue 22): the page lists the file's clips,
each one plays (wind clips turn the bones, Grow scales them), and a cross-fade from Calm to
Storm moves the crown continuously - no step of the fade bigger than a frame's motion of
either clip alone, where switching at once jumps several times that. Headless Chromium, as
tests/cli/test_viewer.py (which plays the default tree's one Wind clip). Each check runs on
the chapter's wind and on the layered wind (issue 31, docs/wind.md)."""

from __future__ import annotations

import importlib.metadata
import sys

import pytest

from tests.helpers import browser
from tests.helpers.cli import ROOT, env, treegen
from treegen_addon.formats import gltf_json

THREE = ROOT / "node_modules" / "three"
TIMEOUT = 120
TREE = ["--seed", "4", "--set", "max_iteration_count=14",
        "--set", "animation_clips=calm,breeze,storm,grow", "--set", "grow_duration=3"]


@pytest.fixture(scope="module", params=["chapter", "layered"])
def viewed(request, tmp_path_factory):
    browser.chromium()
    assert (THREE / "build" / "three.module.js").is_file(), f"{THREE} is missing: run `npm ci`"
    tmp = tmp_path_factory.mktemp("viewer_clips")
    gen = treegen("generate", *TREE, "--set", f"wind_model={request.param}", "--name",
                  "clips", "--out", tmp, "--quiet", timeout=TIMEOUT)
    assert gen.returncode == 0, gen.stdout + gen.stderr
    glb = tmp / "clips.glb"
    try:
        tag = "bpy-" + importlib.metadata.version("bpy")
    except importlib.metadata.PackageNotFoundError:
        tag = "bpy"
    shots = ROOT / "out" / "viewer_clips" / tag / request.param
    seen = browser.view_check([sys.executable, "-m", "treegen_addon"], glb, shots, tmp,
                              env=env())
    doc, _ = gltf_json.read(glb, "glb")
    seen["animations"] = [a["name"] for a in doc["animations"]]
    seen["wind_model"] = request.param
    return seen


def test_the_page_loaded_without_errors(viewed):
    browser.assert_page_loaded(viewed)


def test_the_page_lists_every_clip_of_the_file_and_each_plays(viewed):
    clips = {c["name"]: c for c in viewed["report"]["clips"]}
    assert list(clips) == viewed["animations"] == ["Calm", "Breeze", "Storm", "Grow"]
    # radians: bones turn (the layered Calm, at 2 m/s, spreads its half-degree trunk sway
    # over the trunk's bones)
    turn = {"chapter": 0.01, "layered": 0.004}[viewed["wind_model"]]
    for name in ("Calm", "Breeze", "Storm"):
        assert clips[name]["paths"] == ["quaternion"], clips[name]
        assert clips[name]["max_angle"] > turn, clips[name]
    assert clips["Grow"]["paths"] == ["scale"]
    assert clips["Grow"]["max_scale_change"] > 0.5, clips["Grow"]  # bones grow
    assert clips["Storm"]["max_angle"] > 2 * clips["Calm"]["max_angle"]
    assert clips["Grow"]["duration"] == pytest.approx(3.0, abs=1e-4)
    assert "treegen view: clips Calm, Breeze, Storm, Grow" in viewed["stdout"]


def test_a_cross_fade_from_calm_to_storm_moves_the_crown_continuously(viewed):
    fade = viewed["report"]["crossfade"]
    assert fade["crown_bones"] > 0 and fade["frame_motion"] > 0
    assert fade["fade_max_step"] <= fade["frame_motion"], fade
    # what the fade avoids: switching at once jumps far more than a frame's motion
    assert fade["switch_jump"] > 3 * fade["frame_motion"], fade
    assert fade["storm_weight"] == pytest.approx(1.0) and fade["calm_weight"] == 0, fade
