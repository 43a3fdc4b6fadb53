"""The real-client test: `treegen view --check` serves the viewer page, headless Chromium
(Debian's `chromium`, software WebGL through SwiftShader) plays an exported tree in it, and
the page posts what it measured - with three.js itself, on the GPU path - back to the
server, which writes report.json and a PNG per case (the route is the page's own POST to
/report: no DevTools protocol, no timing guesses about when the page is done).

The tree is small and has every part the viewer shows: seed 4, one extra level of detail,
the shader-wind vertex data and the impostor far level. The screenshots stay under
out/viewer/bpy-<version>/ for a person to look at (docs/images/viewer.png is one of them).

Chromium missing is a failure, not a skip: .ci/run installs it (apt-get install -y
chromium); TREEGEN_CHROMIUM names another binary.
"""

from __future__ import annotations

import importlib.metadata
import re
import struct
import sys
import time
import zlib
from pathlib import Path

import numpy as np
import pytest

from tests.helpers import browser
from tests.helpers.cli import ROOT, env, treegen
from treegen_addon.formats import gltf_json
from treegen_addon.core.params import TreeGrowthProperties

THREE = ROOT / "node_modules" / "three"
VIEWER = ROOT / "treegen_addon" / "viewer" / "viewer.js"
TIMEOUT = 120
LEAF_CUTOFF = 160 / 255


def read_png(path: Path) -> np.ndarray:
    """An 8-bit RGB(A) non-interlaced PNG as an (h, w, channels) array (no PIL here)."""
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", path
    pos, idat, head = 8, b"", None
    while pos < len(data):
        size, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + size]
        if kind == b"IHDR":
            head = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat += body
        pos += 12 + size
    w, h, depth, ctype, _, _, interlace = head
    assert depth == 8 and ctype in (2, 6) and interlace == 0, head
    ch = 4 if ctype == 6 else 3
    raw = np.frombuffer(zlib.decompress(idat), np.uint8).reshape(h, 1 + w * ch)
    out = np.zeros((h, w * ch), np.int32)
    prev = np.zeros(w * ch, np.int32)
    for y in range(h):
        kind, line = raw[y, 0], raw[y, 1:].astype(np.int32)
        if kind == 0:
            row = line
        elif kind == 1:     # Sub: a running sum per channel
            row = np.cumsum(line.reshape(w, ch), axis=0).reshape(-1) % 256
        elif kind == 2:     # Up
            row = (line + prev) % 256
        else:               # Average, Paeth: left to right
            row = np.zeros_like(line)
            for x in range(w * ch):
                a = row[x - ch] if x >= ch else 0
                b = prev[x]
                if kind == 3:
                    pred = (a + b) // 2
                else:
                    c = prev[x - ch] if x >= ch else 0
                    p = a + b - c
                    pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                    pred = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
                row[x] = (line[x] + pred) % 256
        out[y], prev = row, row
    return out.reshape(h, w, ch).astype(np.uint8)


@pytest.fixture(scope="module")
def viewed(tmp_path_factory):
    """Export the tree, serve it with `treegen view --check`, load it in headless
    Chromium; the report, the file's own facts and the screenshot folder."""
    browser.chromium()
    assert (THREE / "build" / "three.module.js").is_file(), f"{THREE} is missing: run `npm ci`"
    tmp = tmp_path_factory.mktemp("viewer")
    timings = {}
    start = time.perf_counter()
    gen = treegen("generate", *browser.VIEWER_TREE, "--name", "tree", "--out", tmp, "--quiet",
                  timeout=TIMEOUT)
    assert gen.returncode == 0, gen.stdout + gen.stderr
    glb = tmp / "tree.glb"
    timings["export"] = time.perf_counter() - start

    try:
        tag = "bpy-" + importlib.metadata.version("bpy")
    except importlib.metadata.PackageNotFoundError:
        tag = "bpy"
    shots = ROOT / "out" / "viewer" / tag
    start = time.perf_counter()
    seen = browser.view_check([sys.executable, "-m", "treegen_addon"], glb, shots, tmp,
                              env=env())
    timings["browser"] = time.perf_counter() - start
    report = seen["report"]

    doc, _ = gltf_json.read(glb, "glb")
    anim = next(a for a in doc["animations"] if a["name"] == "Wind")
    duration = max(doc["accessors"][s["input"]]["max"][0] for s in anim["samplers"])
    lod0 = next(n for n in doc["nodes"] if n.get("name") == "Tree_LOD0")
    facts = {"joints": [len(s["joints"]) for s in doc["skins"]], "duration": duration,
             "msft_lod": [doc["nodes"][i]["name"] for i in lod0["extensions"]["MSFT_lod"]["ids"]],
             "scene_roots": [doc["nodes"][i].get("name") for i in doc["scenes"][0]["nodes"]],
             "channels": len(anim["channels"]),
             "levels": sorted(n["name"] for n in doc["nodes"]
                              if re.fullmatch(r"Tree_LOD\d+", n.get("name", "")))}
    print(f"viewer test: export {timings['export']:.1f} s, serve and browser "
          f"{timings['browser']:.1f} s; screenshots in {shots}")
    return {"report": report, "file": facts, "shots": shots, "status": seen["status"],
            "stdout": seen["stdout"], "timings": timings}


