"""The built extension zip, the artifact users install: built with the same builder as
``make build``, installed into a fresh Blender user folder, enabled, used, disabled.

Blender reads BLENDER_USER_RESOURCES when it starts, so the install runs in a child process
(this venv's Python, which has bpy) with the variable pointing at a temporary folder. The
child runs outside the repository, so only the installed copy of TreeGen can be imported.
"""

import json
import os
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import pytest

from tests.helpers import browser, cli, package_imports
from tests.helpers.cli import RESULT_MARK, ROOT, child_result
from tests.helpers.gltf import validate_one
from treegen_addon.core.params import field_infos

BUILDER = ROOT / "tools" / "build_extension.py"
MODULE = "bl_ext.user_default.treegen"
TIMEOUT = 180

CHILD = textwrap.dedent(r'''
    import importlib, importlib.util, json, os, sys, traceback

    zip_path, module = sys.argv[1], sys.argv[2]
    facts = {}

    def operator_exists(name):
        import bpy
        try:
            getattr(bpy.ops.object, name).get_rna_type()
        except KeyError:
            return False
        return True

    def state(pkg):
        import bpy
        panels = importlib.import_module(module + ".treegen_addon.ui.panels")
        draw_funcs = getattr(bpy.types.VIEW3D_MT_add.draw, "_draw_funcs", None) or []
        return {
            "operator": operator_exists("treegen_add"),
            "Object.treegen": hasattr(bpy.types.Object, "treegen"),
            "add menu entries": sum(f is panels.draw_add_menu for f in draw_funcs),
            "enabled": module in bpy.context.preferences.addons,
        }

    try:
        # Before bpy starts: the source checkout must not be importable.
        facts["source importable"] = importlib.util.find_spec("treegen_addon") is not None
        import bpy
        facts["version"] = list(bpy.app.version)
        facts["user resources"] = bpy.utils.resource_path('USER')

        facts["install"] = sorted(bpy.ops.extensions.package_install_files(
            filepath=zip_path, repo="user_default", enable_on_install=True))
        pkg = importlib.import_module(module)
        facts["module file"] = pkg.__file__
        facts["enabled"] = state(pkg)

        preset_paths = importlib.import_module(module + ".treegen_addon.ui.preset_paths")
        presets = importlib.import_module(module + ".treegen_addon.formats.presets")
        facts["extension package"] = presets.extension_package()
        facts["user preset dir"] = preset_paths.user_preset_dir()
        facts["builtin presets"] = sorted(
            p.id for p in presets.list_presets(user_dir=preset_paths.user_preset_dir())
            if p.builtin)

        for ob in list(bpy.data.objects):  # the factory startup's cube, camera and light
            bpy.data.objects.remove(ob)
        facts["treegen_add"] = sorted(bpy.ops.object.treegen_add(seed=5))
        facts["objects"] = {
            ob.name: {"type": ob.type, "parent": ob.parent.name if ob.parent else None,
                      "bones": len(ob.data.bones) if ob.type == 'ARMATURE' else None,
                      "is_tree": ob.treegen.is_tree if ob.type == 'ARMATURE' else None}
            for ob in bpy.data.objects}
        facts["active"] = bpy.context.active_object.name
        # The generated textures went into the extension's own user folder.
        store = importlib.import_module(module + ".treegen_addon.blender.texture_store")
        facts["texture dir"] = store.folder()
        facts["texture entries"] = sorted(
            os.path.splitext(n)[1] for n in os.listdir(store.folder()))

        # Live editing reads its threshold from the add-on preferences of the install.
        live = importlib.import_module(module + ".treegen_addon.ui.live")
        prefs = bpy.context.preferences.addons[module].preferences
        facts["live threshold"] = prefs.live_rebuild_threshold
        prefs.live_rebuild_threshold = 30.0  # the first (cold) build may pass 0.1 s
        tree = bpy.context.active_object
        bones = len(tree.data.bones)
        tree.treegen.max_iteration_count = 12
        facts["live edit"] = {"threshold read": live.threshold_seconds(),
                              "pending": live.pending(tree) is not None,
                              "rebuilt": len(tree.data.bones) != bones}

        facts["save_preset"] = sorted(bpy.ops.object.treegen_save_preset(name="zip_test"))
        facts["user presets on disk"] = sorted(os.listdir(preset_paths.user_preset_dir()))

        facts["disable"] = sorted(bpy.ops.preferences.addon_disable(module=module))
        facts["disabled"] = state(pkg)
        facts["enable again"] = sorted(bpy.ops.preferences.addon_enable(module=module))
        facts["enabled again"] = state(pkg)
        bpy.ops.preferences.addon_disable(module=module)
        facts["disabled again"] = state(pkg)
    except BaseException:
        facts["error"] = traceback.format_exc()
    print("''' + RESULT_MARK + r'''" + json.dumps(facts), flush=True)
''')


