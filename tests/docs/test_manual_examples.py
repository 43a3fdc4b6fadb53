"""The manual tells the truth: its command examples run, and its numbers are the program's.

The command examples are taken from the code blocks of README.md and docs/cli.md (every line
that runs ``treegen``, ``blender -b -c treegen`` or ``python -m treegen_addon``, with its
``\\`` continuation lines) and run as ``python -m treegen_addon ARGS`` with this interpreter,
so the test covers whichever bpy venv runs it. The three forms take the same arguments
(docs/cli.md); ``blender -b -c treegen`` needs a Blender with the extension installed, so its
arguments run through ``python -m treegen_addon`` too. Each example runs in a temporary
folder, with these changes so the whole module stays under a minute:

* relative paths stay as written, relative to that folder; the farm's ``/shared/`` folder is
  the folder itself (``/shared/forest`` is ``forest``); ``~`` is a temporary home;
* seed lists and ``--count`` are cut to their first two trees (``--seeds 1-2000`` builds
  seeds 1 and 2), GNU parallel's eight shards to two, and ``--cluster local:4`` to
  ``local:1`` (each Dask worker is a process that imports bpy: one is the cheapest cluster);
* ``--set wind_period=2`` is added (a 2 s loop instead of 10 s): the FBX writer bakes every
  frame, and the wind does not change which files are written.

A run must exit as the manual says and leave exactly the files the manual's naming rules
give (``{preset}_{seed}`` or ``--name``, one file per format, the hidden sidecar of an
``fbx`` or ``blend`` file, the manifest): nothing more in the folder, nothing less. Every
example is either run here or named in ``NOT_RUN`` with the reason, and a new example that
is neither fails ``test_every_example_is_run_or_said_why_not``.

The numbers in prose (preset counts, triangles per level of detail, bone counts, the
manifest example's counts, the crown's sway, the benchmark's tree sizes) are grown with the
program and compared.
"""

from __future__ import annotations

import ast
import dataclasses
import glob
import importlib.util
import json
import os
import re
import selectors
import shlex
import shutil
import socket
import struct
import subprocess
import sys
import textwrap
import zlib
from pathlib import Path

import pytest

from tests.helpers import cli
from tests.helpers.gltf import glb_json
from tools.manual import gallery
from treegen_addon.formats import presets
from treegen_addon.core import build_tree
from treegen_addon.core.params import TreeGrowthProperties, field_infos

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE_PAGES = ("README.md", "docs/cli.md")
TIMEOUT = 300
MAX_TREES = 2
SHORT_WIND = ["--set", "wind_period=2"]
NUMBER_WORDS = {w: i for i, w in enumerate(
    "zero one two three four five six seven eight nine ten eleven twelve thirteen fourteen "
    "fifteen sixteen seventeen eighteen nineteen twenty".split())}

# Examples that are not run, each with the reason: a substring of the example (or "= " and
# the whole example) -> why.
NOT_RUN = {
    "treegen view out/trees/default_7.glb":
        "opens a web browser; the --no-browser example below runs the same server",
    "--shard \"${SLURM_ARRAY_TASK_ID}":
        "a SLURM array task: the shard run of the GNU parallel example, with K/N from "
        "SLURM's variables",
    "treegen manifest merge /shared/forest/manifest.json /shared/forest/manifests/":
        "the SLURM example's merge: the GNU parallel example's merge, run there",
    "= treegen generate --preset conifer --seeds 1-2000 --format glb,fbx":
        "a Kubernetes Job's command (the first line of a YAML folded string): the shard run "
        "of the GNU parallel example",
    "--cluster /shared/scheduler.json":
        "needs a separately started Dask scheduler and workers "
        "(tests/cli/test_cli_cluster.py)",
}
# The examples run here, by a substring each (a test below runs each group).
FORMS_BROADLEAF = "generate --preset broadleaf --seeds 1-20 --format glb --out out/trees/"
FORMS_BROADLEAF_DEFAULT_FORMAT = "generate --preset broadleaf --seeds 1-20 --out out/trees/"
FORMS_SEED_7 = "generate --seed 7 --format glb,fbx --out out/trees/"
VIEW = "treegen view tree.glb --no-browser"
GAME_BATCH = "--name \"oak_{seed:03d}\""
USER_PRESET = "--preset ~/presets/my_birch.json"
PARAMS_FILE = "--params base.json"
SCRIPT = "--seeds 1-100 --out forest/ --quiet"
PARALLEL_SHARD = "--shard {}/8"
MERGE = "treegen manifest merge forest/manifest.json forest/manifests/shard-*.json"
ONLY_MISSING = "--only-missing /shared/forest/manifest.json"
LOCAL_CLUSTER = "--cluster local:4"
WEATHER_CLIPS = "--set animation_clips=calm,breeze,storm,grow"
GROVE = "--obstacles wall.obj"
RUN = (FORMS_BROADLEAF, FORMS_BROADLEAF_DEFAULT_FORMAT, FORMS_SEED_7, VIEW, GAME_BATCH,
       USER_PRESET, PARAMS_FILE, SCRIPT, PARALLEL_SHARD, MERGE, ONLY_MISSING, LOCAL_CLUSTER,
       WEATHER_CLIPS, GROVE)
