"""The package's layers, read from its folder names, and the direction of its imports
(docs/architecture.md). Each layer may import itself and the layers before it:

    core      the engine: plain Python + numpy, no Blender
    formats   bpy-free file formats and presets (glTF JSON, the clip writer, file records)
    blender   the Blender writers and exporters (bpy)
    ui, cli   the two doors: neither imports the other

The package root (``__init__``: Blender's register; ``__main__``: the console command) is
the composition root and may import any layer. The walk reads every import statement,
those inside functions included (an import there runs only on the path that calls it), and
resolves relative imports: an import that resolves to no module of the package is a
violation too.

Inside the engine, the folders are the pipeline's stages, walked the same way: each stage
may import itself and the stages before it, never one after it.

    textures     the generated bark and leaf pictures and their kind tables (needs nothing)
    (the top)    the parameters and the shared model: params, param_values, numbers,
                 clip_list, model, vec3 (the parameters take their kind lists from textures)
    growth       parameters -> the virtual tree (Nodes, Branches)
    geometry     nodes -> skeleton and mesh arrays
    motion       skeleton, nodes, mesh -> the clips' keys and the shader-wind data
    (pipeline)   core/__init__, build, grove: the composition of the stages
"""

from pathlib import Path

import pytest

from tests.helpers import package_imports

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "treegen_addon"
LAYERS = ("core", "formats", "blender", "ui", "cli")
ALLOWED = {"core": {"core"}, "formats": {"core", "formats"},
           "blender": {"core", "formats", "blender"},
           "ui": {"core", "formats", "blender", "ui"},
           "cli": {"core", "formats", "blender", "cli"}}
# Blender's own modules: never below the blender layer.
BLENDER_MODULES = ("bpy", "bpy_extras", "bmesh", "mathutils", "gpu", "addon_utils",
                   "io_scene_gltf2", "io_scene_fbx", "_bpy")
ROOT_MODULES = ("__init__", "__main__")
# The engine's stages in pipeline order; "shared" and "pipeline" are modules at core's top.
CORE_STAGES = ("textures", "shared", "growth", "geometry", "motion", "pipeline")
CORE_SHARED = ("params", "param_values", "numbers", "clip_list", "model", "vec3")
CORE_PIPELINE = ("", "build", "grove")


def layer_of(module: str, package: str) -> str | None:
    """The layer of a module of ``package`` (None for the root modules)."""
    first = module[len(package):].lstrip(".").split(".")[0]
    return None if first in ("", *ROOT_MODULES) else first


def stage_of(module: str, package: str) -> str | None:
    """The engine stage of a module of ``package``'s core (None outside core)."""
    parts = module[len(package):].lstrip(".").split(".")
    if parts[0] != "core":
        return None
    first = parts[1] if len(parts) > 1 else ""
    if first in CORE_PIPELINE:
        return "pipeline"
    if first in CORE_SHARED:
        return "shared"
    return first


def _stage_violations(package_dir: Path, package: str) -> list[str]:
    files = package_imports.modules(package_dir, package)
    found = [f"{m}: {m} is in no stage of core ({', '.join(CORE_STAGES)})"
             for m in files if stage_of(m, package) not in (None, *CORE_STAGES)]
    for imp in package_imports.imports(package_dir, package):
        source = stage_of(imp.module, package)
        if source not in CORE_STAGES:
            continue
        # ``from . import mesh`` names a module; ``from .mesh import f`` a module's name.
        targets = {f"{imp.target}.{n}" if f"{imp.target}.{n}" in files else imp.target
                   for n in imp.names} or {imp.target}
        for target in sorted(targets):
            stage = stage_of(target, package)
            if stage in CORE_STAGES and CORE_STAGES.index(stage) > CORE_STAGES.index(source):
                found.append(f"{imp.module}:{imp.line}: {source} imports {stage} ({target}), "
                             "a later stage")
    return found


def violations(package_dir: Path, package: str) -> list[str]:
    files = package_imports.modules(package_dir, package)
    found = []
    for imp in package_imports.imports(package_dir, package):
        where = f"{imp.module}:{imp.line}"
        source = layer_of(imp.module, package)
        if source is None:
            continue                                   # the composition root
        if source not in LAYERS:
            found.append(f"{where}: {imp.module} is in no layer ({', '.join(LAYERS)})")
            continue
        top = imp.target.split(".")[0]
        if top in BLENDER_MODULES and source in ("core", "formats"):
            found.append(f"{where}: {source} imports {imp.target}")
        if not (imp.target == package or imp.target.startswith(package + ".")):
            continue
        if imp.target not in files and not any(f"{imp.target}.{n}" in files
                                               for n in imp.names):
            found.append(f"{where}: {imp.target} is not a module of the package")
            continue
        targets = {imp.target} if imp.target != package else \
            {f"{package}.{n}" for n in imp.names}
        for target in targets:
            layer = layer_of(target, package)
            if layer is None:
                found.append(f"{where}: {source} imports the package root ({target})")
            elif layer not in ALLOWED[source]:
                found.append(f"{where}: {source} imports {layer} ({target})")
    return found + _stage_violations(package_dir, package)