def run_builder(output_dir: Path) -> subprocess.CompletedProcess:
    """What ``make build`` runs, with the output into ``output_dir``."""
    return subprocess.run(
        [sys.executable, str(BUILDER), "--source-dir", str(ROOT), "--output-dir",
         str(output_dir)],
        capture_output=True, text=True, timeout=TIMEOUT, cwd=ROOT)


@pytest.fixture(scope="module")
def built_zip(tmp_path_factory):
    out = tmp_path_factory.mktemp("dist")
    proc = run_builder(out)
    assert proc.returncode == 0, f"build failed:\n{proc.stdout}\n{proc.stderr}"
    zips = list(out.glob("*.zip"))
    assert [z.name for z in zips] == ["treegen-0.1.0.zip"]
    return zips[0]


def user_env(user: Path, home: Path) -> dict:
    """The environment of a Blender whose user folder is ``user`` (and home ``home``): no
    checkout on the path, no preset or texture cache folder or Blender variables of this
    process."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "TREEGEN_PRESET_DIR", "TREEGEN_CACHE_DIR")
           and not k.startswith("BLENDER_")}
    env.update(BLENDER_USER_RESOURCES=str(user), HOME=str(home))
    return env


@pytest.fixture(scope="module")
def installed(built_zip, tmp_path_factory):
    """The facts the child process gathered while installing and using the zip."""
    base = tmp_path_factory.mktemp("blender_user")
    user, home, cwd = base / "user", base / "home", base / "cwd"
    for d in (user, home, cwd):
        d.mkdir()
    (cwd / "child.py").write_text(CHILD)
    env = user_env(user, home)
    proc = subprocess.run([sys.executable, "child.py", str(built_zip), MODULE],
                          capture_output=True, text=True, timeout=TIMEOUT, cwd=cwd, env=env)
    facts = child_result(proc)
    assert proc.returncode == 0, (
        f"child exited {proc.returncode}\n{proc.stdout[-4000:]}\n{proc.stderr[-4000:]}")
    assert "error" not in facts, facts["error"] + "\n" + proc.stderr[-4000:]
    facts["_user"], facts["_env"] = str(user), env
    return facts


def test_zip_holds_the_addon_and_nothing_else(built_zip):
    with zipfile.ZipFile(built_zip) as zf:
        names = set(zf.namelist())
    assert {"blender_manifest.toml", "__init__.py", "LICENSE",
            "treegen_addon/__init__.py", "treegen_addon/ui/__init__.py"} <= names
    for preset in (ROOT / "treegen_addon" / "presets").glob("*.json"):
        assert preset.relative_to(ROOT).as_posix() in names
    assert {n.split("/")[0] for n in names} == {
        "blender_manifest.toml", "__init__.py", "LICENSE", "treegen_addon"}
    assert not [n for n in names if "__pycache__" in n or n.endswith(".pyc")]


def test_builder_fails_on_an_invalid_manifest(tmp_path):
    src = tmp_path / "src"
    src.mkdir()
    (src / "__init__.py").write_text("def register(): pass\ndef unregister(): pass\n")
    manifest = (ROOT / "blender_manifest.toml").read_text()
    assert '"Rigging"' in manifest
    (src / "blender_manifest.toml").write_text(manifest.replace('"Rigging"', '"Trees"'))
    proc = subprocess.run(
        [sys.executable, str(BUILDER), "--source-dir", str(src), "--output-dir",
         str(tmp_path / "dist")], capture_output=True, text=True, timeout=TIMEOUT)
    assert proc.returncode != 0
    # refused for the tag, not for some other reason
    assert 'invalid tag "Trees"' in proc.stdout + proc.stderr, proc.stdout + proc.stderr
    assert "does not validate" in proc.stderr
    assert not list((tmp_path / "dist").glob("*.zip"))


def test_installed_from_the_zip_into_the_temporary_user_folder(installed):
    assert installed["source importable"] is False
    assert installed["user resources"].startswith(installed["_user"])
    assert installed["install"] == ["FINISHED"]
    assert Path(installed["module file"]).is_relative_to(installed["_user"])
    assert installed["enabled"] == {"operator": True, "Object.treegen": True,
                                    "add menu entries": 1, "enabled": True}


def test_add_tree_from_the_installed_extension(installed):
    assert installed["treegen_add"] == ["FINISHED"]
    objects = installed["objects"]
    assert objects["Tree"]["type"] == "ARMATURE"
    assert objects["Tree"]["bones"] > 0
    assert objects["Tree"]["is_tree"] is True
    assert objects["Tree_Mesh"] == {"type": "MESH", "parent": "Tree", "bones": None,
                                    "is_tree": None}
    assert installed["active"] == "Tree"


def test_textures_are_kept_in_the_extensions_user_folder(installed):
    folder = Path(installed["texture dir"])
    assert folder.is_relative_to(installed["_user"]) and folder.name == "textures"
    # The bark's three maps, the leaves' two and the leaf share: a payload and a header each.
    entries = installed["texture entries"]
    assert set(entries) == {".bin", ".json"} and entries.count(".bin") == entries.count(".json")
    assert entries.count(".bin") >= 6


def test_live_editing_uses_the_installed_extensions_preferences(installed):
    assert installed["live threshold"] == pytest.approx(0.1)
    assert installed["live edit"] == {"threshold read": 30.0, "pending": False,
                                      "rebuilt": True}


def test_presets_of_the_installed_extension(installed, built_zip):
    assert installed["extension package"] == MODULE
    preset_dir = Path(installed["user preset dir"])
    assert preset_dir.is_relative_to(installed["_user"])
    assert preset_dir.name == "presets"
    assert installed["save_preset"] == ["FINISHED"]
    assert installed["user presets on disk"] == ["zip_test.json"]
    with zipfile.ZipFile(built_zip) as zf:
        shipped = sorted(Path(n).stem for n in zf.namelist()
                         if n.startswith("treegen_addon/presets/") and n.endswith(".json"))
    assert installed["builtin presets"] == shipped


def test_disable_and_enable_the_installed_extension(installed):
    off = {"operator": False, "Object.treegen": False, "add menu entries": 0, "enabled": False}
    on = {"operator": True, "Object.treegen": True, "add menu entries": 1, "enabled": True}
    assert installed["disable"] == ["FINISHED"]
    assert installed["disabled"] == off
    assert installed["enable again"] == ["FINISHED"]
    assert installed["enabled again"] == on
    assert installed["disabled again"] == off


# --- the registered `treegen` command of the installed extension --------------------------

# One child process per command, as `blender -b -c treegen ARGS` runs it: Blender starts with
# the user folder where the zip was installed, enables the extension (whose register() calls
# bpy.utils.register_cli_command), and calls the registered function with ARGS.
COMMAND_CHILD = textwrap.dedent(r"""
    import json, os, sys
    module, argv = sys.argv[1], json.loads(sys.argv[2])
    import bpy
    registered = {}
    original = bpy.utils.register_cli_command

    def capture(name, function):
        registered[name] = function
        return original(name, function)

    bpy.utils.register_cli_command = capture
    bpy.ops.preferences.addon_enable(module=module)
    code = registered["treegen"](argv)
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code if isinstance(code, int) else 1)
""")

# Every module of the installed package imported by its installed name, and every relative
# import (inside functions too) resolved against that name.
IMPORTS_CHILD = textwrap.dedent(r"""
    import importlib, json, sys
    from pathlib import Path
    module, helpers, mark = sys.argv[1], sys.argv[2], sys.argv[3]
    sys.path.insert(0, helpers)
    import bpy
    import package_imports
    pkg = importlib.import_module(module)
    root = Path(pkg.__file__).parent / "treegen_addon"
    name = module + ".treegen_addon"
    failed = {}
    for mod in package_imports.modules(root, name):
        try:
            importlib.import_module(mod)
        except Exception as err:
            failed[mod] = f"{type(err).__name__}: {err}"
    print(mark + json.dumps({
        "modules": len(package_imports.modules(root, name)), "failed": failed,
        "unresolved": package_imports.unresolved(root, name), "installed at": str(root)}),
        flush=True)
