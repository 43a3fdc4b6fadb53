"""Rewrite the cut-out leaf card table, core/geometry/leaf_outline.py's LEAF_OUTLINES, from the
generated leaf textures (the material's 512 px image, seed 0, of every leaf kind).

    .venv/bin/python tools/gen_leaf_outlines.py

Run it after changing a leaf texture generator; tests/core/test_leaf_outline.py fails until
the table agrees with the textures again.
"""

import pathlib
import re
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from treegen_addon.core.geometry import leaf_outline
from treegen_addon.core import textures  # noqa: E402


def table_text() -> str:
    lines = ["LEAF_OUTLINES = {"]
    for kind in textures.LEAF_KINDS:
        alpha = textures.leaf_texture(kind, leaf_outline.TEXTURE_SIZE, 0)[..., 3]
        poly = leaf_outline.outline_from_alpha(alpha)
        corners = [f"({u!r}, {v!r})," for u, v in poly]
        lines.append(f"    {kind!r}: (")
        lines += [" " * 8 + " ".join(corners[i:i + 4]) for i in range(0, len(corners), 4)]
        lines.append("    ),")
    lines.append("}")
    return "\n".join(lines)


def main() -> None:
    path = ROOT / "treegen_addon" / "core" / "geometry" / "leaf_outline.py"
    text = path.read_text(encoding="utf-8")
    new, n = re.subn(r"^LEAF_OUTLINES = \{\n.*?^\}", table_text(), text, count=1,
                     flags=re.S | re.M)
    if n != 1:
        raise SystemExit(f"no LEAF_OUTLINES table found in {path}")
    path.write_text(new, encoding="utf-8")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