def test_every_module_is_in_a_layer():
    names = {layer_of(m, "treegen_addon") for m in
             package_imports.modules(PACKAGE, "treegen_addon")}
    assert names - {None} <= set(LAYERS), names


def test_imports_go_down_the_layers_only():
    assert violations(PACKAGE, "treegen_addon") == []


def test_every_engine_module_is_in_a_stage():
    stages = {stage_of(m, "treegen_addon") for m in
              package_imports.modules(PACKAGE, "treegen_addon")}
    assert stages - {None} == set(CORE_STAGES), stages


def _package(tmp_path, files: dict) -> Path:
    pkg = tmp_path / "pkg"
    for name, text in {"__init__.py": "", **files}.items():
        (pkg / name).parent.mkdir(parents=True, exist_ok=True)
        (pkg / name).write_text(text)
    for folder in (*LAYERS, "core/growth", "core/geometry", "core/motion", "core/textures"):
        (pkg / folder).mkdir(parents=True, exist_ok=True)
        (pkg / folder / "__init__.py").touch()
    return pkg


@pytest.mark.parametrize("files, problem", [
    # The bug this test was written for: cli/common.py asked for ".ui.preset_paths".
    ({"cli/common.py": "def f():\n    from .ui.preset_paths import user_dir\n",
      "ui/preset_paths.py": "user_dir = 1\n"},
     "pkg.cli.common:2: pkg.cli.ui.preset_paths is not a module of the package"),
    ({"cli/common.py": "def f():\n    from ..ui.preset_paths import user_dir\n",
      "ui/preset_paths.py": "user_dir = 1\n"},
     "pkg.cli.common:2: cli imports ui (pkg.ui.preset_paths)"),
    ({"ui/ops.py": "from .. import cli\n"}, "pkg.ui.ops:1: ui imports cli (pkg.cli)"),
    ({"core/growth/grow.py": "import bpy\n"}, "pkg.core.growth.grow:1: core imports bpy"),
    ({"formats/gltf.py": "def f():\n    from mathutils import Vector\n"},
     "pkg.formats.gltf:2: formats imports mathutils"),
    ({"core/growth/grow.py": "from ...blender import mesh\n", "blender/mesh.py": ""},
     "pkg.core.growth.grow:1: core imports blender (pkg.blender)"),
    ({"blender/mesh.py": "from .. import __main__\n", "__main__.py": ""},
     "pkg.blender.mesh:1: blender imports the package root (pkg.__main__)"),
    ({"tools.py": "import os\n"},
     "pkg.tools:1: pkg.tools is in no layer (core, formats, blender, ui, cli)"),
    # The back-arrows the stages were made to end: shading reading the mesh's frond size,
    # smooth joints reading the shader wind's arc lengths.
    ({"core/growth/surroundings.py": "from ..geometry.mesh import frond_sizes\n",
      "core/geometry/mesh.py": "frond_sizes = 1\n"},
     "pkg.core.growth.surroundings:1: growth imports geometry (pkg.core.geometry.mesh), "
     "a later stage"),
    ({"core/geometry/skin.py": "from ..motion import vertex_wind\n",
      "core/motion/vertex_wind.py": ""},
     "pkg.core.geometry.skin:1: geometry imports motion (pkg.core.motion.vertex_wind), "
     "a later stage"),
    ({"core/model.py": "def f():\n    from .build import build_tree\n", "core/build.py": ""},
     "pkg.core.model:2: shared imports pipeline (pkg.core.build), a later stage"),
    ({"core/textures/bark.py": "from .. import params\n", "core/params.py": ""},
     "pkg.core.textures.bark:1: textures imports shared (pkg.core.params), a later stage"),
    ({"core/helpers.py": ""}, "pkg.core.helpers: pkg.core.helpers is in no stage of core "
     "(textures, shared, growth, geometry, motion, pipeline)"),
])
def test_the_walk_finds_each_kind_of_violation(tmp_path, files, problem):
    assert violations(_package(tmp_path, files), "pkg") == [problem]


def test_the_tools_do_not_import_the_test_suite():
    """tools/ (the manual's renders, the outline table) runs without tests/: what a tool and a
    test share lives in the package (a wall's triangles: formats.obstacle_files.box_triangles)."""
    found = [f"{imp.module}:{imp.line}: imports {imp.target}"
             for imp in package_imports.imports(ROOT / "tools", "tools")
             if imp.target.split(".")[0] == "tests"]
    assert found == []