""")


INSTALLED = r'''
    import importlib, json, os, sys, traceback
    zip_path, out = sys.argv[1], sys.argv[2]
    facts = {}
    try:
        import bpy
        registered = []
        real_register, real_unregister = bpy.utils.register_cli_command, bpy.utils.unregister_cli_command
        def register_cli_command(name, fn):
            handle = real_register(name, fn)
            registered.append((name, fn, handle))
            return handle
        def unregister_cli_command(handle):
            ours = [name for name, fn, h in registered if h is handle]
            if ours:  # (other add-ons' commands, e.g. bl_pkg's "extension", go too)
                facts.setdefault("unregistered", []).extend(ours)
            return real_unregister(handle)
        bpy.utils.register_cli_command = register_cli_command
        bpy.utils.unregister_cli_command = unregister_cli_command
        facts["install"] = sorted(bpy.ops.extensions.package_install_files(
            filepath=zip_path, repo="user_default", enable_on_install=True))
        facts["registered"] = [name for name, fn, handle in registered]
        name, main, handle = registered[0]
        facts["main module"] = main.__module__
        # What `blender -b -c treegen generate ...` calls. read_factory_settings inside
        # disables the extension (and unregisters the command) while it runs.
        facts["status"] = main(["generate", "--out", out, "--set", "wind_period=2",
                                "--format", "glb", "--quiet"])
        facts["files"] = sorted(os.listdir(out))
    except BaseException:
        facts["error"] = traceback.format_exc()
    print("TREEGEN_RESULT " + json.dumps(facts), flush=True)
    os._exit(0)
'''


def test_command_registered_by_the_installed_extension(built_zip, tmp_path):
    user, home, cwd, out = (tmp_path / n for n in ("user", "home", "cwd", "out"))
    for d in (user, home, cwd):
        d.mkdir()
    proc = subprocess.run([sys.executable, "-c", textwrap.dedent(INSTALLED), str(built_zip),
                           str(out)], capture_output=True, text=True, timeout=cli.TIMEOUT,
                          cwd=cwd, env=user_env(user, home))
    facts = child_result(proc)
    assert "error" not in facts, facts["error"]
    assert facts["install"] == ["FINISHED"]
    assert facts["registered"] == ["treegen"]
    assert facts["main module"] == "bl_ext.user_default.treegen.treegen_addon.cli"
    assert facts["status"] == 0
    assert facts["files"] == ["default_1.glb"]
    # read_factory_settings disabled the extension while the command ran: its unregister
    # step removed the command with the handle it got.
    assert facts.get("unregistered") == ["treegen"]
    report = validate_one(out / "default_1.glb")
    assert (report["errors"], report["warnings"]) == (0, 0), report["messages"]


def treegen_installed(installed, *args, cwd) -> subprocess.CompletedProcess:
    """The installed extension's registered command with ``args``."""
    return subprocess.run(_command_line(cwd, *args), capture_output=True, text=True,
                          timeout=TIMEOUT, cwd=cwd, env=installed["_env"])