def test_the_page_loaded_the_tree_without_errors(viewed):
    browser.assert_page_loaded(viewed)


def test_the_skin_has_the_files_joints(viewed):
    report, facts = viewed["report"], viewed["file"]
    assert report["file_skins"] == facts["joints"] == [facts["joints"][0]]
    assert report["bones"] == facts["joints"][0]
    assert report["skinned_meshes"]
    assert {m["bones"] for m in report["skinned_meshes"]} == {facts["joints"][0]}


def test_the_wind_clip_plays_and_loops(viewed):
    clip, facts = viewed["report"]["clip"], viewed["file"]
    assert clip["name"] == "Wind"
    assert clip["duration"] == pytest.approx(facts["duration"], abs=1e-4)
    assert clip["duration"] == pytest.approx(TreeGrowthProperties().wind_period, abs=1e-4)
    assert clip["tracks"] == facts["channels"]      # three.js made a track of each channel
    assert clip["first_last_key_angle"] < 1e-5       # first and last frames equal,
    assert clip["first_last_angle"] < 1e-5           # also through the mixer
    assert clip["max_angle_mid"] > 0.01              # radians: the bones do move
    assert clip["max_angle_advancing"] > 0.01        # mixer.update() moves them
    assert clip["loop_end_angle"] < 1e-3             # and a whole loop brings them back


def test_skinned_tips_move_many_times_more_than_the_trunk_base(viewed):
    skinned = viewed["report"]["skinned"]
    assert skinned["tips"] > 0 and skinned["base"] > 0
    assert skinned["tip_motion"] > 0.005 * skinned["height"]
    assert skinned["tip_motion"] > 10 * skinned["base_motion"], skinned


