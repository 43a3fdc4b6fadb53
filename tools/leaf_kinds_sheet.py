"""docs/images/materials_leaf_kinds.png: every generated leaf kind up close in Cycles, as a
user gets it - for each kind the first built-in preset that uses it, its leaves lit from the
front (top row) and from behind (bottom row), by tools/material_closeup.py.

    .venv/bin/python tools/leaf_kinds_sheet.py [--size 240] [--samples 16] [--out docs/images]
"""

from __future__ import annotations

import argparse
import pathlib
import subprocess
import sys
import tempfile

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tools import render_docs_images as docs  # noqa: E402
from treegen_addon.core import textures  # noqa: E402
from treegen_addon.formats import presets  # noqa: E402


def preset_per_kind() -> dict:
    """Leaf kind -> the first built-in preset (by id) whose leaves are of that kind."""
    chosen = {}
    for info in sorted(presets.list_presets(user_dir=tempfile.gettempdir() + "/treegen-none"),
                       key=lambda i: i.id):
        if not info.builtin:
            continue
        params = presets.load_preset(info.id)
        if params.include_fronds and not params.leaf_image:
            chosen.setdefault(params.leaf_kind, info.id)
    return {kind: chosen[kind] for kind in textures.LEAF_KINDS if kind in chosen}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=240)
    parser.add_argument("--samples", type=int, default=16)
    parser.add_argument("--out", default=str(ROOT / "docs" / "images"))
    args = parser.parse_args()
    kinds = preset_per_kind()
    with tempfile.TemporaryDirectory(prefix="treegen-kinds-") as tmp:
        for kind, preset_id in kinds.items():
            subprocess.run([sys.executable, str(ROOT / "tools" / "material_closeup.py"), tmp,
                            "--preset", preset_id, "--size", str(args.size),
                            "--samples", str(args.samples)], check=True,
                           stdout=subprocess.DEVNULL)
        rows = [docs.joined([docs.load_png(pathlib.Path(tmp) / f"{p}_{shot}.png")[..., :3]
                             for p in kinds.values()], axis=1)
                for shot in ("leaves", "backlit")]
        target = pathlib.Path(args.out) / "materials_leaf_kinds.png"
        docs.write_png(target, docs.joined(rows, axis=0))
    print(f"{target}: " + ", ".join(f"{k} ({p})" for k, p in kinds.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
