"""Leaf card overdraw: the share of each leaf card's area that is transparent (drawn, and
crossed by Cycles' rays, for nothing), per generated leaf kind, for the full quad and for
the cut-out card (leaf_card_cutout, core/geometry/leaf_outline.py), and what a card costs in
vertices and triangles either way (two crossed planes, front and back). Measured on the
material's texture (512 px, seed 0, kept where alpha >= 160/255), not timed.

    python bench/cards.py                  # alone; bench/bench.py prints it too

Written to ``out/bench-cards.json`` as ``{"kinds": {"<kind>": {"opaque_share",
"transparent_quad", "transparent_cutout", "transparent_area_cutout", "corners", "vertices_quad", "vertices_cutout",
"triangles_quad", "triangles_cutout"}, ...}}`` (shares of the card's area, 0..1; counts per
card). ``transparent_area_cutout`` is the cut card's transparent area in units of the quad's
(the quad's own is ``transparent_quad``): what is left of the overdraw.
"""

from __future__ import annotations

from pathlib import Path

from common import ROOT, write_json

from treegen_addon.core.geometry import leaf_outline
from treegen_addon.core import textures
from treegen_addon.core.geometry.mesh import frond_layout


def measure(out_dir: Path | None = None) -> dict:
    quad = frond_layout(leaf_outline.QUAD)
    kinds = {}
    for kind in textures.LEAF_KINDS:
        alpha = textures.leaf_texture(kind, leaf_outline.TEXTURE_SIZE, 0)[..., 3]
        opaque = float((alpha >= leaf_outline.ALPHA_CUTOFF).mean())
        outline = leaf_outline.LEAF_OUTLINES[kind]
        cut = frond_layout(outline)
        kinds[kind] = {
            "opaque_share": round(opaque, 4),
            "transparent_quad": round(1.0 - opaque, 4),
            "transparent_cutout": round(1.0 - opaque / leaf_outline.polygon_area(outline), 4),
            "transparent_area_cutout": round(leaf_outline.polygon_area(outline) - opaque, 4),
            "corners": len(outline),
            "vertices_quad": quad.verts, "vertices_cutout": cut.verts,
            "triangles_quad": quad.tri_count, "triangles_cutout": cut.tri_count,
        }
    result = {"texture_size": leaf_outline.TEXTURE_SIZE, "kinds": kinds}
    if out_dir is not None:
        write_json(out_dir / "bench-cards.json", result)
    return result


def table(result: dict) -> str:
    lines = ["== leaf card overdraw (transparent share of the card's area; cost per card)",
             f"{'kind':10} {'quad':>6} {'cut-out':>8} {'(of quad)':>10} {'corners':>8} "
             f"{'verts':>9} {'tris':>9}"]
    for kind, k in result["kinds"].items():
        lines.append(f"{kind:10} {100 * k['transparent_quad']:5.1f}% "
                     f"{100 * k['transparent_cutout']:7.1f}% "
                     f"{100 * k['transparent_area_cutout']:9.1f}% {k['corners']:8d} "
                     f"{k['vertices_quad']:4d}->{k['vertices_cutout']:<3d} "
                     f"{k['triangles_quad']:4d}->{k['triangles_cutout']:<3d}")
    return "\n".join(lines)


if __name__ == "__main__":
    print(table(measure(ROOT / "out")))