SYNOPSIS_HEADING = "Commands"           # docs/cli.md's list of commands: checked with --help


# --- the pages -----------------------------------------------------------------------------

def page(name: str) -> str:
    return (ROOT / name).read_text(encoding="utf-8")


def prose(name: str) -> str:
    """The page with its whitespace runs made single spaces (sentences span lines)."""
    return re.sub(r"\s+", " ", page(name))


def code_lines(text: str):
    """(heading, line) for every line of a fenced or an indented code block."""
    heading, fence, indented, after_blank = "", None, False, True
    for line in text.splitlines():
        stripped = line.strip()
        if fence:
            if stripped.startswith(fence):
                fence = None
            else:
                yield heading, line
            continue
        if stripped.startswith(("```", "~~~")):
            fence, indented = stripped[:3], False
            continue
        if not stripped:
            after_blank = True
            continue
        if len(line) - len(line.lstrip(" ")) >= 4 and (indented or after_blank):
            indented, after_blank = True, False
            yield heading, line
            continue
        indented = after_blank = False
        if line.startswith("#"):
            heading = line.lstrip("#").strip()


COMMAND = re.compile(r"(?:(?<=[\s\"'])|^)(?:\S*python[\d.]* -m treegen_addon|blender -b -c "
                     r"treegen|treegen) (?=(?:generate|presets|params|manifest|view)\b(?!:))")


@dataclasses.dataclass(frozen=True)
class Example:
    page: str
    heading: str
    text: str

    def __str__(self):
        return f"{self.page} ({self.heading}): {self.text}"


def examples() -> list[Example]:
    found = []
    for name in EXAMPLE_PAGES:
        pending, heading = "", ""
        for head, line in code_lines(page(name)):
            if pending:
                line = pending + " " + line.strip()
            else:
                heading, line = head, line.strip()
            if line.endswith("\\"):
                pending = line[:-1].rstrip()
                continue
            pending = ""
            m = COMMAND.search(line)
            if m:
                found.append(Example(name, heading, line[m.start():]))
    return found


def matches(key: str, text: str) -> bool:
    return text == key[2:] if key.startswith("= ") else key in text


def the(key: str) -> list[Example]:
    """The examples that contain ``key`` (at least one)."""
    hits = [e for e in examples() if matches(key, e.text)]
    assert hits, f"no example contains {key!r} any more: update this test with the manual"
    return hits


# --- running an example ----------------------------------------------------------------------

def env() -> dict:
    """The command's environment: no hash salt of ours, and a user preset folder that holds
    none (the examples list the built-in presets only)."""
    return cli.env(drop=("PYTHONHASHSEED",),
                   TREEGEN_PRESET_DIR=str(ROOT / "docs" / "no-user-presets"))


def treegen(args, cwd, timeout=TIMEOUT) -> subprocess.CompletedProcess:
    """``python -m treegen_addon ARGS`` in ``cwd``; ``PWD`` stays the test process's (a
    relative ``--format blend`` path once followed ``$PWD`` under bpy 4.2: writers.py)."""
    return cli.treegen(*args, cwd=cwd, drop=("PYTHONHASHSEED",), timeout=timeout,
                       TREEGEN_PRESET_DIR=str(ROOT / "docs" / "no-user-presets"))


def arguments(text: str) -> list[str]:
    """The arguments of an example, without the program (any of the three forms)."""
    words = shlex.split(text, comments=True)
    for prefix in (["blender", "-b", "-c", "treegen"], ["treegen"]):
        if words[:len(prefix)] == prefix:
            return words[len(prefix):]
    assert words[1:3] == ["-m", "treegen_addon"], text
    return words[3:]


def seed_list(text: str) -> list[int]:
    seeds = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        seeds += list(range(int(lo), int(hi or lo) + 1))
    return seeds


def option(args: list, name: str, default=None):
    values = [args[i + 1] for i, a in enumerate(args[:-1]) if a == name]
    return values[-1] if values else default


def replace_option(args: list, name: str, value: str) -> list:
    return [value if i and args[i - 1] == name else a for i, a in enumerate(args)]


