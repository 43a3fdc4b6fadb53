"""Procedural bark and leaf-card images as numpy arrays (no bpy).

Every function returns a float32 array shaped (H, W, 4): RGBA in 0..1, colour values meant
as sRGB (display) values, rows bottom first as Blender's ``Image.pixels`` expects. The
output depends only on the arguments. Each kind is one generator function behind one table
(``BARK_KINDS``, ``LEAF_KINDS``); the noise and shape helpers are shared.

Bark, ``bark_texture(size, seed, kind)``: opaque, and tileable with period 1 in U (round the
branch) and in V (along it), since every term is periodic (integer frequencies, wrapping
noise lattices and cell grids):

* ``furrowed`` (the default): brown bark with meandering vertical furrows (oak, poplar).
* ``birch``: white to cream, with short dark lenticels running round the stem, faint
  peeling lines and dark rough patches and bands.
* ``smooth``: smooth grey bark with subtle mottling, a greenish cast in places and faint
  horizontal wrinkles (beech).
* ``plated``: reddish-orange to brown plates, flaking in layers, between dark fissures
  (old pine); the plates are periodic Voronoi cells, taller than wide.

Leaves, ``leaf_texture(kind, size, seed, tint, color)``: a card in the style of game leaf
cards, transparent around many small leaves whose twig or stalks reach the bottom centre of
the image (row 0), where the card attaches to its branch. Alpha is 1 inside, 0 outside,
with a one-pixel soft edge (the material cuts it at 160/255); away from the bottom centre
everything keeps ``MARGIN`` clear of the edges, as a clipped leaf would show a hard edge.

* ``broad`` (the default, also ``leaf_cluster_texture``): 8-11 almond leaves on stalks
  fanning out from the base.
* ``oval``: many small ovate, finely toothed leaves (birch, aspen) on short stalks along a
  thin twig and its side twigs.
* ``needles``: a conifer spray (spruce, fir): a central twig and alternating side twigs,
  densely set on both sides with short dark needles pointing forwards, lighter new growth
  towards the tips.
* ``strap``: willow: long, very narrow, slightly curved lanceolate leaves along a thin
  arching twig, pointing towards its tip (on a hanging card they hang).
* ``palm``: one palm frond: a rachis from the base to the top, arching a little, with many
  narrow leaflets each side, longest in the lower middle and drooping back a little.
* ``blossom``: cherry blossom: clusters of five-petalled, notched, pale pink flowers with
  deeper pink centres and yellow stamens on a reddish-brown twig, with a few young leaves.

Tints, ``tint``: ``none`` keeps the kind's own colours; ``spring`` (fresh light
yellow-green), ``summer`` (deep green), ``autumn`` (each leaf somewhere on a yellow,
orange, red, brown ramp) and ``custom`` (``color``, an sRGB triple) recolour the leaves. A
tint replaces a leaf's reference colour and keeps the kind's shading (its base-to-tip
gradient, the darker folded half, the midrib) and the per-leaf variation. For ``needles``
the tint is chosen per twig (autumn: a larch turning). For ``blossom`` the season tints
colour the small leaves only, the flowers stay pink, and ``custom`` sets the petal colour
instead (white for apple blossom, violet for jacaranda). Twigs and stalks stay brown.

Determinism: lattice noise and per-needle / per-leaf choices use an integer hash (uint32
arithmetic, identical on every numpy), and ``np.random.default_rng(seed)`` is used only to
draw the handful of scalars that lay out twigs and leaves. Transcendental functions (sin,
cos, exp) may differ by an ulp between numpy builds; that is invisible in a texture.
"""

from __future__ import annotations

import numpy as np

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
DEFAULT_LEAF_COLOR = (0.20, 0.42, 0.10)   # as params.leaf_color

# --- periodic value noise ---------------------------------------------------------------

_M1, _M2 = np.uint32(0x7FEB352D), np.uint32(0x846CA68B)


def _hash01(ix: np.ndarray, iy: np.ndarray, seed: int) -> np.ndarray:
    """A uniform value in [0, 1) per integer lattice point (lowbias32 hash)."""
    with np.errstate(over="ignore"):  # wrap-around multiplication is the point
        h = (ix.astype(np.uint32) * np.uint32(0x9E3779B1)) ^ (
            iy.astype(np.uint32) * np.uint32(0x85EBCA77)) ^ np.uint32(seed * 0x27D4EB2F & 0xFFFFFFFF)
        h ^= h >> np.uint32(16)
        h *= _M1
        h ^= h >> np.uint32(15)
        h *= _M2
        h ^= h >> np.uint32(16)
    return (h >> np.uint32(8)).astype(np.float64) / float(1 << 24)


def _lattice(cells_u: int, cells_v: int, seed: int) -> np.ndarray:
    """The noise's random values, one per lattice point: shape (cells_v, cells_u)."""
    iy, ix = np.meshgrid(np.arange(cells_v), np.arange(cells_u), indexing="ij")
    return _hash01(ix, iy, seed)


def _cell(x: np.ndarray, cells: int):
    """Lattice indices either side of x (wrapped to the period) and smoothstep weight."""
    x0 = np.floor(x)
    f = x - x0
    i0 = np.mod(x0.astype(np.int64), cells)
    # Smoothstep weights avoid the visible creases of linear interpolation.
    return i0, np.mod(i0 + 1, cells), f * f * (3.0 - 2.0 * f)


def _value_noise(u: np.ndarray, v: np.ndarray, cells_u: int, cells_v: int, seed: int) -> np.ndarray:
    """Smooth noise in [0, 1] with period 1 in u and v, at arbitrary (warped) points.

    The lattice has an integer number of cells per period and lattice indices wrap modulo
    that number, so the noise tiles exactly for any coordinates.
    """
    table = _lattice(cells_u, cells_v, seed)
    ix0, ix1, fx = _cell(u * cells_u, cells_u)
    iy0, iy1, fy = _cell(v * cells_v, cells_v)
    bottom = table[iy0, ix0] + (table[iy0, ix1] - table[iy0, ix0]) * fx
    top = table[iy1, ix0] + (table[iy1, ix1] - table[iy1, ix0]) * fx
    return bottom + (top - bottom) * fy


def _grid_noise(size: int, cells_u: int, cells_v: int, seed: int) -> np.ndarray:
    """``_value_noise`` on the unwarped pixel grid, computed separably (much cheaper)."""
    table = _lattice(cells_u, cells_v, seed)
    t = (np.arange(size) + 0.5) / size
    ix0, ix1, fx = _cell(t * cells_u, cells_u)
    iy0, iy1, fy = _cell(t * cells_v, cells_v)
    rows = table[:, ix0] + (table[:, ix1] - table[:, ix0]) * fx   # (cells_v, size)
    return rows[iy0] + (rows[iy1] - rows[iy0]) * fy[:, None]


