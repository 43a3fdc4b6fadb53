"""What every part of the command shares: its name, limits and formats, the usage error
(exit status 2), the parameter fields by name, the user preset folder and TreeGen's version.
No bpy here."""

from __future__ import annotations

from ..formats import presets
from ..formats.version import treegen_version  # noqa: F401 - the command's records name it
from ..formats.tree_task import FORMATS  # noqa: F401 - the formats --format offers
from ..core.params import field_infos

PROG = "treegen"
DEFAULT_NAME = "{preset}_{seed}"
DEFAULT_FORMATS = ("glb",)
DEFAULT_PRESET_LABEL = "default"
NAME_FIELDS = ("preset", "seed", "index")
MAX_TREES = 100_000
MAX_PARAMS_BYTES = presets.MAX_PRESET_BYTES
IMAGE_SUFFIX = "_image"       # parameters holding an image path ("" = generated texture)

# Parameters with an option of their own; the help text, type and range come from the
# field. Everything else is reachable with --set FIELD=VALUE.
FIELD_OPTIONS = {"seed": "--seed", "lod": "--lod", "max_bones": "--max-bones"}
# Bool parameters with a switch of their own, which sets the opposite of the default.
SWITCH_OPTIONS = {"wind_enabled": "--no-wind", "shader_wind": "--shader-wind",
                  "collision": "--collision"}

KIND_METAVAR = {"bool": "true|false", "int": "INT", "float": "NUMBER", "vector": "X,Y,Z",
                "str": "TEXT"}
KIND_TEXT = {"bool": "true or false (also yes/no, on/off, 1/0)", "int": "a whole number",
             "float": "a number", "vector": "three numbers x,y,z", "str": "text",
             "choice": "one of the parameter's choices"}
TRUE_WORDS = {"true", "yes", "on", "1"}
FALSE_WORDS = {"false", "no", "off", "0"}


class UsageError(Exception):
    """Bad input found before anything was written (exit status 2)."""

    def __init__(self, problems):
        self.problems = [problems] if isinstance(problems, str) else list(problems)
        super().__init__("; ".join(self.problems))



def fields_by_name() -> dict:
    return {f.name: f for f in field_infos()}



def user_preset_dir():
    """The installed extension's user preset folder; None (the presets module's default)
    when running from a source checkout or a pip install - without importing bpy then, so
    that usage errors are reported before Blender starts (an installed extension runs
    inside Blender, where bpy is already loaded)."""
    if presets.extension_package() is None:
        return None
    from ..blender.preset_folder import user_preset_dir
    return user_preset_dir()

