"""The bark kinds: one generator per kind behind ``BARK_KINDS``, and ``bark_texture``.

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
* ``scots``: bark that changes up the tree. V runs once from the root to the deepest
  iteration at the default ``texture_scale_v`` of 1, so the lower part of the image (V up
  to 0.3) is thick grey-brown plates between deep fissures, and from V 0.45 on thin flaky
  orange bark (a Scots pine's upper trunk and limbs); it turns back to grey only in the
  last 5 % of V, where the image wraps (the thinnest shoot tips).
* ``fir``: a fir's smooth grey bark, darker than a beech's, softly mottled, with small
  raised resin blisters, many along V as the image spans the tree.
* ``douglas``: thick corky red-brown ridges between deep dark furrows that meander up the
  trunk and join (a Douglas-fir), many furrows along V so the tree's height is detailed.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from . import normals
from .noise import _fbm, _hash01, _lookup, _mix, _pixels, _ramp, _rgba, _value_noise, _worley
from .palette import (BARK_FURROW, BARK_LICHEN, BARK_RIDGE, BEECH_DARK, BEECH_GREEN,
                      BEECH_LIGHT, BIRCH_CREAM, BIRCH_DARK, BIRCH_WHITE, DOUGLAS_CORK,
                      DOUGLAS_FURROW, DOUGLAS_RIDGE, FIR_GREY, FIR_PALE, FIR_RESIN,
                      PINE_FISSURE, PINE_OLD, PINE_PLATE, SCOTS_FLAKE, SCOTS_GREY,
                      SCOTS_ORANGE)


def _bark_furrowed(size: int, seed: int) -> np.ndarray:
    """Brown bark with meandering vertical furrows (the original, default bark)."""
    u, v, grid = _pixels(size)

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
    # Relief: the plates' height, the fibres cut into them a little. The crests are worn
    # smoother than the furrows, where dust and lichen sit.
    relief = height + 0.12 * (grain - 0.5)
    rough = 0.95 - 0.18 * height + 0.06 * (grain - 0.5)
    return _rgba(rgb, np.ones_like(u)), relief, rough


def _bark_birch(size: int, seed: int) -> np.ndarray:
    """White birch: cream patches, faint peeling lines round the stem, short dark
    lenticels running round it, dark rough patches, and the black, deeply cracked bark of
    an old birch's foot (the bottom of V, the trunk's base at texture_scale_v 1; back to it
    in the last 10 % of V, where the image wraps)."""
    u, v, grid = _pixels(size)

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
    # The foot: black fissured bark, its top edge ragged (tongues of it reach up the white).
    ragged = 0.05 * (_fbm(grid, 12, 8, seed + 10, 3) - 0.5)
    foot = np.maximum(1.0 - _ramp(v + ragged, 0.07, 0.12), _ramp(v, 0.9, 1.0))
    fissure = _ramp(_fbm(grid, 10, 40, seed + 11, 3), 0.45, 0.6)
    rgb = _mix(rgb, BIRCH_DARK * (0.6 + 0.8 * fissure)[..., None], foot)
    # Relief: papery and nearly flat, the peeling rims raised a little, the lenticels sunk
    # as short grooves, the dark patches cracked and rough.
    relief = (0.15 * mottle + 0.25 * _ramp(peel, 0.6, 0.75) - 0.6 * lenticel
              + dark * (0.6 * rough - 0.5))
    relief = relief * (1.0 - foot) + foot * (1.2 * fissure - 0.6)
    roughness = 0.5 + 0.1 * mottle + 0.25 * lenticel + 0.35 * dark
    roughness = roughness * (1.0 - foot) + foot * 0.95
    return _rgba(rgb, np.ones_like(u)), relief, roughness


def _bark_smooth(size: int, seed: int) -> np.ndarray:
    """Smooth grey beech bark: soft mottling, a greenish cast in places, faint horizontal
    wrinkles and a fine grain."""
    u, v, grid = _pixels(size)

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
    # Relief: soft swells, the wrinkles as shallow creases, a faint grain; smooth bark is
    # the least rough, a little more so in the creases.
    relief = 0.5 * mottle - 0.5 * _ramp(crease, 0.84, 0.9) + 0.08 * grain
    roughness = 0.55 + 0.08 * mottle + 0.15 * _ramp(crease, 0.84, 0.9) + 0.05 * grain
    return _rgba(rgb, np.ones_like(u)), relief, roughness


def _bark_plated(size: int, seed: int) -> np.ndarray:
    """Old pine bark: reddish-orange to grey-brown plates, taller than wide and flaking in
    layers, between deep dark fissures."""
    u, v, grid = _pixels(size)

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
    plate = _ramp(gap_px, 3.0 * width, 12.0 * width)
    rgb = _mix(PINE_FISSURE, rgb, plate)
    # Relief: plates raised above the fissures, each flake a terrace a step above the
    # one below, the grain running round the stem; fresh layers are smoother.
    relief = plate * (0.7 + 0.25 * steps) + 0.06 * grain
    roughness = 0.95 - plate * (0.1 + 0.15 * fresh) + 0.04 * (grain - 0.5)
    return _rgba(rgb, np.ones_like(u)), relief, roughness


def _bark_scots_pine(size: int, seed: int) -> tuple:
    """A Scots pine's bark by height: thick grey-brown plates below, thin flaking orange
    bark above (see the module docstring: V is the height at texture_scale_v 1)."""
    u, v, grid = _pixels(size)
    uw = u + 0.05 * (_fbm(grid, 8, 32, seed + 1, 3) - 0.5)
    vw = v + 0.01 * (_fbm(grid, 8, 32, seed + 2, 3) - 0.5)
    # Plates: many cells along V (the image spans the whole tree), a few round the stem.
    f1, f2, cell = _worley(uw, vw, 6, 48, seed + 3)
    gap = f2 - f1
    slope = np.hypot(np.roll(gap, -1, 1) - np.roll(gap, 1, 1),
                     np.roll(gap, -1, 0) - np.roll(gap, 1, 0)) / 2.0
    gap_px = gap / np.maximum(slope, 1e-6)
    width = size / 512.0
    plate = _ramp(gap_px, 2.0 * width, 6.0 * width)
    # How far up the tree: 0 in the plated foot, 1 in the orange crown (periodic: back to
    # the foot's bark in the last 5 % of V, where the image wraps).
    upper = _ramp(v, 0.3, 0.45) * (1.0 - _ramp(v, 0.85, 1.0))
    fresh = _hash01(cell, np.zeros_like(cell), seed + 5)
    grain = _fbm(grid, 64, 64, seed + 7, 2)
    flakes = _fbm(grid, 24, 96, seed + 6, 2)          # papery flakes, round the stem
    grey = _mix(SCOTS_GREY * 0.8, SCOTS_GREY * 1.15, fresh)
    grey = _mix(PINE_FISSURE, grey, plate)
    orange = _mix(SCOTS_FLAKE, SCOTS_ORANGE, _ramp(flakes, 0.35, 0.65))
    orange = _mix(orange * 0.8, orange, _ramp(gap_px, 0.5 * width, 2.0 * width))
    rgb = _mix(grey, orange, upper) * (0.9 + 0.2 * grain)[..., None]
    relief = (1.0 - upper) * (plate * (0.75 + 0.25 * fresh)) + upper * 0.3 * flakes \
        + 0.05 * grain
    roughness = 0.95 - 0.1 * plate * (1.0 - upper) - 0.15 * upper + 0.04 * (grain - 0.5)
    return _rgba(rgb, np.ones_like(u)), relief, roughness


def _bark_douglas(size: int, seed: int) -> tuple:
    """A Douglas-fir's bark: corky red-brown ridges, paler on their crests, between deep
    dark furrows that meander and join; many along V, as the image spans the tree."""
    u, v, grid = _pixels(size)
    uw = u + 0.12 * (_fbm(grid, 4, 24, seed + 1, 3) - 0.5)
    phase = 6 * uw + 0.6 * (_fbm(grid, 3, 16, seed + 6, 2) - 0.5)
    furrows = 0.5 + 0.5 * np.cos(2.0 * np.pi * phase)
    ridges = _fbm(lambda cu, cv, sd: _value_noise(uw, v, cu, cv, sd), 12, 40, seed + 2, 3)
    height = np.clip((0.6 * furrows + 0.4 * ridges - 0.3) / 0.6, 0.0, 1.0)
    breaks = _fbm(grid, 6, 60, seed + 3, 2)       # cross-cracks in the cork
    height *= 1.0 - 0.4 * _ramp(breaks, 0.62, 0.75)
    grain = _fbm(grid, 64, 64, seed + 4, 2)
    rgb = _mix(DOUGLAS_FURROW, DOUGLAS_RIDGE, _ramp(height, 0.05, 0.5))
    rgb = _mix(rgb, DOUGLAS_CORK, 0.6 * _ramp(height, 0.6, 0.95))
    rgb = rgb * (0.88 + 0.24 * grain)[..., None]
    relief = height + 0.1 * (grain - 0.5)
    roughness = 0.97 - 0.12 * height + 0.05 * (grain - 0.5)
    return _rgba(rgb, np.ones_like(u)), relief, roughness

def _bark_fir(size: int, seed: int) -> tuple:
    """A silver fir's bark: smooth, grey, softly mottled, with small round resin blisters
    (raised, dark-rimmed) scattered up the trunk."""
    u, v, grid = _pixels(size)
    mottle = _fbm(grid, 4, 24, seed + 1, 4)
    rgb = _mix(FIR_GREY, FIR_PALE, _ramp(mottle, 0.2, 0.85))
    # Blisters: one per cell of a grid, the cells about as tall on the tree as wide (the
    # image spans the tree's height), kept where the cell's hash says so.
    f1, _, cell = _worley(u, v, 12, 40, seed + 3)
    keep = _hash01(cell, np.ones_like(cell), seed + 4) < 0.35
    radius = 0.3 / 12.0                 # in image widths across U, as _worley measures
    blister = keep * _ramp(1.0 - f1 / radius, 0.0, 0.6)
    rim = keep * _ramp(1.0 - np.abs(f1 - radius) / (0.5 * radius), 0.0, 1.0)
    rgb = _mix(rgb, FIR_RESIN, 0.5 * rim)
    rgb = rgb * (1.0 + 0.12 * blister)[..., None]
    grain = _fbm(grid, 48, 96, seed + 5, 2)
    rgb = rgb * (0.94 + 0.12 * grain)[..., None]
    relief = 0.3 * mottle + 0.7 * blister + 0.05 * grain
    roughness = 0.6 + 0.1 * mottle - 0.2 * blister + 0.04 * (grain - 0.5)
    return _rgba(rgb, np.ones_like(u)), relief, roughness

# One generator per kind; ``bark_texture`` and ``bark_surface`` dispatch through this table.
# Each returns (colour RGBA, relief height, roughness), the three from the same pattern.
BARK_KINDS = {
    "furrowed": _bark_furrowed,
    "birch": _bark_birch,
    "smooth": _bark_smooth,
    "plated": _bark_plated,
    "scots": _bark_scots_pine,
    "douglas": _bark_douglas,
    "fir": _bark_fir,
}

# How deep each kind's relief is, in image widths per unit of its height field: deep
# furrows and plates, papery birch, nearly flat beech.
BARK_DEPTH = {"furrowed": 0.02, "birch": 0.003, "smooth": 0.003, "plated": 0.008}
BARK_DEPTH |= {"scots": 0.008, "douglas": 0.02, "fir": 0.003}


class BarkSurface(NamedTuple):
    """One bark kind's maps, all (size, size) or (size, size, 4) float32 and tileable:
    ``color`` (sRGB RGBA, as ``bark_texture``), ``height`` (the relief the colour was
    painted from), ``depth`` (image widths per unit of height), ``normal`` (tangent-space
    normals of ``depth * height``, encoded as in ``normals``) and ``roughness`` (0..1)."""
    color: np.ndarray
    height: np.ndarray
    depth: float
    normal: np.ndarray
    roughness: np.ndarray


def bark_texture(size: int = 256, seed: int = 0, kind: str = "furrowed") -> np.ndarray:
    """Tileable bark of ``kind`` (see the module docstring); (size, size, 4) float32, alpha 1.

    U wraps around the branch and V repeats along it, so the image tiles in both
    directions: every term is periodic with period 1. Raises ValueError naming an unknown
    kind.
    """
    return _lookup(BARK_KINDS, kind, "bark kind")(size, seed)[0]


def bark_surface(size: int = 256, seed: int = 0, kind: str = "furrowed") -> BarkSurface:
    """The colour of ``bark_texture`` and, from the same height field, its normal and
    roughness maps (see ``BarkSurface``); ValueError naming an unknown kind."""
    color, height, roughness = _lookup(BARK_KINDS, kind, "bark kind")(size, seed)
    depth = BARK_DEPTH[kind]
    return BarkSurface(color, height.astype(np.float32), depth,
                       normals.encode(normals.normals_from_height(height, depth, periodic=True)),
                       np.clip(roughness, 0.0, 1.0).astype(np.float32))