def _command_line(cwd, *args) -> list:
    script = Path(cwd) / "command_child.py"
    script.write_text(COMMAND_CHILD)
    return [sys.executable, str(script), MODULE, json.dumps([str(a) for a in args])]


def _ok(proc: subprocess.CompletedProcess) -> subprocess.CompletedProcess:
    assert proc.returncode == 0, (f"exit {proc.returncode}\n{proc.stdout[-3000:]}\n"
                                  f"{proc.stderr[-3000:]}")
    return proc


# A small tree: the commands are what is tested, not the growth.
SMALL = ["--set", "max_iteration_count=8", "--set", "wind_period=2", "--quiet"]


def test_every_module_imports_by_its_installed_name(installed, tmp_path):
    (tmp_path / "child.py").write_text(IMPORTS_CHILD)
    proc = subprocess.run([sys.executable, "child.py", MODULE,
                           str(Path(package_imports.__file__).parent), RESULT_MARK],
                          capture_output=True, text=True, timeout=TIMEOUT, cwd=tmp_path,
                          env=installed["_env"])
    facts = child_result(proc)
    assert Path(facts["installed at"]).is_relative_to(installed["_user"])
    expected = len(package_imports.modules(ROOT / "treegen_addon", "treegen_addon"))
    assert facts["modules"] == expected
    assert facts["failed"] == {}
    assert facts["unresolved"] == []


def test_installed_command_lists_presets_and_parameters(installed, tmp_path, built_zip):
    presets = _ok(treegen_installed(installed, "presets", cwd=tmp_path)).stdout
    with zipfile.ZipFile(built_zip) as zf:
        shipped = sorted(Path(n).stem for n in zf.namelist()
                         if n.startswith("treegen_addon/presets/") and n.endswith(".json"))
    listed = [ln.split()[0] for ln in presets.splitlines() if ln.strip()]
    # the built-in presets, then the one the first child saved through the UI
    assert listed == shipped + ["zip_test"], presets
    params = json.loads(_ok(treegen_installed(installed, "params", "--json",
                                              cwd=tmp_path)).stdout)
    # every parameter of the dataclass, in its order
    assert [p["name"] for p in params["parameters"]] == [f.name for f in field_infos()]


