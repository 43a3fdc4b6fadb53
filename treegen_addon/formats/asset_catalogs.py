"""Blender's asset catalog file, ``blender_assets.cats.txt`` at the top of an asset library,
read and merged without bpy.

The format (Blender's ``asset_catalog_definition_file``): lines starting with ``#`` and
empty lines are ignored; the first other line is ``VERSION 1``; every further line is
``UUID:catalog/path:Simple Name`` (the UUID that assets store as their ``catalog_id``, the
path shown as nested folders in the Asset Browser, and a name kept for compatibility).

TreeGen files its trees under one catalog per species, ``TreeGen/<species>``, with a UUID
derived from the species (uuid5), so every run, on every machine, files the same species
under the same catalog. Merging keeps the library's file as it is, line for line (the
user's catalogs, comments and order), and only appends the catalogs it does not have yet:
a catalog whose UUID is already there stays as the user left it, even renamed or moved.
"""

from __future__ import annotations

import os
import tempfile
import uuid
from pathlib import Path

FILE_NAME = "blender_assets.cats.txt"
VERSION_LINE = "VERSION 1"
ROOT_PATH = "TreeGen"
# The namespace of TreeGen's catalog UUIDs (uuid5 of this URL): fixed forever, so that a
# species keeps its catalog across runs and releases.
NAMESPACE = uuid.uuid5(uuid.NAMESPACE_URL, "https://treegen.invalid/asset-catalogs")
HEADER = ("# This is an Asset Catalog Definition file for Blender.\n"
          "#\n"
          "# Empty lines and lines starting with `#` will be ignored.\n"
          "# The first non-ignored line should be the version indicator.\n"
          "# Other lines are of the format \"UUID:catalog/path/for/assets:simple catalog "
          "name\"\n\n")
MAX_BYTES = 4 * 1024 * 1024


class CatalogError(ValueError):
    """A catalog file TreeGen will not merge into (its message names the file)."""


def species_catalog(species: str) -> tuple[str, str, str]:
    """(UUID, path, simple name) of the catalog a species' trees are filed under."""
    label = _clean(species) or "default"
    return (str(uuid.uuid5(NAMESPACE, f"species:{label}")), f"{ROOT_PATH}/{label}",
            f"{ROOT_PATH}-{label}")


def _clean(text: str) -> str:
    """``text`` as one catalog path segment: no ``:`` (the line's separator), no slashes
    (path separators), no surrounding blanks."""
    for bad in (":", "/", "\\", "\n", "\r"):
        text = text.replace(bad, "-")
    return text.strip()


def parse(text: str, where: str = FILE_NAME) -> list[tuple[str, str, str]]:
    """The catalogs of a file's text as (UUID, path, simple name); CatalogError when the
    version line is missing or another, or a line is not a catalog."""
    catalogs, version_seen = [], False
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        if not version_seen:
            if line != VERSION_LINE:
                raise CatalogError(f"{where}: line {number}: expected {VERSION_LINE!r} "
                                   f"before any catalog, found {line[:60]!r}")
            version_seen = True
            continue
        parts = line.split(":", 2)
        if len(parts) < 2:
            raise CatalogError(f"{where}: line {number}: not UUID:path:name: {line[:60]!r}")
        try:
            uuid.UUID(parts[0])
        except ValueError:
            raise CatalogError(f"{where}: line {number}: {parts[0][:40]!r} is not a "
                               "UUID") from None
        catalogs.append((parts[0].lower(), parts[1], parts[2] if len(parts) > 2 else ""))
    return catalogs


def read(path: Path) -> str | None:
    """The text of the catalog file ``path`` (checked with :func:`parse`), or None when
    there is none; CatalogError when it cannot be read or is not a catalog file."""
    if not path.exists():
        return None
    if not path.is_file():
        raise CatalogError(f"{path}: not a file")
    try:
        if path.stat().st_size > MAX_BYTES:
            raise CatalogError(f"{path}: larger than {MAX_BYTES} bytes")
        text = path.read_bytes().decode("utf-8")
    except OSError as err:
        raise CatalogError(f"{path}: cannot read it: {err.strerror or err}") from None
    except UnicodeDecodeError:
        raise CatalogError(f"{path}: not UTF-8 text") from None
    parse(text, str(path))
    return text


def merged(text: str | None, wanted: list[tuple[str, str, str]]) -> str | None:
    """``text`` (a catalog file's, or None) with the ``wanted`` catalogs it lacks appended;
    None when it already has them all (nothing to write)."""
    have = {c[0] for c in parse(text)} if text is not None else set()
    missing, seen = [], set()
    for catalog in wanted:
        if catalog[0] not in have and catalog[0] not in seen:
            missing.append(catalog)
            seen.add(catalog[0])
    if not missing and text is not None:
        return None
    out = text if text is not None else HEADER + VERSION_LINE + "\n"
    if out and not out.endswith("\n"):
        out += "\n"
    return out + "".join(f"{u}:{p}:{s}\n" for u, p, s in missing)


def update(folder: Path, wanted: list[tuple[str, str, str]]) -> bool:
    """Merge ``wanted`` into ``folder``'s catalog file, atomically (a temporary file renamed
    over it); True if it was written."""
    path = folder / FILE_NAME
    text = merged(read(path), wanted)
    if text is None:
        return False
    mode = path.stat().st_mode & 0o777 if path.exists() else 0o644
    fd, tmp = tempfile.mkstemp(prefix=f".{FILE_NAME}.", dir=folder)
    try:
        os.chmod(tmp, mode)      # mkstemp's 0600 would hide the catalogs from other users
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as fh:
            fh.write(text)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return True