def _fbm(noise, cells_u: int, cells_v: int, seed: int, octaves: int) -> np.ndarray:
    """Fractal sum of ``noise(cells_u, cells_v, seed)`` octaves, normalised to [0, 1].

    Doubling integer cell counts per octave keeps every octave periodic.
    """
    total, amp, norm = 0.0, 1.0, 0.0
    for o in range(octaves):
        total = total + amp * noise(cells_u << o, cells_v << o, seed + 101 * o)
        norm += amp
        amp *= 0.5
    return total / norm


def _grid(size: int) -> tuple[np.ndarray, np.ndarray]:
    """Pixel-centre coordinates u (columns) and v (rows, bottom first) in [0, 1)."""
    t = (np.arange(size, dtype=np.float64) + 0.5) / size
    return np.meshgrid(t, t)  # u varies along axis 1, v along axis 0


def _rgba(rgb: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    out = np.empty(alpha.shape + (4,), dtype=np.float32)
    out[..., :3] = np.clip(rgb, 0.0, 1.0)
    out[..., 3] = np.clip(alpha, 0.0, 1.0)
    return out


def _worley(u: np.ndarray, v: np.ndarray, cells_u: int, cells_v: int, seed: int):
    """Periodic cellular noise: distances to the nearest and second nearest feature point,
    and the nearest point's cell id. One jittered point per lattice cell; cell indices wrap
    modulo the counts while positions stay unwrapped, so the pattern tiles with period 1.

    Distances are measured in lattice cells (then divided by ``cells_u``, so they read as
    image units across U): with fewer cells along V than across U the cells, and so the
    plates, are stretched along V by ``cells_u / cells_v``.
    """
    jx = 0.1 + 0.8 * _lattice(cells_u, cells_v, seed).ravel()   # each cell's point
    jy = 0.1 + 0.8 * _lattice(cells_u, cells_v, seed + 17).ravel()
    x, y = u * cells_u, v * cells_v
    ix, iy = np.floor(x), np.floor(y)
    fx, fy = x - ix, y - iy
    ix, iy = ix.astype(np.int64), iy.astype(np.int64)
    f1 = np.full(u.shape, np.inf)
    f2 = np.full(u.shape, np.inf)
    cell = np.zeros(u.shape, dtype=np.int64)
    for oy in (-1, 0, 1):
        wy = np.mod(iy + oy, cells_v) * cells_u
        for ox in (-1, 0, 1):
            c = wy + np.mod(ix + ox, cells_u)
            d = np.hypot(fx - ox - jx[c], fy - oy - jy[c]) / cells_u
            closer = d < f1
            f2 = np.where(closer, f1, np.minimum(f2, d))
            cell = np.where(closer, c, cell)
            f1 = np.where(closer, d, f1)
    return f1, f2, cell


def _ramp(x, lo: float, hi: float):
    """0 below lo, 1 above hi, smoothstep between."""
    t = np.clip((x - lo) / (hi - lo), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def _mix(a, b, t):
    """a + (b - a) * t with t broadcast over the colour axis."""
    return a + (b - a) * np.asarray(t)[..., None]


# --- bark ---------------------------------------------------------------------------------


def _bark_furrowed(size: int, seed: int) -> np.ndarray:
    """Brown bark with meandering vertical furrows (the original, default bark)."""
    u, v = _grid(size)

    def grid(cu, cv, sd):
        return _grid_noise(size, cu, cv, sd)

    # Meandering furrows: warp u by noise that changes slowly along v, so the cracks run
    # roughly vertically but wander and split like real bark.
    uw = u + 0.18 * (_fbm(grid, 4, 3, seed + 1, 3) - 0.5)
    # Ridged noise stretched along v (many cells across, few along) gives long plates.
    plates = _fbm(lambda cu, cv, sd: _value_noise(uw, v, cu, cv, sd), 10, 2, seed + 2, 3)
    ridges = 1.0 - np.abs(2.0 * plates - 1.0)   # 1 on plate crests, 0 in furrows
    # A few deep cracks per turn; their phase wanders so they do not look ruled.
    phase = 7 * uw + 0.8 * (_fbm(grid, 2, 4, seed + 6, 2) - 0.5)
    furrows = 0.5 + 0.5 * np.cos(2.0 * np.pi * phase)
    height = 0.55 * ridges + 0.45 * furrows
    # Horizontal breaks across the plates: thin bands where the ridges crack sideways.
    breaks = _fbm(grid, 6, 12, seed + 3, 2)
    height *= 1.0 - 0.35 * np.clip((breaks - 0.62) * 6.0, 0.0, 1.0)
    height = np.clip((height - 0.25) / 0.65, 0.0, 1.0) ** 1.3
    grain = _fbm(grid, 64, 16, seed + 4, 2)     # fine fibres, stretched along the trunk
    lichen = np.clip((_fbm(grid, 3, 3, seed + 5, 2) - 0.55) * 3.0, 0.0, 0.35)

    h = height[..., None]
    rgb = BARK_FURROW + (BARK_RIDGE - BARK_FURROW) * h
    rgb = rgb + (BARK_LICHEN - rgb) * (lichen * height)[..., None]
    rgb = rgb * (0.85 + 0.3 * grain)[..., None]
    return _rgba(rgb, np.ones_like(u))


def _bark_birch(size: int, seed: int) -> np.ndarray:
    """White birch: cream patches, faint peeling lines round the stem, short dark
    lenticels running round it, and dark rough patches."""
    u, v = _grid(size)

    def grid(cu, cv, sd):
        return _grid_noise(size, cu, cv, sd)

    mottle = _fbm(grid, 3, 5, seed + 1, 4)
    rgb = _mix(BIRCH_WHITE, BIRCH_CREAM, _ramp(_fbm(grid, 2, 5, seed + 2, 3), 0.45, 0.75))
    rgb = rgb * (0.9 + 0.16 * mottle)[..., None]
    # Peeling: thin grey lines round the stem where the papery layers lift.
    peel = _fbm(grid, 3, 80, seed + 3, 2)
    rgb = rgb * (1.0 - 0.12 * _ramp(peel, 0.6, 0.75))[..., None]
    # Lenticels: the maxima of noise with many cells along the stem and few round it,
    # shifted round by a slow warp so that they do not line up in columns.
    uw = u + 0.6 * (_fbm(grid, 2, 40, seed + 4, 2) - 0.5)
    vw = v + 0.01 * (grid(4, 8, seed + 5) - 0.5)
    lent = _value_noise(uw, vw, 14, 100, seed + 6)
    lenticel = _ramp(lent, 0.80, 0.86) * _ramp(_fbm(grid, 3, 6, seed + 7, 2), 0.3, 0.5)
    # Dark patches and bands, rough-edged, wider round the stem than along it.
    patch = _fbm(grid, 3, 10, seed + 8, 5)
    rough = _fbm(grid, 32, 64, seed + 9, 2)
    dark = _ramp(patch + 0.25 * (rough - 0.5), 0.69, 0.72)
    rgb = _mix(rgb, BIRCH_DARK * (0.7 + 0.9 * rough)[..., None], 0.92 * dark)
    rgb = _mix(rgb, BIRCH_DARK, 0.9 * lenticel)
    return _rgba(rgb, np.ones_like(u))


def _bark_smooth(size: int, seed: int) -> np.ndarray:
    """Smooth grey beech bark: soft mottling, a greenish cast in places, faint horizontal
    wrinkles and a fine grain."""
    u, v = _grid(size)

    def grid(cu, cv, sd):
        return _grid_noise(size, cu, cv, sd)

    mottle = _fbm(grid, 4, 4, seed + 1, 5)
    rgb = _mix(BEECH_DARK, BEECH_LIGHT, _ramp(mottle, 0.1, 0.9))
    rgb = _mix(rgb, BEECH_GREEN, 0.35 * _ramp(_fbm(grid, 3, 2, seed + 2, 3), 0.5, 0.75))
    # Darker flecks: small, soft, scattered.
    fleck = _fbm(grid, 16, 12, seed + 3, 2)
    rgb = rgb * (1.0 - 0.08 * _ramp(fleck, 0.64, 0.75))[..., None]
    # Wrinkles: thin horizontal creases, only here and there.
    crease = _value_noise(u + 0.2 * (grid(2, 30, seed + 4) - 0.5), v, 5, 90, seed + 5)
    rgb = rgb * (1.0 - 0.12 * _ramp(crease, 0.84, 0.9))[..., None]
    grain = _fbm(grid, 96, 48, seed + 6, 2)
    rgb = rgb * (0.96 + 0.08 * grain)[..., None]
    return _rgba(rgb, np.ones_like(u))


def _bark_plated(size: int, seed: int) -> np.ndarray:
    """Old pine bark: reddish-orange to grey-brown plates, taller than wide and flaking in
    layers, between deep dark fissures."""
    u, v = _grid(size)

    def grid(cu, cv, sd):
        return _grid_noise(size, cu, cv, sd)

    # Wobbly plate outlines: warp the cell lookup by periodic noise.
    uw = u + 0.04 * (_fbm(grid, 8, 8, seed + 1, 3) - 0.5)
    vw = v + 0.06 * (_fbm(grid, 8, 8, seed + 2, 3) - 0.5)
    f1, f2, cell = _worley(uw, vw, 7, 3, seed + 3)
    # Distance to the boundary between two plates, in pixels: f2 - f1 is 0 there and grows
    # at a rate that depends on the boundary's direction (the cells are stretched), so
    # divide by its slope (periodic central differences keep the tiling exact).
    gap = f2 - f1
    slope = np.hypot(np.roll(gap, -1, 1) - np.roll(gap, 1, 1),
                     np.roll(gap, -1, 0) - np.roll(gap, 1, 0)) / 2.0
    gap_px = gap / np.maximum(slope, 1e-6)
    # Per plate: how fresh (orange) or weathered (grey-brown) its surface is.
    fresh = _hash01(cell, np.zeros_like(cell), seed + 5)
    # Flakes: terraces of a noise stretched round the stem, so the layers' rims run
    # across the plates as on a pine.
    layers = _fbm(grid, 6, 24, seed + 6, 3) + 0.6 * fresh
    steps = np.floor(layers * 4.0) / 4.0
    rim = np.abs(layers * 4.0 - np.round(layers * 4.0))   # 0 on a terrace's rim
    tone = np.clip(0.2 + 0.5 * fresh + 0.6 * (steps - 0.6), 0.0, 1.0)
    rgb = _mix(PINE_OLD, PINE_PLATE, tone)
    rgb = rgb * (0.72 + 0.28 * _ramp(rim, 0.0, 0.12))[..., None]
    grain = _fbm(grid, 64, 32, seed + 7, 2)
    rgb = rgb * (0.88 + 0.24 * grain)[..., None]
    # Fissures: dark where plates meet, the plate sides shading down into them.
    width = size / 512.0                 # the fissures scale with the image
    rgb = _mix(PINE_FISSURE, rgb, _ramp(gap_px, 3.0 * width, 12.0 * width))
    return _rgba(rgb, np.ones_like(u))


# One generator per kind; ``bark_texture`` dispatches through this table.
BARK_KINDS = {
    "furrowed": _bark_furrowed,
    "birch": _bark_birch,
    "smooth": _bark_smooth,
    "plated": _bark_plated,
}


def _lookup(table: dict, kind: str, what: str):
    try:
        return table[kind]
    except (KeyError, TypeError):
        raise ValueError(f"unknown {what} {kind!r}; expected one of "
                         f"{', '.join(table)}") from None


def bark_texture(size: int = 256, seed: int = 0, kind: str = "furrowed") -> np.ndarray:
    """Tileable bark of ``kind`` (see the module docstring); (size, size, 4) float32, alpha 1.

    U wraps around the branch and V repeats along it, so the image tiles in both
    directions: every term is periodic with period 1. Raises ValueError naming an unknown
    kind.
    """
    return _lookup(BARK_KINDS, kind, "bark kind")(size, seed)


# --- leaf cards: shapes -------------------------------------------------------------------


def _segment_distance(px, py, ax, ay, bx, by):
    """Distance from every pixel (px, py) to the segment a-b, and the parameter along it."""
    dx, dy = bx - ax, by - ay
    t = np.clip(((px - ax) * dx + (py - ay) * dy) / (dx * dx + dy * dy), 0.0, 1.0)
    return np.hypot(px - (ax + t * dx), py - (ay + t * dy)), t


MARGIN = 0.03   # leaves stay this far inside the image: a clipped leaf shows a hard edge


def _half_width(leaf: dict, t):
    """Half the leaf's width at axis position t in [0, 1]. By default an almond, pointed at
    both ends and widest a little below the middle; ``leaf["profile"]`` (t -> half width
    as a share of the width) gives other outlines."""
    profile = leaf.get("profile")
    if profile is not None:
        return leaf["width"] * profile(t)
    return 0.5 * leaf["width"] * np.sin(np.pi * t ** 0.8) ** 0.9


def _ovate(t):
    """Ovate, widest below the middle, with small forward-pointing teeth (birch, aspen)."""
    teeth = 1.0 - 0.1 * (1.0 - np.mod(t * 11.0, 1.0)) * np.clip((t - 0.15) * 6.0, 0.0, 1.0)
    return 0.5 * np.sin(np.pi * t ** 0.7) ** 0.6 * teeth


def _lanceolate(t):
    """Long and narrow, widest at a third, with a long tapering tip (willow)."""
    return 0.5 * np.sin(np.pi * t ** 0.62) ** 0.9


def _leaflet(t):
    """A palm leaflet: full width soon after its base, tapering slowly to a point."""
    return 0.5 * np.sin(np.pi * t ** 0.35) ** 0.6


def _axis_offset(leaf: dict, t):
    """How far a bent leaf's midline lies to the left of its straight axis at t."""
    return leaf.get("bend", 0.0) * leaf["length"] * t * t


def _fits(leaf: dict) -> bool:
    """Whether the whole outline (sampled densely) lies within the margin."""
    t = np.linspace(0.0, 1.0, 65)
    (sx, sy), (dx, dy) = leaf["stalk"], leaf["dir"]
    half = _half_width(leaf, t)
    ax, ay = sx + t * leaf["length"] * dx, sy + t * leaf["length"] * dy
    if "bend" in leaf:
        off = _axis_offset(leaf, t)
        ax, ay = ax - dy * off, ay + dx * off
    xs = np.concatenate([ax - dy * half, ax + dy * half])
    ys = np.concatenate([ay + dx * half, ay - dx * half])
    return bool(xs.min() >= MARGIN and xs.max() <= 1 - MARGIN
                and ys.min() >= MARGIN and ys.max() <= 1 - MARGIN)


def _shrink_to_fit(leaf: dict) -> dict:
    """Shrink a leaf about its stalk end until it lies inside the margin."""
    for _ in range(40):   # 0.95**40 ~ 0.13: enough for any start inside the image
        if _fits(leaf):
            break
        leaf["length"] *= 0.95
        leaf["width"] *= 0.95
    return leaf


def _leaf_layout(rng: np.random.Generator, base: tuple[float, float]) -> list[dict]:
    """Scalars for each broad leaf: stalk end, direction, length, width, tint.

    Leaves fan out from the common base over the upper half of the image; each leaf is
    shrunk until its whole outline stays inside the image.
    """
    count = int(rng.integers(8, 12))   # 8..11 leaves
    spread = np.radians(68.0)
    angles = np.linspace(-spread, spread, count) + rng.uniform(-0.08, 0.08, count)
    leaves = []
    for a in angles:
        stalk = rng.uniform(0.14, 0.24) * (1.0 + 0.5 * np.cos(a))  # upright leaves sit higher
        # Lateral stalks must still end clear of the bottom edge.
        stalk = max(stalk, (MARGIN + 0.02 - base[1]) / np.cos(a))
        # The leaf continues the stalk, but never droops towards the bottom edge.
        bend = np.clip(a * rng.uniform(0.85, 1.1), -np.radians(66.0), np.radians(66.0))
        length = rng.uniform(0.42, 0.58)
        leaf = {
            "stalk": (base[0] + stalk * np.sin(a), base[1] + stalk * np.cos(a)),
            "dir": (np.sin(bend), np.cos(bend)),
            "length": length,
            "width": length * rng.uniform(0.36, 0.44),
            "tint": rng.uniform(-0.06, 0.06, 3) + rng.uniform(-0.08, 0.08),
        }
        leaves.append(_shrink_to_fit(leaf))
    return leaves


def _leaf_shape(px, py, leaf: dict, pixel: float):
    """Coverage (soft-edged alpha), position along the axis and signed side of one leaf."""
    sx, sy = leaf["stalk"]
    dx, dy = leaf["dir"]
    rx, ry = px - sx, py - sy
    t = (rx * dx + ry * dy) / leaf["length"]   # 0 at the leaf base, 1 at the tip
    s = rx * -dy + ry * dx                       # across the leaf, in image units
    tc = np.clip(t, 0.0, 1.0)
    if "bend" in leaf:
        s = s - _axis_offset(leaf, tc)
    half = _half_width(leaf, tc)
    inside = np.where((t > 0.0) & (t < 1.0), half - np.abs(s), -1.0)
    # One pixel of soft edge: the distance to the outline measured in pixels.
    return np.clip(0.5 + inside / pixel, 0.0, 1.0), tc, s / np.maximum(half, 1e-9)


def _box(points, margin: float, size: int) -> tuple[slice, slice]:
    """Row and column slices of the pixels within ``margin`` of the points' bounding box."""
    pts = np.asarray(points, dtype=np.float64)
    lo = np.clip(np.floor((pts.min(axis=0) - margin) * size), 0, size).astype(int)
    hi = np.clip(np.ceil((pts.max(axis=0) + margin) * size) + 1, 0, size).astype(int)
    return slice(lo[1], hi[1]), slice(lo[0], hi[0])


def _leaf_corners(leaf: dict) -> list[tuple[float, float]]:
    """Corners of the oriented rectangle that contains the leaf."""
    (sx, sy), (dx, dy) = leaf["stalk"], leaf["dir"]
    tx, ty = sx + dx * leaf["length"], sy + dy * leaf["length"]
    if "bend" in leaf:
        half = leaf["width"] / 2 + abs(leaf["bend"]) * leaf["length"]
        nx, ny = -dy * half, dx * half
    else:
        nx, ny = -dy * leaf["width"] / 2, dx * leaf["width"] / 2
    return [(sx + nx, sy + ny), (sx - nx, sy - ny), (tx + nx, ty + ny), (tx - nx, ty - ny)]


def _rotate(d, angle: float) -> np.ndarray:
    """The 2-vector d turned by ``angle`` radians anticlockwise (u right, v up)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([d[0] * c - d[1] * s, d[0] * s + d[1] * c])


def _bezier(p0, p1, p2, n: int = 24) -> np.ndarray:
    """n points on the quadratic Bezier curve p0-p1-p2: a gently curved twig."""
    t = np.linspace(0.0, 1.0, n)[:, None]
    p0, p1, p2 = (np.asarray(p, dtype=np.float64) for p in (p0, p1, p2))
    return (1 - t) ** 2 * p0 + 2 * (1 - t) * t * p1 + t * t * p2


def _along(points: np.ndarray, f: float) -> tuple[np.ndarray, np.ndarray]:
    """The point at arc-length share f of a polyline, and the unit tangent there."""
    seg = np.diff(points, axis=0)
    lengths = np.hypot(seg[:, 0], seg[:, 1])
    cum = np.concatenate([[0.0], np.cumsum(lengths)])
    target = np.clip(f, 0.0, 1.0) * cum[-1]
    i = int(np.clip(np.searchsorted(cum, target) - 1, 0, len(seg) - 1))
    w = (target - cum[i]) / max(lengths[i], 1e-12)
    return points[i] + w * seg[i], seg[i] / max(lengths[i], 1e-12)


def _polyline_length(points: np.ndarray) -> float:
    seg = np.diff(points, axis=0)
    return float(np.hypot(seg[:, 0], seg[:, 1]).sum())


def _inside_box(points: np.ndarray, lo: float, hi: float, base) -> np.ndarray:
    """Scale a curve about ``base`` until every point lies within [lo, hi] (both axes)."""
    base = np.asarray(base, dtype=np.float64)
    for _ in range(60):
        if points.min() >= lo and points.max() <= hi:
            break
        points = base + (points - base) * 0.97
    return points


# --- leaf cards: painting -------------------------------------------------------------------


class _Card:
    """A leaf card being painted: premultiplied colour and alpha. Shapes are painted back to
    front, each only inside its bounding box (a full-image pass per leaf would cost five
    times as much)."""

    def __init__(self, size: int):
        self.size = size
        self.pixel = 1.0 / size
        self.u, self.v = _grid(size)
        self.rgb = np.zeros(self.u.shape + (3,))
        self.alpha = np.zeros_like(self.u)

    def box(self, points, margin: float):
        return _box(points, margin, self.size)

    def over(self, box, colour, coverage):
        c = coverage[..., None]
        self.rgb[box] = colour * c + self.rgb[box] * (1.0 - c)
        self.alpha[box] = coverage + self.alpha[box] * (1.0 - coverage)

    def coverage(self, inside):
        """Alpha from a signed distance to an outline (positive inside), one soft pixel."""
        return np.clip(0.5 + inside / self.pixel, 0.0, 1.0)

    def stalk(self, a, b, width0, width1, colour=STALK_BROWN):
        """A straight stalk from a to b, tapering from width0 to width1 (half widths)."""
        box = self.box([a, b], width0 + 2 * self.pixel)
        d, t = _segment_distance(self.u[box], self.v[box], *a, *b)
        width = width0 + (width1 - width0) * t   # stalks taper towards the leaf
        self.over(box, colour, np.clip(0.5 + (width - d) / self.pixel, 0.0, 1.0))

    def twig(self, points, width0, width1, colour=TWIG_BROWN):
        """A curved twig along a polyline, tapering from width0 to width1 (half widths),
        painted in one pass so the joints do not show."""
        pts = np.asarray(points, dtype=np.float64)
        seg = np.hypot(*np.diff(pts, axis=0).T)
        cum = np.concatenate([[0.0], np.cumsum(seg)]) / max(seg.sum(), 1e-12)
        box = self.box(pts, max(width0, width1) + 2 * self.pixel)
        u, v = self.u[box], self.v[box]
        inside = np.full(u.shape, -1.0)
        for i in range(len(pts) - 1):
            d, t = _segment_distance(u, v, *pts[i], *pts[i + 1])
            f = cum[i] + (cum[i + 1] - cum[i]) * t
            inside = np.maximum(inside, width0 + (width1 - width0) * f - d)
        self.over(box, colour, self.coverage(inside))

    def leaf(self, leaf: dict, base, tip, *, rib_colour=LEAF_RIB, fold=0.12, rib=0.8):
        """One leaf: colour from base to tip, plus the leaf's own tint offset; one half
        darker (folded) by ``fold``; a light midrib fading out towards the tip."""
        box = self.box(_leaf_corners(leaf), 2 * self.pixel)
        coverage, t, side = _leaf_shape(self.u[box], self.v[box], leaf, self.pixel)
        colour = base + (tip - base) * t[..., None] ** 1.5 + leaf["tint"]
        colour = colour * (1.0 - fold * (side > 0))[..., None]
        rib_px = np.abs(side) * 0.5 * leaf["width"] / self.pixel
        line = np.clip(1.2 - rib_px / (0.6 + 1.2 * (1.0 - t)), 0.0, 1.0) * (1.0 - t) ** 0.5
        colour = colour + (rib_colour - colour) * (rib * line)[..., None]
        self.over(box, colour, coverage)

    def finish(self) -> np.ndarray:
        """Straight alpha for Blender: divide the premultiplied colour back out. Transparent
        pixels get the mean colour so bilinear filtering at edges does not bleed black."""
        rgb, alpha = self.rgb, self.alpha
        mean = rgb.sum(axis=(0, 1)) / max(alpha.sum(), 1e-9)
        rgb = np.where(alpha[..., None] > 0.0, rgb / np.maximum(alpha, 1e-9)[..., None], mean)
        return _rgba(rgb, alpha)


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


# --- leaf cards: kinds ----------------------------------------------------------------------

BASE = (0.5, -0.01)   # just below the bottom edge, so twigs and stalks reach the border


def _leaves_broad(size: int, seed: int, palette: _Palette) -> np.ndarray:
    """Green almond leaves with a midrib, each on a thin brown stalk from a short shared
    stem at the bottom centre (the original, default leaf card)."""
    rng = np.random.default_rng(seed)
    card = _Card(size)
    pixel = card.pixel
    leaves = _leaf_layout(rng, BASE)
    # Stalks first so leaves lie on top of them; a short shared stem at the base.
    stem_w = 1.6 * pixel + 0.006
    stem_top = (0.5, 0.07)
    card.stalk(BASE, stem_top, stem_w, stem_w)
    for leaf in leaves:
        card.stalk(stem_top, leaf["stalk"], 0.8 * stem_w, 0.45 * stem_w)
    # Outer leaves first, so the upright middle ones lie on top as in a real cluster.
    order = sorted(range(len(leaves)), key=lambda i: -abs(leaves[i]["dir"][0]))
    for i in order:
        card.leaf(leaves[i], *palette.leaf(i, LEAF_GREEN, LEAF_TIP))
    return card.finish()


def _side_twig(rng, points: np.ndarray, f: float, side: float, angle: tuple, length: float,
               curl: float = 0.3) -> np.ndarray:
    """A curved side twig leaving the polyline at share f, turned ``side`` (+1 left, -1
    right) by an angle drawn from ``angle`` (degrees), curling back towards the parent's
    direction by ``curl`` of that angle, kept inside the image."""
    start, tangent = _along(points, f)
    a = side * np.radians(rng.uniform(*angle))
    d0 = _rotate(tangent, a)
    d1 = _rotate(tangent, a * (1.0 - curl))
    pts = _bezier(start, start + d0 * length * 0.5, start + d0 * length * 0.5 + d1 * length * 0.5)
    return _inside_box(pts, 0.1, 0.9, start)


def _leaves_on(rng, points: np.ndarray, f0: float, spacing: float, angle: tuple,
               terminal: bool = True) -> list[tuple[np.ndarray, np.ndarray]]:
    """(attachment point, leaf direction) pairs alternating along a twig from share f0,
    every ``spacing`` (image units, jittered), plus one at the tip."""
    length = _polyline_length(points)
    out = []
    f, side = f0, rng.choice([-1.0, 1.0])
    while f < 0.97:
        p, tangent = _along(points, f)
        d = _rotate(tangent, side * np.radians(rng.uniform(*angle)))
        out.append((p, d))
        side = -side
        f += spacing / length * rng.uniform(0.8, 1.2)
    if terminal:
        p, tangent = _along(points, 1.0)
        out.append((p, _rotate(tangent, np.radians(rng.uniform(-10.0, 10.0)))))
    return out


def _lift(d: np.ndarray, min_up: float) -> np.ndarray:
    """Turn a direction towards 'up' until its v component is at least ``min_up``."""
    for _ in range(40):
        if d[1] >= min_up:
            break
        d = _rotate(d, 0.06 if d[0] < 0 else -0.06)
    return d


def _leaves_oval(size: int, seed: int, palette: _Palette) -> np.ndarray:
    """Many small ovate, toothed leaves on short stalks along a thin twig and three side
    twigs (birch, aspen)."""
    rng = np.random.default_rng(seed)
    card = _Card(size)
    main = _bezier(BASE, (0.5 + rng.uniform(-0.12, 0.12), 0.45),
                   (0.5 + rng.uniform(-0.08, 0.08), 0.84))
    side0 = rng.choice([-1.0, 1.0])
    twigs = [main]
    for k, f in enumerate((0.24, 0.38, 0.52, 0.66)):
        side = side0 * (-1) ** k
        twigs.append(_side_twig(rng, main, f + rng.uniform(-0.03, 0.03), side, (45, 62),
                                rng.uniform(0.3, 0.38) * (1.0 - 0.35 * f)))
    sites = []
    for i, pts in enumerate(twigs):
        f0 = 0.2 if i == 0 else 0.15
        sites += _leaves_on(rng, pts, f0, 0.055, (35, 65))
    for pts in twigs[1:]:
        card.twig(pts, 0.0032, 0.0018, TWIG_BROWN)
    card.twig(main, 0.0045, 0.0022, TWIG_BROWN)
    leaves = []
    for p, d in sites:
        d = _lift(d, -0.25)
        stalk_end = p + d * rng.uniform(0.014, 0.022)
        card.stalk(tuple(p), tuple(stalk_end), 0.0018, 0.0014, TWIG_BROWN)
        length = rng.uniform(0.1, 0.135)
        leaves.append(_shrink_to_fit({
            "stalk": tuple(stalk_end), "dir": tuple(d), "length": length,
            "width": length * rng.uniform(0.6, 0.7), "profile": _ovate,
            "bend": rng.uniform(-0.06, 0.06),
            "tint": rng.uniform(-0.05, 0.05, 3) + rng.uniform(-0.07, 0.07)}))
    for i in rng.permutation(len(leaves)):
        card.leaf(leaves[i], *palette.leaf(int(i), OVAL_GREEN, OVAL_TIP), fold=0.15, rib=0.6)
    return card.finish()


def _needle_spray(card: _Card, start, direction, length: float, bend: float, needle: float,
                  width: float, base, tip, seed: int, index: int, a_from: float = 0.0):
    """Needles along one straight (slightly bent) twig: two rows each side pointing
    forwards, computed for all needles at once in the twig's own coordinates."""
    pixel = card.pixel
    p = np.asarray(start, dtype=np.float64)
    d = np.asarray(direction, dtype=np.float64)
    n = np.array([-d[1], d[0]])
    end = p + d * length + n * bend * length
    box = card.box([p, end, p + d * length * 0.5 + n * bend * length * 0.25], needle + 2 * pixel)
    rx, ry = card.u[box] - p[0], card.v[box] - p[1]
    a = rx * d[0] + ry * d[1]
    f = np.clip(a / length, 0.0, 1.0)
    s = rx * n[0] + ry * n[1] - bend * length * f * f
    side = s > 0.0
    r_abs = np.abs(s)
    spacing = 0.9 * needle * 0.19
    best = np.zeros_like(a)
    shade = np.zeros_like(a)
    along = np.zeros_like(a)
    # (angle from the twig, length share, phase, half width as a share of ``width``)
    for layer, (theta, share, phase, half) in enumerate(
            ((np.radians(58.0), 1.0, 0.0, 1.0), (np.radians(32.0), 0.8, 0.5, 0.9))):
        cot, sin_t = 1.0 / np.tan(theta), np.sin(theta)
        root = a - r_abs * cot            # where on the twig this pixel's needle starts
        off = np.where(side, 0.0, 0.5) + phase
        jf = root / spacing - off
        rr = r_abs / sin_t                # distance along the needle
        for dj in (0.0, 1.0):
            j = np.floor(jf) + dj
            h = _hash01(j.astype(np.int64), side * 2 + layer * 4 + index * 16, seed)
            aj = (j + off + 0.3 * (h - 0.5)) * spacing
            # Needles are shorter near the twig's tip and vary a little one by one.
            taper = 0.55 + 0.45 * _ramp((length - aj) / length, 0.0, 0.25)
            lj = needle * share * (0.8 + 0.35 * h) * taper
            dist = np.abs(root - aj) * sin_t
            w = half * width * np.sqrt(np.clip(1.0 - rr / lj, 0.0, 1.0)) + 0.35 * pixel
            # Half a pixel of soft edge, not one: needles are so thin that a full pixel
            # each side would leave most of their pixels half transparent.
            cov = (np.clip(0.5 + 2.0 * (w - dist) / pixel, 0.0, 1.0)
                   * np.clip(0.5 + 2.0 * (lj - rr) / pixel, 0.0, 1.0)
                   * ((aj >= a_from) & (aj <= length)))
            take = cov > best
            best = np.where(take, cov, best)
            shade = np.where(take, h, shade)
            along = np.where(take, np.clip(rr / lj, 0.0, 1.0), along)
    fresh = _ramp(f, 0.72, 1.0)   # lighter new growth at the twig's end
    colour = _mix(base, tip, 0.65 * fresh + 0.35 * along)
    colour = colour * (0.75 + 0.5 * shade)[..., None]
    card.over(box, colour, best)
    return end


def _leaves_needles(size: int, seed: int, palette: _Palette) -> np.ndarray:
    """A conifer spray: a central twig and alternating side twigs (the lower ones with a
    twig of their own) set densely on both sides with short dark needles (spruce, fir)."""
    rng = np.random.default_rng(seed)
    card = _Card(size)
    needle = 0.055
    reach = needle + MARGIN + 0.01
    tilt = rng.uniform(-0.08, 0.08)
    main_dir = np.array([np.sin(tilt), np.cos(tilt)])
    main_len = (1.0 - reach - BASE[1]) / main_dir[1]
    main_bend = rng.uniform(-0.04, 0.04)
    main_n = np.array([-main_dir[1], main_dir[0]])

    def fitted(start, d, length):
        """Shorten a twig until its tip (plus its needles) lies inside the image."""
        for _ in range(40):
            e = start + d * length
            if reach <= e[0] <= 1 - reach and reach <= e[1] <= 1 - reach:
                break
            length *= 0.95
        return length

    twigs = []   # (start, direction, length, bend), painted first to last
    side = rng.choice([-1.0, 1.0])
    a = 0.16
    while a < 0.76 * main_len:
        f = a / main_len
        start = np.asarray(BASE) + main_dir * a + main_n * main_bend * main_len * f * f
        d = _rotate(main_dir, side * np.radians(rng.uniform(48.0, 60.0)))
        length = fitted(start, d, rng.uniform(0.36, 0.42) * (1.0 - 0.6 * f))
        bend = -side * rng.uniform(0.04, 0.1)
        if f < 0.45 and length > 0.2:
            # A twig of its own, halfway out, pointing on outwards and up.
            g = rng.uniform(0.4, 0.55)
            s0 = start + d * length * g + np.array([-d[1], d[0]]) * bend * length * g * g
            d2 = _rotate(d, -side * np.radians(rng.uniform(35.0, 45.0)))
            twigs.append((s0, d2, fitted(s0, d2, length * rng.uniform(0.45, 0.55)), 0.0))
        twigs.append((start, d, length, bend))
        side = -side
        a += rng.uniform(0.07, 0.09)
    width = max(1.25 / 512, 1.1 / size)   # needle half width: thin, but never below a pixel
    for i in range(len(twigs) - 1, -1, -1):   # upper twigs first, the long lower ones over
        start, d, length, bend = twigs[i]
        lo, hi = palette.leaf(i + 1, NEEDLE_DARK, NEEDLE_LIGHT)
        end = _needle_spray(card, start, d, length, bend, needle * 0.85, width, lo, hi,
                            seed, i + 1)
        card.twig(_bezier(start, start + d * length * 0.5, end, 8), 0.0028, 0.0015, NEEDLE_TWIG)
    lo, hi = palette.leaf(0, NEEDLE_DARK, NEEDLE_LIGHT)
    end = _needle_spray(card, BASE, main_dir, main_len, main_bend, needle, width, lo, hi,
                        seed, 0, a_from=0.11)
    mid = np.asarray(BASE) + main_dir * main_len * 0.5 + main_n * main_bend * main_len * 0.25
    card.twig(_bezier(BASE, 2 * mid - 0.5 * (np.asarray(BASE) + end), end, 16), 0.0042, 0.0018,
              NEEDLE_TWIG)
    return card.finish()


def _leaves_strap(size: int, seed: int, palette: _Palette) -> np.ndarray:
    """Willow: long, very narrow, slightly curved leaves along a thin arching twig and one
    side shoot, pointing towards the tips."""
    rng = np.random.default_rng(seed)
    card = _Card(size)
    sway = rng.choice([-1.0, 1.0])
    main = _bezier(BASE, (0.5 + sway * rng.uniform(0.0, 0.06), 0.5),
                   (0.5 + sway * rng.uniform(0.14, 0.22), 0.86))
    shoots = [_side_twig(rng, main, rng.uniform(0.25, 0.32), -sway, (30, 40), 0.45, curl=0.5),
              _side_twig(rng, main, rng.uniform(0.5, 0.58), sway, (25, 35), 0.3, curl=0.5)]
    sites = _leaves_on(rng, main, 0.1, 0.06, (12, 26))
    for shoot in shoots:
        sites += _leaves_on(rng, shoot, 0.12, 0.065, (12, 26))
        card.twig(shoot, 0.0028, 0.0016, WILLOW_TWIG)
    card.twig(main, 0.0042, 0.0018, WILLOW_TWIG)
    leaves = []
    for p, d in sites:
        d = _lift(d, -0.1)
        stalk_end = p + d * 0.01
        length = rng.uniform(0.24, 0.34)
        leaves.append(_shrink_to_fit({
            "stalk": tuple(stalk_end), "dir": tuple(d), "length": length,
            "width": length * rng.uniform(0.11, 0.14), "profile": _lanceolate,
            "bend": rng.uniform(-0.1, 0.1),
            "tint": rng.uniform(-0.04, 0.04, 3) + rng.uniform(-0.06, 0.06)}))
    for i in rng.permutation(len(leaves)):
        card.leaf(leaves[i], *palette.leaf(int(i), WILLOW_GREEN, WILLOW_TIP),
                  rib_colour=WILLOW_RIB, fold=0.16, rib=0.7)
    return card.finish()


def _leaves_palm(size: int, seed: int, palette: _Palette) -> np.ndarray:
    """One palm frond: a rachis from the base to the top, arching a little, and many
    narrow leaflets each side, longest in the lower middle, drooping back a little."""
    rng = np.random.default_rng(seed)
    card = _Card(size)
    sway = rng.choice([-1.0, 1.0])
    rachis = _bezier(BASE, (0.5 + sway * rng.uniform(0.03, 0.07), 0.5),
                     (0.5 + sway * rng.uniform(0.06, 0.12), 0.95))
    count = int(rng.integers(22, 27))   # leaflets per side
    frond_tint = rng.uniform(-0.04, 0.04, 3)
    leaflets = []
    for side in (-1.0, 1.0):
        fs = np.linspace(0.1, 0.97, count) + rng.uniform(-0.008, 0.008, count)
        for k, f in enumerate(fs):
            p, tangent = _along(rachis, f)
            angle = np.radians(rng.uniform(-4.0, 4.0) + 55.0 - 25.0 * f)
            d = _rotate(tangent, side * angle)
            length = 0.36 * (0.3 + 0.7 * np.sin(np.pi * min(f, 0.999) ** 0.75))
            leaflets.append((f, _shrink_to_fit({
                "stalk": tuple(p), "dir": tuple(d), "length": length,
                "width": 0.022 + 0.008 * np.sin(np.pi * f), "profile": _leaflet,
                "bend": side * rng.uniform(0.04, 0.1),
                "tint": frond_tint + rng.uniform(-0.03, 0.03, 3) + rng.uniform(-0.04, 0.04)})))
    # From the tip down, so lower leaflets lie over the upper ones.
    order = sorted(range(len(leaflets)), key=lambda i: -leaflets[i][0])
    for i in order:
        card.leaf(leaflets[i][1], *palette.leaf(i, PALM_GREEN, PALM_TIP),
                  rib_colour=PALM_RIB, fold=0.18, rib=0.6)
    card.twig(rachis, 0.0075, 0.0022, PALM_RACHIS)
    return card.finish()


def _flower(card: _Card, centre, radius: float, turn: float, tilt: float, squash: float,
            pale, deep, seed: int, index: int):
    """A five-petalled flower seen at an angle (squashed across ``tilt``): notched petals,
    pale at the rim and deeper towards the centre, a dark eye and a ring of stamens."""
    pixel = card.pixel
    box = card.box([centre], radius + 2 * pixel)
    x, y = card.u[box] - centre[0], card.v[box] - centre[1]
    c, s = np.cos(tilt), np.sin(tilt)
    xr, yr = x * c + y * s, (-x * s + y * c) / squash
    r = np.hypot(xr, yr)
    phi = np.arctan2(yr, xr)
    psi = np.mod(2.5 * (phi - turn) + np.pi / 2, np.pi) - np.pi / 2   # 0 mid-petal
    edge = radius * (0.5 + 0.5 * np.cos(psi) ** 0.45 - 0.1 * np.exp(-(psi / 0.16) ** 2))
    coverage = card.coverage((edge - r) * squash)
    g = r / np.maximum(edge, 1e-9)
    colour = _mix(deep, pale, _ramp(g, 0.12, 0.7))
    # The petals' own edges: faintly darker where neighbours meet.
    colour = colour * (1.0 - 0.12 * np.exp(-((np.abs(psi) - np.pi / 2) / 0.2) ** 2))[..., None]
    # Stamens: ten thin filaments with yellow anthers, and the dark eye over them.
    k = np.round((phi - turn - 0.3) / (2 * np.pi / 10))
    ang = np.abs(np.mod(phi - turn - 0.3 - k * 2 * np.pi / 10 + np.pi, 2 * np.pi) - np.pi)
    jitter = 0.3 + 0.12 * _hash01(k.astype(np.int64), np.full(k.shape, index), seed)
    filament = (ang * r < 0.6 * pixel + 0.01 * radius) & (r < jitter * radius)
    colour = np.where(filament[..., None], FILAMENT, colour)
    ax, ay = r * np.cos(ang) - jitter * radius, r * np.sin(ang)
    anther = np.hypot(ax, ay) < 0.065 * radius + 0.6 * pixel
    colour = np.where(anther[..., None], STAMEN, colour)
    colour = _mix(colour, FLOWER_EYE, _ramp(r, 0.17 * radius, 0.1 * radius))
    card.over(box, colour, coverage)


def _leaves_blossom(size: int, seed: int, palette: _Palette) -> np.ndarray:
    """Cherry blossom: clusters of pale pink five-petalled flowers on short stalks from a
    reddish-brown twig, with a few young leaves."""
    rng = np.random.default_rng(seed)
    card = _Card(size)
    sway = rng.choice([-1.0, 1.0])
    main = _bezier(BASE, (0.5 + sway * rng.uniform(0.04, 0.1), 0.4),
                   (0.5 + sway * rng.uniform(0.0, 0.06), 0.76))
    twigs = [main,
             _side_twig(rng, main, rng.uniform(0.42, 0.5), -sway, (40, 55), 0.3),
             _side_twig(rng, main, rng.uniform(0.6, 0.68), sway, (40, 55), 0.22)]
    spurs = [(pts, f) for pts in twigs for f in (0.5, 1.0)] + [(main, 0.3)]
    pale, deep = PETAL_PALE, PETAL_DEEP
    if palette.tint == "custom":   # custom colours the petals (see the module docstring)
        pale = palette.color
        deep = pale * (_luma(PETAL_DEEP) / _luma(PETAL_PALE))
    leaf_tint = palette if palette.tint != "custom" else _Palette("none", palette.color, seed)
    for i, pts in enumerate(twigs):
        w0 = 0.009 if i == 0 else 0.005
        card.twig(pts, w0, 0.0035, CHERRY_TWIG)
    clusters = [_along(pts, f)[0] for pts, f in spurs]
    clusters = [np.clip(c, 0.12, 0.88) for c in clusters if c[1] > 0.25]
    # A few young leaves beneath the flowers.
    k = 0
    for c in clusters:
        for _ in range(int(rng.integers(0, 3))):
            d = _lift(_rotate((0.0, 1.0), rng.uniform(-1.6, 1.6)), -0.2)
            length = rng.uniform(0.09, 0.13)
            leaf = _shrink_to_fit({
                "stalk": tuple(c + d * 0.01), "dir": tuple(d), "length": length,
                "width": length * rng.uniform(0.45, 0.55), "profile": _ovate,
                "bend": rng.uniform(-0.08, 0.08),
                "tint": rng.uniform(-0.04, 0.04, 3)})
            card.leaf(leaf, *leaf_tint.leaf(k, BLOSSOM_LEAF, BLOSSOM_LEAF_TIP), fold=0.15, rib=0.5)
            k += 1
    flowers = []
    for c in clusters:
        for _ in range(int(rng.integers(4, 7))):
            ang = rng.uniform(0.0, 2 * np.pi)
            radius = rng.uniform(0.055, 0.07)
            centre = c + rng.uniform(0.03, 0.08) * np.array([np.cos(ang), np.sin(ang)])
            centre = np.clip(centre, MARGIN + radius + 0.005, 1 - MARGIN - radius - 0.005)
            card.stalk(tuple(c), tuple(centre), 0.0018, 0.0014, PEDICEL)
            flowers.append((centre, radius, rng.uniform(0, 2 * np.pi), rng.uniform(0, np.pi),
                            rng.uniform(0.65, 1.0), rng.uniform(-0.04, 0.03)))
    for i in rng.permutation(len(flowers)):
        centre, radius, turn, tilt, squash, shade = flowers[i]
        _flower(card, centre, radius, turn, tilt, squash, np.clip(pale + shade, 0, 1),
                np.clip(deep + shade, 0, 1), seed, int(i))
    return card.finish()


# One generator per kind; ``leaf_texture`` dispatches through this table.
LEAF_KINDS = {
    "broad": _leaves_broad,
    "oval": _leaves_oval,
    "needles": _leaves_needles,
    "strap": _leaves_strap,
    "palm": _leaves_palm,
    "blossom": _leaves_blossom,
}


def leaf_texture(kind: str = "broad", size: int = 256, seed: int = 0, tint: str = "none",
                 color=DEFAULT_LEAF_COLOR) -> np.ndarray:
    """An RGBA leaf card of ``kind`` on a transparent background, (size, size, 4) float32,
    coloured by ``tint`` (``color``, sRGB 0..1, for "custom"); see the module docstring.

    Raises ValueError naming an unknown kind or tint, or a colour that is not three
    values in 0..1.
    """
    make = _lookup(LEAF_KINDS, kind, "leaf kind")
    if tint not in TINTS:
        raise ValueError(f"unknown leaf tint {tint!r}; expected one of {', '.join(TINTS)}")
    rgb = np.asarray(color, dtype=np.float64)
    if rgb.shape != (3,) or not np.all((rgb >= 0.0) & (rgb <= 1.0)):
        raise ValueError(f"leaf color must be three values in 0..1, got {color!r}")
    return make(size, seed, _Palette(tint, rgb, seed))


def leaf_cluster_texture(size: int = 256, seed: int = 0) -> np.ndarray:
    """The default leaf card (``broad``, tint ``none``) on a transparent background;
    (size, size, 4) float32.

    Green almond leaves with a midrib, each on a thin brown stalk; all stalks meet at the
    bottom centre of the image (row 0 is the bottom), where the frond quad attaches to
    its branch. Alpha is 1 inside leaves and stalks, 0 elsewhere, with a one-pixel soft
    edge.
    """
    return leaf_texture("broad", size, seed)
