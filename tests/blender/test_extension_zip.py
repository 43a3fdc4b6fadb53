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

ROOT = Path(__file__).resolve().parents[2]
BUILDER = ROOT / "tools" / "build_extension.py"
MODULE = "bl_ext.user_default.treegen"
RESULT_MARK = "TREEGEN_RESULT "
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
        presets = importlib.import_module(module + ".treegen_addon.presets")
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


@pytest.fixture(scope="module")
def installed(built_zip, tmp_path_factory):
    """The facts the child process gathered while installing and using the zip."""
    base = tmp_path_factory.mktemp("blender_user")
    user, home, cwd = base / "user", base / "home", base / "cwd"
    for d in (user, home, cwd):
        d.mkdir()
    (cwd / "child.py").write_text(CHILD)
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "TREEGEN_PRESET_DIR") and not k.startswith("BLENDER_")}
    env.update(BLENDER_USER_RESOURCES=str(user), HOME=str(home))
    proc = subprocess.run([sys.executable, "child.py", str(built_zip), MODULE],
                          capture_output=True, text=True, timeout=TIMEOUT, cwd=cwd, env=env)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith(RESULT_MARK)]
    assert proc.returncode == 0 and lines, (
        f"child exited {proc.returncode}\n{proc.stdout[-4000:]}\n{proc.stderr[-4000:]}")
    facts = json.loads(lines[-1][len(RESULT_MARK):])
    assert "error" not in facts, facts["error"] + "\n" + proc.stderr[-4000:]
    facts["_user"] = str(user)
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