def smaller(args: list, home: Path) -> list:
    """The changes of the module docstring: fewer trees, local paths, a short wind loop."""
    args = [str(home) + a[1:] if a.startswith("~/") else a for a in args]
    args = [a.replace("/shared/", "", 1) if a.startswith("/shared/") else a for a in args]
    if option(args, "--seeds"):
        seeds = seed_list(option(args, "--seeds"))[:MAX_TREES]
        args = replace_option(args, "--seeds", ",".join(map(str, seeds)))
    if option(args, "--count"):
        args = replace_option(args, "--count", str(min(int(option(args, "--count")), MAX_TREES)))
    if (option(args, "--cluster") or "").startswith("local:"):
        args = replace_option(args, "--cluster", "local:1")
    if args[0] == "generate":
        args = args + SHORT_WIND
    return args


def files_of_run(args: list, cwd: Path) -> set[str]:
    """The files a ``generate`` run writes by the manual's rules (docs/cli.md, *What is
    written* and *Existing files*), relative to ``cwd``."""
    preset = option(args, "--preset")
    params_file = option(args, "--params")
    if params_file:
        label, source = Path(params_file).stem, Path(params_file)
    elif preset and (preset.endswith(".json") or "/" in preset):
        label, source = Path(preset).stem, Path(preset)
    elif preset:
        label, source = preset, presets.builtin_dir() / f"{preset}.json"
    else:
        label, source = "default", None
    if option(args, "--seeds"):
        seeds = seed_list(option(args, "--seeds"))
    else:
        doc = json.loads((cwd / source).read_text()) if source else {}
        base = int(option(args, "--seed") or doc.get("params", doc).get("seed", 1))
        seeds = [base + i for i in range(int(option(args, "--count", 1)))]
    formats = [f for i, a in enumerate(args[:-1]) if a == "--format"
               for f in args[i + 1].split(",")] or ["glb"]
    shard = option(args, "--shard")
    k, n = map(int, shard.split("/")) if shard else (1, 1)
    out = Path(option(args, "--out", "."))
    pattern = option(args, "--name", "{preset}_{seed}")
    files = set()
    for index, seed in enumerate(seeds, 1):
        if (index - 1) % n + 1 != k:
            continue
        name = pattern.format(preset=label, seed=seed, index=index)
        for fmt in formats:
            for stem in grove_stems(args, name):
                files.add((out / f"{stem}.{fmt}").as_posix())
                if fmt in ("fbx", "blend"):
                    files.add((out / f".{stem}.{fmt}.treegen.json").as_posix())
    if option(args, "--manifest"):
        files.add(Path(option(args, "--manifest")).as_posix())
    return {os.path.normpath(f) for f in files}


def grove_stems(args: list, name: str) -> list[str]:
    """A task's file stems (docs/cli.md, *Groves and obstacles*): the name, or for a grid
    grove written per tree ``{name}_{i}``, i from 1."""
    sets = dict(a.split("=", 1) for i, a in enumerate(args) if i and args[i - 1] == "--set")
    if sets.get("grove_files") != "per_tree":
        return [name]
    count = int(sets.get("grove_columns", 1)) * int(sets.get("grove_rows", 1))
    return [f"{name}_{i}" for i in range(1, count + 1)]


def files_in(folder: Path) -> set[str]:
    return {p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file()}


def run_example(text: str, cwd: Path, home: Path, *, expect_status=0, **changes):
    """Run one example as the module docstring says; returns (args, process)."""
    args = smaller(arguments(text), home)
    for name, value in changes.items():
        args = replace_option(args, name, value)
    args = [a for word in args
            for a in (sorted(glob.glob(word, root_dir=cwd)) if "*" in word else [word])]
    proc = treegen(args, cwd)
    assert proc.returncode == expect_status, (text, args, proc.stdout[-2000:],
                                              proc.stderr[-3000:])
    return args, proc


def manifest(path: Path) -> dict:
    return json.loads(path.read_text(encoding="utf-8"))


def documented_manifest() -> dict:
    """The example manifest of docs/cli.md's *The manifest* (a JSON code block)."""
    block = re.search(r"## The manifest.*?```json\n(.*?)```", page("docs/cli.md"), re.S)
    return json.loads(block.group(1))


def write_png(path: Path, size=8):
    """A small valid RGBA PNG (a leaf image for the parameter-file example)."""
    raw = b"".join(b"\0" + bytes([40, 120, 40, 255]) * size for _ in range(size))

    def chunk(kind, body):
        return (struct.pack(">I", len(body)) + kind + body
                + struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF))
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", size, size,
                                                                       8, 6, 0, 0, 0))
                     + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


@pytest.fixture
def folders(tmp_path):
    """(cwd, home): the example's working folder, and a home for ``~`` outside it."""
    cwd, home = tmp_path / "work", tmp_path / "home"
    cwd.mkdir()
    home.mkdir()
    return cwd, home


# --- every example is run, or said why not ---------------------------------------------------

def test_the_pages_have_examples():
    found = examples()
    assert len(found) >= 20, [str(e) for e in found]
    assert all(e.page in EXAMPLE_PAGES for e in found)


