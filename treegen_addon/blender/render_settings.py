"""What a tree asks of the scene's render settings: Cycles' transparent bounces.

A dense crown of alpha-cut leaf cards needs more transparent bounces than Blender's default
8, or Cycles renders it with black patches (core/geometry/leaf_layers.py says why and how many).
TreeGen never changes a scene silently: the Add Tree and Regenerate operators raise the
setting when it is lower than the tree needs and say so in their report (the change is part
of their undo step), the sidebar shows a tree whose scene is too low with a button that
raises it, and a preference turns the automatic raise off. EEVEE and the viewport clip
alpha and are unaffected.
"""

from __future__ import annotations

import functools

from ..core import textures
from ..core.geometry import leaf_outline
from ..core.geometry.leaf_layers import leaf_layers, opaque_share
from ..formats import texture_cache
from . import texture_store

# A user's own leaf image is not read back (a 4K image is 64 M floats): its cards count as
# this sparse, as the sparsest built-in kind is.
USER_IMAGE_OPAQUE = 0.13
COVERAGE_SIZE = 128


@functools.lru_cache(maxsize=None)
def kind_opaque_share(kind: str) -> float:
    """The share of the generated ``kind`` leaf card the material keeps (not transparent).
    Painting the card costs 0.1-0.25 s, so the share is kept in the textures' disk cache
    (blender/texture_store.py) beside the images, and painted only when that lacks it."""
    key = texture_cache.make_key(what="opaque_share", kind=kind, size=COVERAGE_SIZE,
                                 cutoff=textures.ALPHA_CUTOFF)
    found = texture_store.read(key)
    share = found[1].get("share") if found is not None else None
    if isinstance(share, float) and 0.0 <= share <= 1.0:
        return share
    share = opaque_share(textures.leaf_texture(kind, COVERAGE_SIZE, 0)[..., 3],
                         textures.ALPHA_CUTOFF)
    texture_store.write(key, b"", {"share": share})
    return share


def transparent_bounces_needed(model) -> int:
    """Cycles transparent bounces the tree's crown needs (0 for a tree without leaves)."""
    params = model.params
    if params.leaf_image:
        share = USER_IMAGE_OPAQUE
    else:   # of the card's area: a cut-out card (leaf_card_cutout) is less of it transparent
        outline = leaf_outline.card_outline(params.leaf_kind, params.leaf_card_cutout)
        share = min(1.0, kind_opaque_share(params.leaf_kind) / leaf_outline.polygon_area(outline))
    return leaf_layers(model.mesh, share)


def transparent_bounces(scene) -> int | None:
    """The scene's Cycles transparent bounces (None when Cycles is not available)."""
    cycles = getattr(scene, "cycles", None)
    return None if cycles is None else cycles.transparent_max_bounces


def raise_transparent_bounces(scene, needed: int) -> tuple[int, int] | None:
    """Raise the scene's Cycles transparent bounces to ``needed`` when lower; (before,
    after) when changed, else None (never lowered)."""
    before = transparent_bounces(scene)
    if before is None or before >= needed:
        return None
    scene.cycles.transparent_max_bounces = needed
    return before, needed


def raised_text(change: tuple[int, int]) -> str:
    before, after = change
    return (f"Cycles transparent bounces raised from {before} to {after} so the leaf cards "
            "render without black patches (undo reverts it; TreeGen's preferences can turn "
            "this off)")
