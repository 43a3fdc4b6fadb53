"""Generated textures kept on disk between Blender sessions (no bpy here).

Painting a 512 px bark or leaf texture and its maps costs 0.3-1.5 s (core/textures), and a
new Blender session used to pay it again for the first tree of each kind. The finished
bytes (PNG) are therefore kept in a user folder, one entry per thing painted, named after
a digest of its key. The key holds everything the bytes depend on: what was painted (kind,
texture key, map, size), TreeGen's version and a digest of the painting code's source
(core/textures/*.py), so a new release or an edited generator never reads an old entry.

An entry is two files: ``<digest>.bin`` (the payload) and ``<digest>.json`` (the key, the
payload's size and SHA-256, and small values such as the mean colour). ``read`` returns None
for an entry that is missing, stale (another key under the same name) or damaged in any way
(unreadable, truncated, not JSON, a payload that does not match its checksum): the caller
paints the texture again and ``write`` replaces the entry. Writes go through a temporary
file and ``os.replace``, payload first, so a reader sees a whole entry or none; a folder
that cannot be written just means no cache (``write`` returns False).
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
from pathlib import Path

from .files import atomic_write
from .version import treegen_version

FORMAT = 1   # the layout of an entry; a change makes every old entry stale
CACHE_DIR_ENV = "TREEGEN_CACHE_DIR"


@functools.lru_cache(maxsize=1)
def code_digest() -> str:
    """SHA-256 over core/textures' source files: what the painted bytes depend on besides
    their parameters (a checkout's edit changes it without a new version number)."""
    folder = Path(__file__).resolve().parents[1] / "core" / "textures"
    h = hashlib.sha256()
    for path in sorted(folder.glob("*.py")):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def make_key(**parts) -> dict:
    """An entry's key: ``parts`` (what was painted) with the format, TreeGen's version and
    the painting code's digest."""
    return {"format": FORMAT, "treegen": _version(), "code": code_digest(), **parts}


@functools.lru_cache(maxsize=1)
def _version() -> str:
    return treegen_version() or ""   # read from the manifest once a session


def _name(key: dict) -> str:
    return hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:32]


def read(folder: os.PathLike | str, key: dict) -> tuple[bytes, dict] | None:
    """(payload, values) of ``key``'s entry in ``folder``; None when it is missing, stale
    or damaged (see the module docstring)."""
    base = Path(folder) / _name(key)
    try:
        with open(base.with_suffix(".json"), "rb") as fh:
            head = json.loads(fh.read(1 << 20))
        if not isinstance(head, dict) or head.get("key") != key:
            return None
        payload = base.with_suffix(".bin").read_bytes()
    except (OSError, ValueError):
        return None
    if (len(payload) != head.get("size")
            or hashlib.sha256(payload).hexdigest() != head.get("sha256")):
        return None
    values = head.get("values")
    return (payload, values) if isinstance(values, dict) else None


def write(folder: os.PathLike | str, key: dict, payload: bytes, values: dict) -> bool:
    """Store ``payload`` and ``values`` (JSON-able) under ``key``; False when the folder
    cannot be written (the caller goes on without a cache)."""
    folder = Path(folder)
    base = folder / _name(key)
    head = {"key": key, "size": len(payload), "sha256": hashlib.sha256(payload).hexdigest(),
            "values": values}
    try:
        folder.mkdir(parents=True, exist_ok=True)
        atomic_write(base.with_suffix(".bin"), payload)
        atomic_write(base.with_suffix(".json"), json.dumps(head, sort_keys=True).encode())
    except OSError:
        return False
    return True


def forget(folder: os.PathLike | str, key: dict) -> None:
    """Remove ``key``'s entry (one whose bytes turned out unusable); missing is fine."""
    base = Path(folder) / _name(key)
    for suffix in (".json", ".bin"):
        try:
            base.with_suffix(suffix).unlink()
        except OSError:
            pass


def default_folder() -> Path:
    """Where the cache lives outside an installed extension: ``$TREEGEN_CACHE_DIR``, else
    ``$XDG_CACHE_HOME/treegen/textures``, else ``~/.cache/treegen/textures``."""
    if os.environ.get(CACHE_DIR_ENV):
        return Path(os.environ[CACHE_DIR_ENV]).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base).expanduser() / "treegen" / "textures"

