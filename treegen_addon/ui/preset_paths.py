"""Where presets live inside Blender, and the preset list as an enum for the UI."""

from __future__ import annotations

import os

from ..formats import presets
from ..blender.preset_folder import user_preset_dir
from ..core import TreeGrowthProperties

# Blender needs Python to keep the strings of a dynamic enum alive; the last list is held here.
_enum_cache = []


DEFAULTS_ID = "NONE"


# The preset list, read once and kept: the menus ask for their items on every redraw, and
# reading every preset file each time cost 5 ms a draw. It is read again when the user
# folder's preset files change (one listing of the folder, no file opened: a preset saved,
# deleted, edited or copied in from outside changes a name, size or mtime) and after Save
# Preset or Delete Preset (forget_preset_list: a save within the file system's timestamp
# tick that kept the size would otherwise go unseen). The built-in presets ship with the
# extension and do not change while it runs.
_listing = {"stamp": None, "infos": []}


def _folder_stamp(folder: str):
    try:
        with os.scandir(folder) as entries:
            stats = [(e.name, e.stat()) for e in entries if e.name.endswith(presets.SUFFIX)]
        files = sorted((name, st.st_mtime_ns, st.st_size) for name, st in stats)
    except OSError:
        files = None
    return folder, files


def preset_infos() -> list:
    """The built-in and user presets (``presets.list_presets``), cached as described above."""
    folder = user_preset_dir()
    stamp = _folder_stamp(folder)
    if stamp != _listing["stamp"]:
        try:
            infos = presets.list_presets(user_dir=folder)
        except (OSError, ValueError):
            infos = []
        _listing.update(stamp=stamp, infos=infos)
    return _listing["infos"]


def forget_preset_list() -> None:
    """Read the preset files again at the next menu draw (after a save or a delete)."""
    _listing["stamp"] = None


def _items(cache, include_defaults: bool, include_builtin: bool):
    items = [(DEFAULTS_ID, "Defaults", "The seed chapter's default parameters")] \
        if include_defaults else []
    for info in preset_infos():
        if info.builtin and not include_builtin:
            continue
        kind = "Built-in" if info.builtin else "User"
        items.append((info.id, info.name, f"{kind} preset: {info.description}"))
    if not items:
        items.append((DEFAULTS_ID, "No saved presets", "Save one with the + button first"))
    cache[:] = items
    return cache


_user_cache = []


def preset_enum_items(self, context):
    """Defaults, the built-in presets and the user's (for Add > Tree and Load Preset)."""
    return _items(_enum_cache, include_defaults=True, include_builtin=True)


def user_preset_enum_items(self, context):
    """Only the user's own presets (what Delete Preset may remove)."""
    return _items(_user_cache, include_defaults=False, include_builtin=False)


def load_params(preset_id: str):
    """The parameters a preset enum value stands for ('NONE': the defaults)."""
    if preset_id == DEFAULTS_ID:
        return TreeGrowthProperties()
    return presets.load_preset(preset_id, user_dir=user_preset_dir())
