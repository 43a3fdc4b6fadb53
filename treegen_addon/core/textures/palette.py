"""The textures' colours (sRGB triples as numpy arrays) and the leaf tints.

Tints, ``tint``: ``none`` keeps the kind's own colours; ``spring`` (fresh light
yellow-green), ``summer`` (deep green), ``autumn`` (each leaf somewhere on a yellow,
orange, red, brown ramp) and ``custom`` (``color``, an sRGB triple) recolour the leaves. A
tint replaces a leaf's reference colour and keeps the kind's shading (its base-to-tip
gradient, the darker folded half, the midrib) and the per-leaf variation. For ``needles``
the tint is chosen per twig (autumn: a larch turning). For ``blossom`` the season tints
colour the small leaves only, the flowers stay pink, and ``custom`` sets the petal colour
instead (white for apple blossom, violet for jacaranda). Twigs and stalks stay brown.
``_Palette`` is what a tint does to the colours a leaf kind asks for.
"""

from __future__ import annotations

import numpy as np

from .noise import _hash01

# --- colours (sRGB) ---------------------------------------------------------------------

BARK_FURROW = np.array([0.16, 0.10, 0.06])   # the deep cracks
BARK_RIDGE = np.array([0.47, 0.36, 0.26])    # the weathered plates between them
BARK_LICHEN = np.array([0.42, 0.42, 0.33])   # a faint grey-green cast on the plates
BIRCH_WHITE = np.array([0.87, 0.86, 0.81])
BIRCH_CREAM = np.array([0.89, 0.83, 0.71])   # warm, freshly peeled patches
BIRCH_DARK = np.array([0.13, 0.12, 0.12])    # lenticels and the rough black patches
BEECH_DARK = np.array([0.42, 0.43, 0.41])
BEECH_LIGHT = np.array([0.66, 0.66, 0.62])
BEECH_GREEN = np.array([0.44, 0.49, 0.38])   # algae on the weather side
PINE_PLATE = np.array([0.66, 0.37, 0.22])    # freshly exposed, reddish-orange layers
PINE_OLD = np.array([0.44, 0.32, 0.25])      # weathered grey-brown plate surfaces
PINE_FISSURE = np.array([0.10, 0.07, 0.05])
SCOTS_ORANGE = np.array([0.80, 0.45, 0.22])   # a Scots pine's thin flaking upper bark
SCOTS_FLAKE = np.array([0.62, 0.33, 0.17])    # its papery flakes, a little darker
SCOTS_GREY = np.array([0.36, 0.30, 0.26])     # the thick grey-brown plates of its foot
DOUGLAS_RIDGE = np.array([0.46, 0.26, 0.16])  # a Douglas-fir's corky red-brown ridges
DOUGLAS_CORK = np.array([0.58, 0.40, 0.27])   # their paler weathered crests
DOUGLAS_FURROW = np.array([0.11, 0.05, 0.03])
FIR_GREY = np.array([0.27, 0.28, 0.27])       # a silver fir's smooth grey bark
FIR_PALE = np.array([0.40, 0.40, 0.38])
FIR_RESIN = np.array([0.20, 0.19, 0.17])      # the rims of its resin blisters

