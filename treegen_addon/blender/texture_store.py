"""Where the generated textures' disk cache lives inside Blender (formats/texture_cache.py
holds the files): ``$TREEGEN_CACHE_DIR`` when set (tests, a shared cache), else the installed
extension's own user folder (``extension_path_user(..., path="textures")``, kept across
updates of the extension), else the user cache folder (``$XDG_CACHE_HOME/treegen/textures``
or ``~/.cache/treegen/textures``: a source checkout or a pip install)."""

from __future__ import annotations

import os

import bpy

from ..formats import presets, texture_cache


def folder() -> str:
    package = presets.extension_package()
    if package is not None and not os.environ.get(texture_cache.CACHE_DIR_ENV):
        try:
            return bpy.utils.extension_path_user(package, path="textures", create=True)
        except (ValueError, RuntimeError):
            pass
    return str(texture_cache.default_folder())


def read(key: dict):
    """(payload, values) or None (missing, stale or damaged: paint it again)."""
    return texture_cache.read(folder(), key)


def write(key: dict, payload: bytes, values: dict) -> bool:
    return texture_cache.write(folder(), key, payload, values)


def forget(key: dict) -> None:
    texture_cache.forget(folder(), key)