def test_the_shader_wind_compiles_and_moves_leaf_tips_not_the_trunk_base(viewed):
    report = viewed["report"]
    assert report["wind_data"] is True
    assert set(report["shader_compiled"]) >= {"Bark", "Leaves"}
    assert report["programs"] and all(p["runnable"] for p in report["programs"])
    cpu = report["shader_cpu"]
    assert cpu["leaf_tips"] > 0 and cpu["trunk_base"] > 0
    assert cpu["leaf_tip_motion"] > 10 * cpu["trunk_base_motion"], cpu
    gpu = report["shader_gpu"]       # frames drawn with the shader wind on against off
    assert gpu["tree_pixels"] > 1000, gpu
    assert gpu["crown_changed"] > 200, gpu
    assert gpu["base_changed"] <= max(3, gpu["crown_changed"] // 100), gpu


def test_materials_alpha_cut_leaves_and_no_colour_tint(viewed):
    materials = {m["name"]: m for m in viewed["report"]["materials"]}
    assert {"Bark", "Leaves", "Impostor"} <= set(materials)
    assert materials["Leaves"]["alphaTest"] == pytest.approx(LEAF_CUTOFF, abs=1e-3)
    assert materials["Leaves"]["doubleSided"] is True
    assert materials["Impostor"]["alphaTest"] > 0
    assert materials["Bark"]["alphaTest"] == 0
    assert not any(m["vertexColors"] for m in materials.values())
    assert all(m["windPatched"] for m in materials.values())


def test_the_lod_switch_draws_exactly_one_level(viewed):
    report, facts = viewed["report"], viewed["file"]
    names = [lv["name"] for lv in report["levels"]]
    assert names == facts["levels"] == ["Tree_LOD0", "Tree_LOD1", "Tree_LOD2"]
    assert [lv["impostor"] for lv in report["levels"]] == [False, False, True]
    for lod in report["lod"]:
        assert lod["visible"] == [lod["name"]]
        assert lod["drawn"] == [lod["name"]]         # only its meshes were rendered
        assert lod["pixels"] > 1000, lod            # and they cover the tree's place
    tris = [lod["triangles"] for lod in report["lod"]]
    assert tris[0] > tris[1] > tris[2] and tris[2] <= 64, tris   # the cards are tiny


def test_a_plain_gltfloader_shows_only_lod0(viewed):
    """The lighter levels hang on Tree_LOD0 as MSFT_lod, outside the scene's nodes: three.js'
    own GLTFLoader (which ignores the extension) loads the full-detail tree alone, where it
    used to draw all three levels on top of each other; the viewer's plugin finds the rest."""
    report, facts = viewed["report"], viewed["file"]
    assert facts["msft_lod"] == ["Tree_LOD1", "Tree_LOD2"]
    assert "Tree_LOD0" in facts["scene_roots"]
    assert not {"Tree_LOD1", "Tree_LOD2"} & set(facts["scene_roots"])
    assert report["plain_loader_levels"] == ["Tree_LOD0"]


def test_screenshots_show_the_tree(viewed):
    shots = viewed["shots"]
    names = set(viewed["report"]["screenshot_files"])
    assert {"empty.png", "skeletal.png", "shader.png", "lod0.png", "lod1.png",
            "lod2.png"} <= names
    empty = read_png(shots / "empty.png")[..., :3].astype(int)
    h, w = empty.shape[:2]
    assert (w, h) == tuple(viewed["report"]["canvas"])
    assert len(np.unique(empty.reshape(-1, 3), axis=0)) > 1     # sky and ground
    for name in ("skeletal", "shader", "lod2"):
        image = read_png(shots / f"{name}.png")[..., :3].astype(int)
        tree = np.abs(image - empty).max(axis=2) > 24
        assert tree.sum() > 0.01 * w * h, name                   # tree pixels, not blank
        rows, cols = np.nonzero(tree)
        assert 0.2 * w < cols.mean() < 0.8 * w, name             # framed in the middle


def test_the_docs_three_js_snippet_is_the_viewers(viewed):
    """docs/export.md's shader-wind snippet for three.js is the code the viewer runs."""
    text = (ROOT / "docs" / "export.md").read_text()
    block = re.search(r"\*\*three\.js\*\* \(glTF\).*?```js\n(.*?)```", text, re.S)
    assert block
    viewer = {ln.strip() for ln in VIEWER.read_text().splitlines()}
    lines = [ln.strip() for ln in block.group(1).splitlines() if ln.strip()]
    missing = [ln for ln in lines if ln not in viewer]
    assert not missing, missing


def test_view_names_a_missing_three_folder(tmp_path):
    glb = tmp_path / "t.glb"
    glb.write_bytes(b"glTF")
    proc = treegen("view", glb, "--no-browser", "--three", tmp_path / "nothree", timeout=60)
    assert proc.returncode == 2
    assert f"three.js not found: {tmp_path / 'nothree'} is missing" in proc.stderr
    assert "npm ci" in proc.stderr and "http://" not in proc.stdout


def fake_three(folder: Path) -> Path:
    """A folder with the files the page imports (empty: find_three only looks)."""
    from treegen_addon.cli.view import THREE_NEEDS
    for name in THREE_NEEDS:
        (folder / name).parent.mkdir(parents=True, exist_ok=True)
        (folder / name).write_text("")
    return folder


def test_three_js_is_found_by_option_environment_checkout_or_the_folders_above(
        tmp_path, monkeypatch):
    from treegen_addon.cli import view
    assert view.find_three(None, {}, tmp_path) == (THREE, [])       # this checkout's
    # Not a checkout (an installed wheel): the current folder and the folders above.
    monkeypatch.setattr(view, "CHECKOUT", tmp_path / "site-packages")
    monkeypatch.setattr(view, "REPO_THREE", tmp_path / "site-packages" / "node_modules"
                        / "three")
    project, deep = tmp_path / "project", tmp_path / "project" / "a" / "b"
    deep.mkdir(parents=True)
    three, problems = view.find_three(None, {}, deep)
    assert three is None and len(problems) == 1
    assert problems[0].startswith(f"three.js not found: looked for node_modules/three in "
                                  f"{deep} and the folders above it; pass --three DIR or "
                                  "set TREEGEN_THREE=DIR")
    assert "site-packages" not in problems[0] and "npm ci" in problems[0]
    half = project / "a" / "node_modules" / "three"
    (half / "build").mkdir(parents=True)                 # not the package: passed over
    found = fake_three(project / "node_modules" / "three")
    assert view.find_three(None, {}, deep) == (found, [])
    assert view.find_three(None, {}, project) == (found, [])
    (found / view.THREE_NEEDS[0]).unlink()
    _, problems = view.find_three(None, {}, deep)
    assert f"({half}, {found}: not the npm package three" in problems[0]
    # $TREEGEN_THREE, and --three before it; a wrong one is named, not passed over.
    other = fake_three(tmp_path / "other")
    assert view.find_three(None, {"TREEGEN_THREE": str(other)}, deep) == (other, [])
    assert view.find_three(str(THREE), {"TREEGEN_THREE": str(other)}, deep) == (THREE, [])
    _, problems = view.find_three(None, {"TREEGEN_THREE": str(tmp_path / "no")}, project)
    assert problems == [f"TREEGEN_THREE: three.js not found: {tmp_path / 'no'} is missing; "
                        + view.THREE_HINT]
    _, problems = view.find_three(str(found), {}, project)
    assert problems == [f"--three: {found} is not the npm package three: "
                        f"{view.THREE_NEEDS[0]} missing"]