def test_every_example_is_run_or_said_why_not():
    keys = list(RUN) + list(NOT_RUN)
    for key in keys:
        the(key)                                    # no stale key
    for e in examples():
        if e.page == "docs/cli.md" and e.heading == SYNOPSIS_HEADING:
            continue                                # test_the_command_list_is_the_programs
        hits = [k for k in keys if matches(k, e.text)]
        assert len(hits) == 1, f"{e}: run it here, or say in NOT_RUN why not ({hits})"


def test_the_command_list_is_the_programs():
    """docs/cli.md's list of commands: each command and option is in the command's --help."""
    synopsis = [e for e in examples() if e.heading == SYNOPSIS_HEADING]
    assert len(synopsis) >= 5
    main_help = treegen(["--help"], ROOT)
    assert main_help.returncode == 0
    for e in synopsis:
        words = e.text.split()
        command = words[1:3] if words[1] == "manifest" else words[1:2]
        if command == ["generate"] and "--help" in words:
            command = []
        proc = treegen([*command, "--help"], ROOT)
        assert proc.returncode == 0, (e.text, proc.stderr)
        for word in words[1:]:
            opt = word.strip("[]).,")
            if opt.startswith("--"):
                assert opt in proc.stdout, (e.text, opt)
        if command:
            assert command[0] in main_help.stdout


# --- the examples ----------------------------------------------------------------------------

