"""``treegen presets`` and ``treegen params``: what can be chosen, as text or JSON."""

from __future__ import annotations

import json

from .. import presets
from ..core.params import field_infos, field_kind, range_text
from .common import FIELD_OPTIONS, SWITCH_OPTIONS, user_preset_dir
from .parser import default_text, metavar


def cmd_presets(args) -> int:
    infos = presets.list_presets(user_preset_dir())
    if args.json:
        print(json.dumps([{"id": i.id, "name": i.name, "description": i.description,
                           "builtin": i.builtin, "path": str(i.path), "error": i.error}
                          for i in infos], indent=2))
        return 0
    width = max([len(i.id) for i in infos] + [2])
    for i in infos:
        kind = "built-in" if i.builtin else "user"
        text = f"error: {i.error}" if i.error else (
            i.name + (f" - {i.description}" if i.description else ""))
        print(f"{i.id:<{width}}  {kind:<8}  {text}")
    return 0


def parameter_table() -> list[dict]:
    """Every parameter as the `params` command prints it (from the dataclass)."""
    rows = []
    for f in field_infos():
        default = f.default
        rows.append({
            "name": f.name, "type": field_kind(f),
            "default": list(default) if isinstance(default, tuple) else default,
            "min": f.metadata.get("min"), "max": f.metadata.get("max"),
            "choices": list(f.metadata["choices"] or ()),
            "unit": f.metadata.get("unit") or "", "section": f.metadata.get("section"),
            "description": f.metadata.get("doc"), "seed_name": f.metadata.get("seed_name"),
            "option": FIELD_OPTIONS.get(f.name) or SWITCH_OPTIONS.get(f.name)
            or f"--set {f.name}={metavar(f)}",
        })
    return rows


def cmd_params(args) -> int:
    rows = parameter_table()
    if args.json:
        print(json.dumps({"parameters": rows}, indent=2, allow_nan=False))
        return 0
    section = None
    for row, f in zip(rows, field_infos()):
        if row["section"] != section:
            section = row["section"]
            print(f"\n{section}" if row is not rows[0] else section)
        rng = range_text(f)
        print(f"  {row['name']}  {row['type']}  default {default_text(f)}"
              + (f"  range {rng}" if rng else ""))
        print(f"      {row['description']}")
    return 0

