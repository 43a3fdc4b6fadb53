"""TreeGen's version: what the command writes into its records and what keys the texture
cache (formats/texture_cache.py). No bpy here."""

from __future__ import annotations

from pathlib import Path


def treegen_version() -> str | None:
    """The extension's version (blender_manifest.toml beside the package), or the installed
    distribution's (pip install: pyproject.toml, the same number)."""
    try:
        import tomllib
        manifest = Path(__file__).resolve().parents[2] / "blender_manifest.toml"
        with open(manifest, "rb") as fh:
            return tomllib.load(fh).get("version")
    except (OSError, ValueError, ImportError):
        pass
    try:
        from importlib import metadata
        return metadata.version("treegen")
    except (ImportError, ValueError, metadata.PackageNotFoundError):
        return None