def test_the_command_forms(folders):
    """README's and docs/cli.md's first examples: the forms take the same arguments, and the
    trees land in out/trees/, which git ignores (so running them in a checkout leaves no
    change behind)."""
    cwd, home = folders
    expected = set()
    (broadleaf,) = {e.text.split(" generate ", 1)[1] for e in the(FORMS_BROADLEAF)}
    args, _ = run_example(the(FORMS_BROADLEAF)[0].text, cwd, home)
    expected |= files_of_run(args, cwd)
    assert files_in(cwd) == expected == {"out/trees/broadleaf_1.glb", "out/trees/broadleaf_2.glb"}
    # Without --format the same trees as glb: the run finds them made from the same parameters.
    assert broadleaf.replace("--format glb ", "") in the(FORMS_BROADLEAF_DEFAULT_FORMAT)[0].text
    args, proc = run_example(the(FORMS_BROADLEAF_DEFAULT_FORMAT)[0].text, cwd, home)
    assert files_of_run(args, cwd) <= expected and files_in(cwd) == expected
    assert proc.stderr.count("skipped (exists, made from the same parameters)") == 2, proc.stderr
    seven = the(FORMS_SEED_7)
    assert {e.page for e in seven} == {"README.md"} and len(seven) == 2
    assert len({tuple(arguments(e.text)) for e in seven}) == 1     # the same in each form
    args, _ = run_example(seven[0].text, cwd, home)
    expected |= files_of_run(args, cwd)
    assert files_in(cwd) == expected
    assert {"out/trees/default_7.glb", "out/trees/default_7.fbx",
            "out/trees/.default_7.fbx.treegen.json"} <= expected
    # README plays the tree it wrote: `treegen view out/trees/default_7.glb`.
    viewed = re.findall(r"`treegen view (\S+)`", page("README.md"))
    assert viewed and all(v in expected for v in viewed), viewed
    # The checkout form writes into a folder that .gitignore ignores.
    ignored = [line.strip().strip("/") for line in page(".gitignore").splitlines()]
    for e in examples():
        if "-m treegen_addon" in e.text:
            out = option(arguments(e.text), "--out")
            assert out and Path(out).parts[0] in ignored, (str(e), "writes into the checkout")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_view_prints_the_documented_line(folders):
    """`treegen view tree.glb --no-browser --port 8000` prints the line shown under it (here
    on a free port; the file is only served when the page asks for it, so any .glb file
    name will do for the line)."""
    cwd, home = folders
    (example,) = the(VIEW)
    (shown,) = re.findall(r"^ {4}(treegen view: .*)$", page("docs/cli.md"), re.M)
    port = free_port()
    args = replace_option(arguments(example.text), "--port", str(port))
    (cwd / "tree.glb").write_bytes(b"glTF")
    proc = subprocess.Popen([sys.executable, "-m", "treegen_addon", *args], cwd=cwd,
                            env=dict(env(), PWD=str(cwd)),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        sel = selectors.DefaultSelector()
        sel.register(proc.stdout, selectors.EVENT_READ)
        assert sel.select(timeout=60), "treegen view printed nothing within 60 s"
        line = proc.stdout.readline().rstrip("\n")
    finally:
        proc.terminate()
        proc.wait(timeout=30)
    assert line == shown.replace(":8000/", f":{port}/"), (line, shown, proc.stderr.read())


def test_example_game_batch(folders):
    """Twenty broadleaf trees with three levels of detail and at most 64 bones each."""
    cwd, home = folders
    (example,) = the(GAME_BATCH)
    args, _ = run_example(example.text, cwd, home)
    assert files_in(cwd) == files_of_run(args, cwd)
    doc = manifest(cwd / "assets/trees/manifest.json")
    assert [t["name"] for t in doc["trees"]] == ["oak_001", "oak_002"]
    assert "three levels of detail and at most 64 bones" in prose("docs/cli.md")
    for tree in doc["trees"]:
        counts = tree["counts"]
        assert counts["bones"] == counts["armature_bones"] == 64
        assert [lod["object"] for lod in counts["lods"]] == ["Tree_LOD0", "Tree_LOD1", "Tree_LOD2"]


def test_example_weather_clips(folders):
    """Trees with every animation clip: each its own glTF animation, in the order asked."""
    cwd, home = folders
    (example,) = the(WEATHER_CLIPS)
    args, _ = run_example(example.text, cwd, home)
    assert files_in(cwd) == files_of_run(args, cwd) == {"weather/lab_tree_1.glb",
                                                        "weather/lab_tree_2.glb"}
    for name in files_in(cwd):
        animations = [a["name"] for a in glb_json(cwd / name)["animations"]]
        assert animations == ["Calm", "Breeze", "Storm", "Grow"], name


def test_example_user_preset_file(folders):
    """Fifty variations of your own preset file, numbered from 1, the seeds from 1000."""
    cwd, home = folders
    (example,) = the(USER_PRESET)
    (home / "presets").mkdir()
    shutil.copy(presets.builtin_dir() / "birch.json", home / "presets" / "my_birch.json")
    args, proc = run_example(example.text, cwd, home)
    assert files_in(cwd) == files_of_run(args, cwd) == {"birch/birch_01.glb", "birch/birch_02.glb"}
    for seed in (1000, 1001):                       # the seeds from 1000
        record = glb_json(cwd / f"birch/birch_{seed - 999:02d}.glb")["asset"]["extras"][
            "treegen"]
        assert record["params"]["seed"] == seed


def test_example_parameter_file(folders):
    """A parameter file plus overrides, no wind, as a .blend: ``{preset}`` is the file's
    stem, and the relative image path is made absolute."""
    cwd, home = folders
    (example,) = the(PARAMS_FILE)
    (cwd / "base.json").write_text(json.dumps({"max_iteration_count": 14}))
    write_png(cwd / "textures" / "needles.png")
    inputs = files_in(cwd)
    args, _ = run_example(example.text, cwd, home)
    assert files_in(cwd) == inputs | files_of_run(args, cwd)
    assert "work/base_1.blend" in files_of_run(args, cwd)
    record = json.loads((cwd / "work/.base_1.blend.treegen.json").read_text())
    assert record["params"]["branch_resolution"] == 12
    assert record["params"]["max_iteration_count"] == 14
    assert record["params"]["wind_enabled"] is False
    assert record["params"]["leaf_image"] == str((cwd / "textures/needles.png").resolve())


def test_example_grove_beside_a_wall(folders):
    """Nine spruces grown together beside a wall, one file per tree: each is its own rig."""
    cwd, home = folders
    (example,) = the(GROVE)
    wall = cwd / "wall.obj"   # 16 m long, 12 m high, 4 m from the grove's centre (Y up)
    corners = [(x, y, z) for y in (0.0, 12.0) for z in (-8.0, 8.0) for x in (-4.2, -4.0)]
    wall.write_text("".join(f"v {x} {y} {z}\n" for x, y, z in corners)
                    + "f 1 2 4 3\nf 5 7 8 6\nf 1 5 6 2\nf 3 4 8 7\nf 1 3 7 5\nf 2 6 8 4\n")
    args, _ = run_example(example.text, cwd, home)
    assert files_in(cwd) == files_of_run(args, cwd) | {"wall.obj"}
    assert len(files_of_run(args, cwd)) == 9
    from treegen_addon.core.grove import build_grove
    from treegen_addon.formats.obstacle_files import read_obstacles
    params = presets.load_preset("spruce").replace(
        light=True, grove_columns=3, grove_rows=3, grove_files="per_tree", seed=5,
        wind_period=2.0)
    grove = build_grove(params, read_obstacles([wall]))
    for i in (1, 5, 9):
        doc = glb_json(cwd / f"stand/spruce_5_{i}.glb")
        joints = [doc["nodes"][j]["name"] for j in doc["skins"][0]["joints"]]
        assert joints == grove[i - 1][0].bones.names


def test_example_shell_script(folders):
    """The shell script's run: status 0 ("all trees written"), nothing printed with --quiet."""
    cwd, home = folders
    (example,) = the(SCRIPT)
    assert "0) echo \"all trees written\"" in page("docs/cli.md")
    args, proc = run_example(example.text, cwd, home)
    assert files_in(cwd) == files_of_run(args, cwd)
    assert proc.stderr.strip() == "" and proc.stdout.strip() == ""
    assert manifest(cwd / "forest/manifest.json")["summary"]["written"] == MAX_TREES


def test_shards_merge_and_only_missing(folders):
    """GNU parallel's shards (two here), `manifest merge` (refused while a shard is missing),
    then `--only-missing` against the merged manifest, which finds nothing left to build."""
    cwd, home = folders
    (shard,) = the(PARALLEL_SHARD)
    merges = the(MERGE)
    assert len({e.text for e in merges}) == 1       # the same merge twice in docs/cli.md
    (rest,) = the(ONLY_MISSING)
    expected = set()

    def run_shard(k):
        text = shard.text.replace("{}/8", f"{k}/2").replace("{}", str(k))
        args, _ = run_example(text, cwd, home)
        return files_of_run(args, cwd)

    expected |= run_shard(1)
    assert files_in(cwd) == expected
    _, proc = run_example(merges[0].text, cwd, home, expect_status=2)
    assert "treegen manifest: error: missing shards: 2/2 (no manifest given for it)" in proc.stderr
    assert files_in(cwd) == expected                # nothing written
    expected |= run_shard(2)
    _, proc = run_example(merges[0].text, cwd, home)
    expected.add("forest/manifest.json")
    assert files_in(cwd) == expected
    merged, example = manifest(cwd / "forest/manifest.json"), documented_manifest()
    shards = [manifest(cwd / f"forest/manifests/shard-{k}.json") for k in (1, 2)]
    # docs/cli.md: the same keys and `shards`; a summary without `carried`.
    assert "one more, `shards`" in prose("docs/cli.md")
    assert "Its summary has no `carried`" in prose("docs/cli.md")
    assert set(merged) == set(example) | {"shards"}
    assert set(merged["summary"]) == set(example["summary"]) - {"carried"}
    assert merged["command"][:3] == ["treegen", "manifest", "merge"]
    assert merged["run"]["shard"] is None
    assert [set(s) for s in merged["shards"]] == [{"shard", "manifest", "command", "summary"}] * 2
    assert [s["summary"] for s in merged["shards"]] == [s["summary"] for s in shards]
    assert merged["summary"]["seconds"] == pytest.approx(
        sum(s["summary"]["seconds"] for s in shards), abs=2e-3)
    args, _ = run_example(rest.text, cwd, home)
    assert files_in(cwd) == expected                # nothing left to build
    again = manifest(cwd / "forest/manifest.json")
    assert again["summary"]["carried"] == MAX_TREES
    assert [t["name"] for t in again["trees"]] == ["conifer_1", "conifer_2"]


def test_example_local_dask_cluster(folders):
    """`--cluster local:N` (one worker here) writes the trees and one manifest."""
    assert importlib.util.find_spec("distributed"), "requirements/ pins dask and distributed"
    cwd, home = folders
    (example,) = the(LOCAL_CLUSTER)
    args, _ = run_example(example.text, cwd, home)
    assert option(args, "--cluster") == "local:1"
    assert files_in(cwd) == files_of_run(args, cwd)
    assert manifest(cwd / "forest/manifest.json")["summary"]["written"] == MAX_TREES


def test_the_manifest_example_is_what_the_program_writes(tmp_path):
    """docs/cli.md's manifest and progress lines come from the run its `command` names."""
    example = documented_manifest()
    proc = treegen(example["command"][1:], tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    doc = manifest(tmp_path / "trees/manifest.json")
    assert list(doc) == list(example)
    for key in ("generator", "command", "preset", "formats", "run", "missing"):
        assert doc[key] == example[key], key
    assert doc["source"].endswith("treegen_addon/presets/lab_tree.json")
    assert doc["out"] == str((tmp_path / "trees").resolve())
    assert list(doc["summary"]) == list(example["summary"])
    assert {k: v for k, v in doc["summary"].items() if k != "seconds"} == {
        k: v for k, v in example["summary"].items() if k != "seconds"}
    (tree, *_), (shown,) = doc["trees"], example["trees"]
    assert list(tree) == list(shown)
    for key in ("index", "name", "preset", "seed", "status", "counts"):
        assert tree[key] == shown[key], key
    assert [list(f) for f in tree["files"]] == [list(f) for f in shown["files"]]
    assert [(f["format"], f["path"], f["status"]) for f in tree["files"]] == [
        (f["format"], f["path"], f["status"]) for f in shown["files"]]
    assert set(tree["params"]) == {f.name for f in field_infos()}
    assert tree["params"]["max_iteration_count"] == shown["params"]["max_iteration_count"]
    # The progress lines shown for the same run (the timings differ).
    block = re.search(r"Progress goes to standard error.*?\n\n(.*?)\n\n", page("docs/cli.md"),
                      re.S).group(1)
    shown_lines = [line.strip() for line in block.splitlines()]
    lines = [line for line in proc.stderr.splitlines() if line.startswith(("[", "treegen:"))]
    assert len(lines) == len(shown_lines)
    for line, shown_line in zip(lines, shown_lines):
        parts = re.split(r"\d+(?:\.\d+)?(?= s\b)", shown_line)      # the timings differ
        assert re.fullmatch(r"[\d.]+".join(map(re.escape, parts)), line), (line, shown_line)


def test_quoted_messages_are_the_programs(tmp_path):
    """The usage error and the failed tree that docs/cli.md quotes."""
    text = page("docs/cli.md")
    (usage,) = re.findall(r"^ {4}(treegen generate: error: --set max_iteration: .*)$", text, re.M)
    proc = treegen(["generate", "--set", "max_iteration=30", "--out", "trees"], tmp_path)
    assert proc.returncode == 2 and proc.stderr.strip().splitlines()[-1] == usage
    assert not (tmp_path / "trees").exists()        # nothing at all is written
    (failed,) = re.findall(r"^ {4}(\[1/2\] default_1  FAILED  .*)$", text, re.M)
    assert failed.endswith("; ...")
    proc = treegen(["generate", "--seeds", "1-2", "--set", "max_nodes=10", "--out", "trees"],
                   tmp_path)
    assert proc.returncode == 1
    assert any(line.startswith(failed[:-len("...")]) for line in proc.stderr.splitlines()), (
        proc.stderr)


def test_params_and_presets_json_keys_are_documented():
    text = prose("docs/cli.md")
    sentence = re.search(r"`--json` prints `\{\"parameters\": \[\.\.\.\]\}`, one object per "
                         r"parameter with (.*?)\. The same facts", text).group(1)
    documented = set(re.findall(r"`(\w+)`", sentence)) - {"crown_shape"}   # an example
    proc = treegen(["params", "--json"], ROOT)
    rows = json.loads(proc.stdout)["parameters"]
    assert {k for row in rows for k in row} == documented
    choices = {row["name"]: row["choices"] for row in rows}
    assert choices["crown_shape"] and choices["max_iteration_count"] == []
    sentence = re.search(r"With `--json` it prints a list of objects with (.*?)\.", text).group(1)
    proc = treegen(["presets", "--json"], ROOT)
    assert {k for row in json.loads(proc.stdout) for k in row} == set(
        re.findall(r"`(\w+)`", sentence))


# --- numbers in prose ------------------------------------------------------------------------

def builtin_presets():
    return [i for i in presets.list_presets(user_dir=ROOT / "docs" / "no-user-presets")
            if i.builtin]


def grown(preset_id: str, **changes):
    return build_tree(presets.load_preset(preset_id).replace(seed=1, **changes))


def test_the_preset_count_in_words():
    count = len(builtin_presets())
    for name in ("README.md", "docs/index.md", "docs/ui.md"):
        words = re.findall(r"\b(\w+) (?:built-in )?species\b", prose(name), re.I)
        numbers = [NUMBER_WORDS[w.lower()] for w in words if w.lower() in NUMBER_WORDS]
        assert numbers and set(numbers) == {count}, (name, words, count)


def test_the_species_lists_follow_the_gallery():
    """README's caption and index.md's list name every built-in species in gallery order."""
    names = [i.name.lower() for i in gallery.ordered(builtin_presets())]
    for name, start, end in (("README.md", "*The built-in species:", "Each is a preset"),
                             ("docs/index.md", "in the order of the gallery below:", ")")):
        text = prose(name)
        text = text[text.index(start) + len(start):]
        text = text[:text.index(end)].lower()
        places = [text.find(n) for n in names]
        assert -1 not in places, (name, [n for n, p in zip(names, places) if p < 0])
        assert places == sorted(places), name


def test_levels_of_detail_triangles():
    m = re.search(r"the broadleaf, seed 1, with `--lod 3`: ([\d,]+), ([\d,]+), ([\d,]+) and "
                  r"([\d,]+) triangles", prose("docs/export.md"))
    shown = [int(g.replace(",", "")) for g in m.groups()]
    made = grown("broadleaf", lod=3).stats["triangles_per_lod"]
    assert made == shown
    assert all(b <= a / 2 for a, b in zip(made, made[1:]))   # at most half the one before


def test_bone_counts_without_a_budget():
    m = re.search(r"at seed 1 without a budget \(`--max-bones 0`;.*?\): (.*?)\. Some limits",
                  prose("docs/export.md"))
    shown = {k: int(v) for k, v in re.findall(r"(\w+) (\d+)", m.group(1))}
    assert len(shown) >= 4
    assert {k: grown(k, max_bones=0).stats["bones"] for k in shown} == shown


def test_small_counts_in_prose():
    default = build_tree(TreeGrowthProperties(seed=1)).stats
    status = re.search(r"`Tree: (\d+) bones, (\d+) vertices, seed 1`", prose("docs/ui.md"))
    assert (int(status.group(1)), int(status.group(2))) == (default["bones"], default["vertices"])
    rig = re.search(r"The Lab Tree's (\d+) bones", prose("docs/index.md"))
    assert int(rig.group(1)) == grown("lab_tree").stats["bones"]


def test_benchmark_tree_sizes():
    """bench/README.md's W-default and W-large sizes at seed 1 (W-huge's takes too long to
    grow here)."""
    source = (ROOT / "bench" / "common.py").read_text(encoding="utf-8")
    call = next(node.value for node in ast.parse(source).body       # LARGE = dict(...)
                if isinstance(node, ast.Assign) and getattr(node.targets[0], "id", "") == "LARGE")
    large = {kw.arg: ast.literal_eval(kw.value) for kw in call.keywords}
    text = prose("bench/README.md")
    for workload, params in (("W-default", {}), ("W-large", large)):
        row = re.search(rf"\| {workload} \|[^|]*seed 1: ([\d,]+) nodes, ([\d,]+) bones", text)
        stats = build_tree(TreeGrowthProperties(seed=1, **{
            k: tuple(v) if isinstance(v, (list, tuple)) else v for k, v in params.items()})).stats
        assert (int(row.group(1).replace(",", "")), int(row.group(2).replace(",", ""))) == (
            stats["nodes"], stats["bones"]), workload


WIND_CHILD = r'''
import json, os, sys
import numpy as np
import bpy
import treegen_addon
from treegen_addon.formats import presets
from treegen_addon.blender import build, preview
bpy.ops.wm.read_factory_settings(use_empty=True)
treegen_addon.register()
scene = bpy.context.scene
arm, model = build.create_tree(bpy.context, presets.load_preset("broadleaf").replace(
    seed=1, wind_model="chapter"),
                               location=(0.0, 0.0, 0.0))
parts = build.tree_parts(arm)
arm.data.pose_position = 'REST'
scene.frame_set(1)
rest = preview.evaluated_points(parts)
arm.data.pose_position = 'POSE'
height = float(rest[:, 2].max())
top = rest[:, 2] >= 0.8 * height
downwind = {}
for frame in sorted(set(range(1, 242, 10)) | set(range(61, 92, 5)) | {181, 201}):
    scene.frame_set(frame)
    moved = preview.evaluated_points(parts)[top] - rest[top]
    downwind[frame] = float(np.median(moved[:, 1]))      # +Y: the default wind_direction
print("RESULT " + json.dumps({"height": height, "downwind": downwind,
                              "wind_direction": list(model.params.wind_direction)}), flush=True)
os._exit(0)
'''


def test_the_crowns_sway_in_the_wind_strip():
    """index.md: the top fifth of the broadleaf (seed 1), in the chapter's wind, moves a
    median LO-HI m downwind at
    frames FIRST-LAST, the furthest, and swings back to within about NEAR m of its rest pose
    at frame BACK."""
    m = re.search(r"at frames (\d+)-(\d+), the furthest, the top fifth of this (\d+) m tree "
                  r"\(seed 1\) is a median ([\d.]+)-([\d.]+) m downwind of its rest pose; it "
                  r"swings back to within about ([\d.]+) m of its rest pose \(at frame (\d+)\)",
                  prose("docs/index.md"))
    first, last, height, lo, hi, near, back = (
        float(g) if "." in g else int(g) for g in m.groups())
    proc = subprocess.run([sys.executable, "-c", textwrap.dedent(WIND_CHILD)], cwd=ROOT,
                          env=env(), capture_output=True, text=True, timeout=TIMEOUT)
    line = next((x for x in proc.stdout.splitlines() if x.startswith("RESULT ")), None)
    assert line, proc.stdout[-2000:] + proc.stderr[-2000:]
    got = json.loads(line[len("RESULT "):])
    assert got["wind_direction"] == [0.0, 1.0, 0.0]
    assert round(got["height"]) == height
    sway = {int(k): v for k, v in got["downwind"].items()}
    window = [v for f, v in sway.items() if first <= f <= last]
    assert lo - 0.05 <= min(window) <= lo + 0.1 and hi - 0.1 <= max(window) <= hi + 0.05, sway
    assert first <= max(sway, key=sway.get) <= last           # the furthest
    assert abs(sway[back]) <= near + 0.05, sway
    assert min(sway, key=lambda f: abs(sway[f])) == back, sway  # the nearest it comes