LEAF_GREEN = np.array([0.20, 0.42, 0.10])
LEAF_TIP = np.array([0.36, 0.55, 0.16])      # leaves lighten towards the tip
LEAF_RIB = np.array([0.62, 0.70, 0.36])
STALK_BROWN = np.array([0.33, 0.22, 0.11])
OVAL_GREEN = np.array([0.25, 0.45, 0.11])
OVAL_TIP = np.array([0.40, 0.58, 0.17])
TWIG_BROWN = np.array([0.30, 0.20, 0.12])
NEEDLE_DARK = np.array([0.05, 0.16, 0.08])
NEEDLE_LIGHT = np.array([0.22, 0.40, 0.14])  # the new growth at the twig ends
NEEDLE_TWIG = np.array([0.40, 0.27, 0.15])
# The conifers' own needles (the kinds tufts, spruce, douglas, fir): a pine's blue-green,
# a spruce's dark green, a Douglas-fir's soft lighter green, a fir's deep glossy green.
PINE_NEEDLE = np.array([0.13, 0.27, 0.20])
PINE_NEEDLE_TIP = np.array([0.36, 0.50, 0.38])
SPRUCE_NEEDLE = np.array([0.04, 0.13, 0.07])
SPRUCE_NEEDLE_TIP = np.array([0.16, 0.31, 0.12])
DOUGLAS_NEEDLE = np.array([0.10, 0.25, 0.09])
DOUGLAS_NEEDLE_TIP = np.array([0.33, 0.50, 0.18])
FIR_NEEDLE = np.array([0.04, 0.17, 0.09])
FIR_NEEDLE_TIP = np.array([0.14, 0.34, 0.16])
CONIFER_SHOOT = np.array([0.46, 0.32, 0.18])   # the bare shoot between the needles
WILLOW_GREEN = np.array([0.30, 0.46, 0.14])
WILLOW_TIP = np.array([0.46, 0.58, 0.22])
WILLOW_RIB = np.array([0.72, 0.76, 0.48])
WILLOW_TWIG = np.array([0.48, 0.40, 0.16])   # willow shoots are yellowish
PALM_GREEN = np.array([0.20, 0.42, 0.11])
PALM_TIP = np.array([0.38, 0.54, 0.17])
PALM_RIB = np.array([0.64, 0.68, 0.34])
PALM_RACHIS = np.array([0.50, 0.47, 0.24])
PETAL_PALE = np.array([1.00, 0.84, 0.89])
PETAL_DEEP = np.array([0.90, 0.50, 0.64])    # towards the flower's centre
FLOWER_EYE = np.array([0.60, 0.18, 0.24])
STAMEN = np.array([0.98, 0.86, 0.42])
FILAMENT = np.array([0.98, 0.90, 0.90])
PEDICEL = np.array([0.42, 0.38, 0.20])
CHERRY_TWIG = np.array([0.32, 0.19, 0.15])
BLOSSOM_LEAF = np.array([0.36, 0.46, 0.16])  # young leaves, a little bronze
BLOSSOM_LEAF_TIP = np.array([0.52, 0.52, 0.20])

# Tint targets: the colour a leaf's reference colour (a third of the way from base to tip)
# becomes. Autumn leaves each pick a point on the ramp yellow, orange, red, brown.
SPRING = np.array([0.47, 0.68, 0.20])
SUMMER = np.array([0.10, 0.29, 0.07])
AUTUMN = np.array([[0.90, 0.72, 0.14], [0.92, 0.46, 0.10], [0.76, 0.17, 0.07],
                   [0.48, 0.29, 0.12]])
TINTS = ("none", "spring", "summer", "autumn", "custom")
DEFAULT_LEAF_COLOR = (0.20, 0.42, 0.10)   # the default of params.leaf_color


def _luma(c) -> float:
    return float(0.3 * c[0] + 0.59 * c[1] + 0.11 * c[2])


class _Palette:
    """What a tint does to the colours a leaf kind asks for (see the module docstring)."""

    def __init__(self, tint: str, color, seed: int):
        self.tint = tint
        self.color = np.asarray(color, dtype=np.float64)
        self.seed = seed

    def target(self, index: int) -> np.ndarray:
        """The tint's colour for leaf number ``index``."""
        if self.tint == "spring":
            return SPRING
        if self.tint == "summer":
            return SUMMER
        if self.tint == "custom":
            return self.color
        # Autumn: a point on the yellow-orange-red-brown ramp, hashed from the leaf number.
        x = float(_hash01(np.array(index), np.array(7), self.seed)) * (len(AUTUMN) - 1)
        i = min(int(x), len(AUTUMN) - 2)
        return AUTUMN[i] + (AUTUMN[i + 1] - AUTUMN[i]) * (x - i)

    def leaf(self, index: int, base, tip):
        """(base, tip) colours for leaf ``index`` of a kind whose own are (base, tip).

        A tint maps the leaf's reference colour (a third of the way from base to tip) to
        its target and scales base and tip by their own brightness relative to it (a
        little flattened, so that dark kinds do not glare at the tips), so the kind's
        gradient survives."""
        if self.tint == "none":
            return base, tip
        target = self.target(index)
        ref = _luma(base + 0.35 * (tip - base))
        return target * (_luma(base) / ref) ** 0.7, target * (_luma(tip) / ref) ** 0.7
