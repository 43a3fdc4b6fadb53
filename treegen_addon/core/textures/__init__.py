"""Procedural bark and leaf-card images as numpy arrays (no bpy).

Every texture is a float32 array shaped (H, W, 4): RGBA in 0..1, colour values meant as
sRGB (display) values, rows bottom first as Blender's ``Image.pixels`` expects. The output
depends only on the arguments. Each kind is one generator function behind one table
(``BARK_KINDS``, ``LEAF_KINDS``): a kind exists when it is in its table, and
``core.params`` takes the kinds a tree may choose from these tables' keys.

The package, along its seams:

* ``palette``: the colours, the leaf tints (``TINTS``) and what a tint does to a leaf.
* ``noise``: the integer hash, periodic value and cellular noise and the pixel-grid helpers.
* ``bark``: the bark kinds, ``BARK_KINDS``, ``bark_texture`` and ``bark_surface`` (with
  the normal and roughness maps from the same height field).
* ``normals``: tangent-space normal maps from height fields (OpenGL convention, +Y up).
* ``raster``: the leaf card rasteriser: leaf outlines, curves and the card they are
  painted on.
* ``leaves``: the leaf kinds, ``LEAF_KINDS``, ``leaf_texture``, ``leaf_surface`` (with the
  normal map) and ``leaf_cluster_texture``.

Determinism: lattice noise and per-needle / per-leaf choices use an integer hash (uint32
arithmetic, identical on every numpy), and ``np.random.default_rng(seed)`` is used only to
draw the handful of scalars that lay out twigs and leaves. Transcendental functions (sin,
cos, exp) may differ by an ulp between numpy builds; that is invisible in a texture.
"""

from .bark import BARK_DEPTH, BARK_KINDS, BarkSurface, bark_surface, bark_texture
from .leaves import (ALPHA_CUTOFF, LEAF_KINDS, LeafSurface, leaf_cluster_texture, leaf_surface,
                     leaf_texture)
from .palette import DEFAULT_LEAF_COLOR, TINTS
from .raster import MARGIN

__all__ = [
           "ALPHA_CUTOFF",
           "BARK_DEPTH",
           "BARK_KINDS",
           "BarkSurface",
           "DEFAULT_LEAF_COLOR",
           "LEAF_KINDS",
           "LeafSurface",
           "MARGIN",
           "TINTS",
           "bark_surface",
           "bark_texture",
           "leaf_cluster_texture",
           "leaf_surface",
           "leaf_texture",
]