def test_installed_command_generates_from_a_builtin_preset(installed, tmp_path):
    out = tmp_path / "out"
    _ok(treegen_installed(installed, "generate", "--preset", "oak", "--seed", "2", *SMALL,
                          "--format", "glb", "--out", out, "--manifest", tmp_path / "m.json",
                          cwd=tmp_path))
    assert sorted(p.name for p in out.iterdir()) == ["oak_2.glb"]
    doc = json.loads((tmp_path / "m.json").read_text())
    assert doc["preset"] == "oak"
    assert [(t["name"], t["status"]) for t in doc["trees"]] == [("oak_2", "written")]


def test_installed_command_uses_a_preset_saved_in_the_ui(installed, tmp_path):
    out = tmp_path / "out"
    _ok(treegen_installed(installed, "generate", "--preset", "zip_test", "--seed", "3",
                          "--format", "glb", "--out", out, "--manifest", tmp_path / "m.json",
                          "--quiet", cwd=tmp_path))
    assert sorted(p.name for p in out.iterdir()) == ["zip_test_3.glb"]
    # the parameters of the tree the first child live-edited (12 iterations) and saved
    doc = json.loads((tmp_path / "m.json").read_text())
    assert doc["trees"][0]["params"]["max_iteration_count"] == 12


def test_installed_command_shards_merges_and_resumes(installed, tmp_path):
    out = tmp_path / "out"
    run = ["generate", "--preset", "zip_test", "--seeds", "1-3", *SMALL, "--format", "glb",
           "--out", out]
    for k in (1, 2):
        _ok(treegen_installed(installed, *run, "--shard", f"{k}/2", "--manifest",
                              tmp_path / f"shard{k}.json", cwd=tmp_path))
    names = ["zip_test_1", "zip_test_2", "zip_test_3"]
    assert sorted(p.name for p in out.iterdir()) == [f"{n}.glb" for n in names]
    _ok(treegen_installed(installed, "manifest", "merge", tmp_path / "all.json",
                          tmp_path / "shard1.json", tmp_path / "shard2.json", cwd=tmp_path))
    merged = json.loads((tmp_path / "all.json").read_text())
    assert [t["name"] for t in merged["trees"]] == names

    # A lost tree: --only-missing builds it alone and carries the others over.
    (out / "zip_test_2.glb").unlink()
    kept = {p.name: p.stat().st_mtime_ns for p in out.iterdir()}
    merged["trees"] = [t for t in merged["trees"] if t["name"] != "zip_test_2"]
    (tmp_path / "all.json").write_text(json.dumps(merged))
    _ok(treegen_installed(installed, *run, "--only-missing", tmp_path / "all.json",
                          "--manifest", tmp_path / "resumed.json", cwd=tmp_path))
    resumed = json.loads((tmp_path / "resumed.json").read_text())["summary"]
    # (the summary counts the carried trees among the written ones)
    assert (resumed["trees"], resumed["written"], resumed["carried"]) == (3, 3, 2), resumed
    assert (out / "zip_test_2.glb").is_file()
    assert {n: t for n, t in ((p.name, p.stat().st_mtime_ns) for p in out.iterdir())
            if n != "zip_test_2.glb"} == kept


def test_installed_command_views_a_tree_in_the_browser(installed, tmp_path):
    three = ROOT / "node_modules" / "three"
    assert (three / "build" / "three.module.js").is_file(), "run `npm ci` (make test does)"
    out, check = tmp_path / "out", tmp_path / "check"
    _ok(treegen_installed(installed, "generate", "--seed", "4", *SMALL, "--format", "glb",
                          "--name", "tree", "--out", out, cwd=tmp_path))
    status, stdout, stderr, chrome_log = browser.play(
        _command_line(tmp_path, "view", out / "tree.glb", "--no-browser", "--check", check,
                      "--three", three, "--timeout", 120),
        installed["_env"], tmp_path, 120, cwd=tmp_path)
    assert status == 0, f"{stdout}\n{stderr}\n{chrome_log[-2000:]}"
    report = json.loads((check / "report.json").read_text())
    assert report["loaded"] is True and report["errors"] == []
    assert report["bones"] > 0
