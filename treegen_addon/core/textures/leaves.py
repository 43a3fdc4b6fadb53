"""The leaf kinds: one generator per kind behind ``LEAF_KINDS``, and ``leaf_texture``.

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
* ``pine``: a lead shoot and two shorter ones beside it, each ending in a brush of long
  needles (a pine's shoot tips).
* ``tufts``: a pine's shoot ends: two or three shoots from the base, bare below, each
  ending in a tuft of long blue-green needles standing out all round it (seen from the
  side, so each needle is drawn at its foreshortened angle and length).
* ``spruce``: a spruce branchlet: a shoot and alternating side shoots clothed all round,
  base to tip, in short stiff dark needles (a bottle brush seen from the side).
* ``douglas``: the same brush with longer, softer, lighter needles (a Douglas-fir's).
* ``fir``: a fir's flat spray: a shoot and alternating side shoots with needles in two
  flat ranks, nearly square to the shoot, parted so the shoot shows (a comb seen from
  above).
* ``strap``: willow: long, very narrow, slightly curved lanceolate leaves along a thin
  arching twig, pointing towards its tip (on a hanging card they hang).
* ``palm``: one palm frond: a rachis from the base to the top, arching a little, with many
  narrow leaflets each side, longest in the lower middle and drooping back a little.
* ``blossom``: cherry blossom: clusters of five-petalled, notched, pale pink flowers with
  deeper pink centres and yellow stamens on a reddish-brown twig, with a few young leaves.

The tints (``tint``, ``color``) are described in ``palette``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from . import normals
from .noise import _hash01, _lookup, _mix, _ramp
from .palette import (BLOSSOM_LEAF, BLOSSOM_LEAF_TIP, CHERRY_TWIG, CONIFER_SHOOT,
                      DEFAULT_LEAF_COLOR, DOUGLAS_NEEDLE, DOUGLAS_NEEDLE_TIP, FILAMENT,
                      FIR_NEEDLE, FIR_NEEDLE_TIP, FLOWER_EYE, LEAF_GREEN, LEAF_TIP,
                      NEEDLE_DARK, NEEDLE_LIGHT, NEEDLE_TWIG, OVAL_GREEN, OVAL_TIP, PALM_GREEN,
                      PALM_RACHIS, PALM_RIB, PALM_TIP, PEDICEL, PETAL_DEEP, PETAL_PALE,
                      PINE_NEEDLE, PINE_NEEDLE_TIP, SPRUCE_NEEDLE, SPRUCE_NEEDLE_TIP, STAMEN,
                      TINTS, TWIG_BROWN, WILLOW_GREEN, WILLOW_RIB, WILLOW_TIP, WILLOW_TWIG,
                      _luma, _Palette)
from .raster import (MARGIN, _along, _bezier, _Card, _fitted_leaf, _inside_box, _lanceolate,
                     _leaflet, _ovate, _polyline_length, _rotate, _segment_distance,
                     _shrink_to_fit)

BASE = (0.5, -0.01)   # just below the bottom edge, so twigs and stalks reach the border
# The textbook's frond alpha-test reference value: a leaf card's pixel is drawn where its
# alpha is at or above it (the Leaves material's cut, the cut-out outlines, the overdraw).
ALPHA_CUTOFF = 160.0 / 255.0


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
               min_up: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """(attachment point, leaf direction) pairs alternating along a twig from share f0,
    every ``spacing`` (image units, jittered), plus one at the tip; each direction is
    turned up until its v component is at least ``min_up``."""
    length = _polyline_length(points)
    out = []
    f, side = f0, rng.choice([-1.0, 1.0])
    while f < 0.97:
        p, tangent = _along(points, f)
        d = _rotate(tangent, side * np.radians(rng.uniform(*angle)))
        out.append((p, _lift(d, min_up)))
        side = -side
        f += spacing / length * rng.uniform(0.8, 1.2)
    p, tangent = _along(points, 1.0)
    out.append((p, _lift(_rotate(tangent, np.radians(rng.uniform(-10.0, 10.0))), min_up)))
    return out


def _drawn_leaf(rng, stalk, direction, profile, *, length: tuple, width: tuple, bend: float,
                tint: tuple) -> dict:
    """A leaf at ``stalk`` along ``direction`` with scalars drawn in turn: its length from
    the range ``length``, its width as a share of that from ``width``, its bend within
    +-``bend``, and its tint offset: per channel within +-``tint[0]`` plus a brightness
    within +-``tint[1]``."""
    length = rng.uniform(*length)
    return _fitted_leaf(stalk, direction, length, length * rng.uniform(*width), profile,
                        bend=rng.uniform(-bend, bend),
                        tint=rng.uniform(-tint[0], tint[0], 3) + rng.uniform(-tint[1], tint[1]))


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
        sites += _leaves_on(rng, pts, f0, 0.055, (35, 65), min_up=-0.25)
    for pts in twigs[1:]:
        card.twig(pts, 0.0032, 0.0018, TWIG_BROWN)
    card.twig(main, 0.0045, 0.0022, TWIG_BROWN)
    leaves = []
    for p, d in sites:
        stalk_end = p + d * rng.uniform(0.014, 0.022)
        card.stalk(tuple(p), tuple(stalk_end), 0.0018, 0.0014, TWIG_BROWN)
        leaves.append(_drawn_leaf(rng, stalk_end, d, _ovate, length=(0.1, 0.135),
                                  width=(0.6, 0.7), bend=0.06, tint=(0.05, 0.07)))
    for i in rng.permutation(len(leaves)):
        card.leaf(leaves[i], *palette.leaf(int(i), OVAL_GREEN, OVAL_TIP), fold=0.15, rib=0.6)
    return card.finish()


# A spruce's needle rows: (angle from the twig in degrees, length share, phase, half
# width as a share of ``width``), one row of each per side.
SPRUCE_ROWS = ((58.0, 1.0, 0.0, 1.0), (32.0, 0.8, 0.5, 0.9))
# A pine's: longer needles held closer to the shoot, three rows a side for a full brush.
PINE_ROWS = ((38.0, 1.0, 0.0, 1.0), (24.0, 0.9, 0.5, 0.9), (50.0, 0.8, 0.25, 0.9))


def _needle_spray(card: _Card, start, direction, length: float, bend: float, needle: float,
                  width: float, base, tip, seed: int, index: int, a_from: float = 0.0,
                  rows=SPRUCE_ROWS, spacing_share: float = 0.19):
    """Needles along one straight (slightly bent) twig: ``rows`` of them each side
    pointing forwards, one every ``spacing_share`` x 0.9 x needle along the twig, computed
    for all needles at once in the twig's own coordinates."""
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
    spacing = 0.9 * needle * spacing_share
    best = np.zeros_like(a)
    shade = np.zeros_like(a)
    along = np.zeros_like(a)
    # (angle from the twig, length share, phase, half width as a share of ``width``)
    for layer, (degrees, share, phase, half) in enumerate(rows):
        theta = np.radians(degrees)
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


def _leaves_pine(size: int, seed: int, palette: _Palette) -> np.ndarray:
    """Pine: a lead shoot from the base and two shorter ones beside it, each a brush of long
    needles along its upper part (a pine's shoot tips: needles several times longer than a
    spruce's). Few brushes a card: several fanned out read, from a distance, as one lobed
    leaf."""
    rng = np.random.default_rng(seed)
    card = _Card(size)
    needle = 0.26
    reach = needle * 0.7 + MARGIN + 0.01     # beyond a shoot's tip
    side = needle + MARGIN + 0.01            # beside it
    width = max(2.0 / 512, 1.6 / size)
    shoots = []
    for turn, share in ((9.0, 0.8), (-9.0, 0.7), (0.0, 1.0)):   # the lead last, on top
        d = _rotate(np.array([0.0, 1.0]), np.radians(turn + rng.uniform(-5.0, 5.0)))
        length = (1.0 - reach - BASE[1]) / d[1] * share
        while True:                     # keep the brush inside the image
            e = np.asarray(BASE) + d * length
            if side <= e[0] <= 1 - side and e[1] <= 1 - reach:
                break
            length *= 0.95
        shoots.append((d, length, rng.uniform(-0.05, 0.05)))
    for i, (d, length, bend) in enumerate(shoots):
        lo, hi = palette.leaf(i, NEEDLE_DARK, NEEDLE_LIGHT)
        end = _needle_spray(card, BASE, d, length, bend, needle, width, lo, hi, seed, i,
                            a_from=length * 0.3, rows=PINE_ROWS, spacing_share=0.07)
        mid = np.asarray(BASE) + d * length * 0.5 + np.array([-d[1], d[0]]) * bend * length * 0.25
        card.twig(_bezier(BASE, 2 * mid - 0.5 * (np.asarray(BASE) + end), end, 12), 0.0045,
                  0.002, NEEDLE_TWIG)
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
    sites = _leaves_on(rng, main, 0.1, 0.06, (12, 26), min_up=-0.1)
    for shoot in shoots:
        sites += _leaves_on(rng, shoot, 0.12, 0.065, (12, 26), min_up=-0.1)
        card.twig(shoot, 0.0028, 0.0016, WILLOW_TWIG)
    card.twig(main, 0.0042, 0.0018, WILLOW_TWIG)
    leaves = [_drawn_leaf(rng, p + d * 0.01, d, _lanceolate, length=(0.24, 0.34),
                          width=(0.11, 0.14), bend=0.1, tint=(0.04, 0.06)) for p, d in sites]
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
            leaflets.append((f, _fitted_leaf(
                p, d, length, 0.022 + 0.008 * np.sin(np.pi * f), _leaflet,
                bend=side * rng.uniform(0.04, 0.1),
                tint=frond_tint + rng.uniform(-0.03, 0.03, 3) + rng.uniform(-0.04, 0.04))))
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
    if palette.tint == "custom":   # custom colours the petals (see palette.py)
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
            leaf = _fitted_leaf(c + d * 0.01, d, length, length * rng.uniform(0.45, 0.55),
                                _ovate, bend=rng.uniform(-0.08, 0.08),
                                tint=rng.uniform(-0.04, 0.04, 3))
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


# One generator per kind; ``leaf_surface`` dispatches through this table. Each returns the
# card's (colour, height, normals), ``_Card.finish``.

# --- the conifers' needles: one stroke per needle, drawn as seen from the side ----------

def _needle_strokes(card: _Card, starts, ends, width: float, base, tip, shade) -> None:
    """Straight needles from ``starts`` to ``ends`` (n, 2), half ``width`` at the base
    tapering to a point, coloured from ``base`` to ``tip`` along each and darkened by its
    ``shade`` (n,) in 0..1, painted in the order given (back to front)."""
    pixel = card.pixel
    for a, b, k in zip(starts, ends, shade):
        box = card.box([a, b], width + 2 * pixel)
        d, t = _segment_distance(card.u[box], card.v[box], *a, *b)
        w = width * (1.0 - 0.65 * t) + 0.35 * pixel
        # Half a pixel of soft edge: needles are too thin for a full pixel each side.
        cov = np.clip(0.5 + 2.0 * (w - d) / pixel, 0.0, 1.0) * (t < 1.0)
        colour = _mix(base, tip, 0.6 * t ** 1.5) * (0.8 + 0.4 * k)   # 1 on average
        card.over(box, colour, cov)


def _shoot_needles(start, direction, length: float, needle: float, count: int, *,
                   from_share: float, theta: tuple, ranks: bool, seed: int, index: int):
    """The needles of one straight shoot: ``count`` of them from ``from_share`` of its
    length to its tip, each leaving the shoot at an angle in ``theta`` (degrees) and
    turned round it by phi: anywhere (all round) or, with ``ranks``, near the card's plane
    on either side (two flat ranks). Returns (starts, ends, depth, shade), the ends
    foreshortened as a camera across the card sees them; depth > 0 is in front."""
    d = np.asarray(direction, dtype=np.float64)
    n = np.array([-d[1], d[0]])
    j = np.arange(count)
    h1, h2, h3, h4 = (_hash01(j, np.full(count, index * 8 + k), seed) for k in range(4))
    along = from_share + (1.0 - from_share) * (j + 0.5 * h1) / count
    if ranks:
        phi = np.where(j % 2 == 0, 0.0, np.pi) + np.radians(30.0) * (h2 - 0.5)
    else:
        phi = 2.0 * np.pi * h2
    th = np.radians(theta[0] + (theta[1] - theta[0]) * h3)
    # Needles are shorter near the tip of the shoot (the newest) and vary one by one.
    size = needle * (0.8 + 0.35 * h4) * (0.6 + 0.4 * _ramp((1.0 - along) / 0.2, 0.0, 1.0))
    p0 = np.asarray(start, dtype=np.float64) + np.outer(along * length, d)
    flat = np.cos(th)[:, None] * d + (np.sin(th) * np.cos(phi))[:, None] * n
    ends = p0 + flat * size[:, None]
    depth = np.sin(th) * np.sin(phi)
    return p0, ends, depth, 0.5 + 0.5 * depth


def _inside_card(points: np.ndarray, pixel: float) -> bool:
    """Whether every point keeps MARGIN (and two pixels) clear of the card's edges, except
    near the bottom centre, where the shoots attach."""
    lo, hi = MARGIN + 2 * pixel, 1.0 - MARGIN - 2 * pixel
    u, v = points[:, 0], points[:, 1]
    bottom_ok = (v >= lo) | (np.abs(u - BASE[0]) < 0.05)
    return bool(((u >= lo) & (u <= hi) & (v <= hi) & bottom_ok).all())


def _brush_shoot(card, start, direction, length, needle, count, lo, hi, width, seed, index,
                 **how) -> np.ndarray:
    """One shoot with its needles: those behind it, the shoot, those in front; the shoot
    shortened until its needles stay inside the card."""
    for _ in range(60):
        p0, ends, depth, shade = _shoot_needles(start, direction, length, needle, count,
                                                seed=seed, index=index, **how)
        if _inside_card(ends, card.pixel):
            break
        length *= 0.95
    order = np.argsort(depth, kind="stable")
    back, front = order[depth[order] < 0.0], order[depth[order] >= 0.0]
    _needle_strokes(card, p0[back], ends[back], width, lo, hi, shade[back])
    end = np.asarray(start) + np.asarray(direction) * length
    card.twig(np.array([start, end]), 0.0030, 0.0012, CONIFER_SHOOT)
    _needle_strokes(card, p0[front], ends[front], width, lo, hi, shade[front])
    return end


def _branchlet(rng, reach: float, side_angle: tuple, side_count: int):
    """A branchlet's shoots (start, direction, length), painted in this order: a leading
    shoot from the base, slightly tilted, and ``side_count`` alternating side shoots
    leaving it at ``side_angle`` degrees, shorter towards its tip, all inside the image."""
    tilt = rng.uniform(-0.08, 0.08)
    lead_d = np.array([np.sin(tilt), np.cos(tilt)])
    lead_len = (1.0 - reach - BASE[1]) / lead_d[1]
    shoots = []
    side = rng.choice([-1.0, 1.0])
    for k in range(side_count):
        f = 0.2 + 0.55 * k / max(side_count - 1, 1)
        start = np.asarray(BASE) + lead_d * lead_len * f
        d = _rotate(lead_d, side * np.radians(rng.uniform(*side_angle)))
        length = rng.uniform(0.38, 0.46) * (1.0 - 0.55 * f)
        for _ in range(40):   # keep the shoot's tip and needles inside the image
            e = start + d * length
            if reach <= e[0] <= 1 - reach and reach <= e[1] <= 1 - reach:
                break
            length *= 0.95
        shoots.append((start, d, length))
        side = -side
    shoots.reverse()          # upper side shoots first, the long lower ones over them
    shoots.append((np.asarray(BASE), lead_d, lead_len))
    return shoots


def _needle_branchlet(size: int, seed: int, palette: _Palette, *, needle: float, theta: tuple,
                      ranks: bool, density: float, colours: tuple,
                      side_angle=(50.0, 62.0), side_count: int = 6) -> tuple:
    """A branchlet of shoots clothed in needles from base to tip (spruce, Douglas-fir,
    fir), ``density`` needles per unit of shoot length."""
    rng = np.random.default_rng(seed)
    card = _Card(size)
    reach = needle * 1.15 + MARGIN
    width = max(1.3 / 512, 1.1 / size)
    shoots = _branchlet(rng, reach, side_angle, side_count)
    for i, (start, d, length) in enumerate(shoots):
        lo, hi = palette.leaf(i, *colours)
        # The lead's needles start a needle's reach up, clear of the card's bottom edge.
        lead = i == len(shoots) - 1
        begin = (MARGIN + 0.8 * needle) / length if lead else 0.04
        _brush_shoot(card, start, d, length, needle, max(8, int(density * length)), lo, hi,
                     width, seed, i, from_share=begin, theta=theta, ranks=ranks)
    return card.finish()


def _leaves_spruce(size: int, seed: int, palette: _Palette) -> tuple:
    """A spruce branchlet: short stiff dark needles standing out all round every shoot."""
    return _needle_branchlet(size, seed, palette, needle=0.06, theta=(45.0, 75.0), ranks=False,
                             density=420.0, colours=(SPRUCE_NEEDLE, SPRUCE_NEEDLE_TIP))


def _leaves_douglas(size: int, seed: int, palette: _Palette) -> tuple:
    """A Douglas-fir branchlet: longer, softer, lighter needles all round every shoot."""
    return _needle_branchlet(size, seed, palette, needle=0.085, theta=(40.0, 70.0),
                             ranks=False, density=300.0,
                             colours=(DOUGLAS_NEEDLE, DOUGLAS_NEEDLE_TIP),
                             side_angle=(34.0, 44.0), side_count=4)


def _leaves_fir(size: int, seed: int, palette: _Palette) -> tuple:
    """A fir's flat spray: needles in two ranks nearly square to each shoot, the shoot
    showing between them; side shoots wide apart, as a fir's spray lies flat."""
    return _needle_branchlet(size, seed, palette, needle=0.07, theta=(70.0, 88.0), ranks=True,
                             density=280.0, colours=(FIR_NEEDLE, FIR_NEEDLE_TIP),
                             side_angle=(66.0, 78.0), side_count=5)


def _leaves_pine_tuft(size: int, seed: int, palette: _Palette) -> tuple:
    """A pine's shoot ends: a lead shoot and one or two beside it, bare below, each ending
    in a tuft of long needles standing out all round it, the longest behind the tip."""
    rng = np.random.default_rng(seed)
    card = _Card(size)
    needle = 0.30
    reach = needle * 0.75 + MARGIN
    width = max(1.5 / 512, 1.2 / size)
    shoots = []
    for turn, share in ((-26.0, 0.55), (22.0, 0.62), (0.0, 0.8)):   # the lead last, on top
        d = _rotate(np.array([0.0, 1.0]), np.radians(turn + rng.uniform(-4.0, 4.0)))
        length = (1.0 - reach - BASE[1]) / d[1] * share
        shoots.append((d, length))
    for i, (d, length) in enumerate(shoots):
        lo, hi = palette.leaf(i, PINE_NEEDLE, PINE_NEEDLE_TIP)
        _brush_shoot(card, np.asarray(BASE), d, length, needle, 70, lo, hi, width, seed, i,
                     from_share=0.45, theta=(18.0, 55.0), ranks=False)
    return card.finish()

LEAF_KINDS = {
    "broad": _leaves_broad,
    "oval": _leaves_oval,
    "needles": _leaves_needles,
    "pine": _leaves_pine,
    "strap": _leaves_strap,
    "palm": _leaves_palm,
    "blossom": _leaves_blossom,
    "tufts": _leaves_pine_tuft,
    "spruce": _leaves_spruce,
    "douglas": _leaves_douglas,
    "fir": _leaves_fir,
}


class LeafSurface(NamedTuple):
    """One leaf card's maps, from one painting: ``color`` (sRGB RGBA, as ``leaf_texture``),
    ``height`` (the relief, image units, 0 where transparent; each shape's own relief
    where it lies on top), ``normal`` (tangent-space normals, each shape's from its own
    relief, encoded as in ``normals``; flat where transparent)."""
    color: np.ndarray
    height: np.ndarray
    normal: np.ndarray


def leaf_surface(kind: str = "broad", size: int = 256, seed: int = 0, tint: str = "none",
                 color=DEFAULT_LEAF_COLOR) -> LeafSurface:
    """The leaf card of ``leaf_texture`` with its relief and normal map (``LeafSurface``).

    Raises ValueError naming an unknown kind or tint, or a colour that is not three
    values in 0..1.
    """
    make = _lookup(LEAF_KINDS, kind, "leaf kind")
    if tint not in TINTS:
        raise ValueError(f"unknown leaf tint {tint!r}; expected one of {', '.join(TINTS)}")
    rgb = np.asarray(color, dtype=np.float64)
    if rgb.shape != (3,) or not np.all((rgb >= 0.0) & (rgb <= 1.0)):
        raise ValueError(f"leaf color must be three values in 0..1, got {color!r}")
    rgba, height, n = make(size, seed, _Palette(tint, rgb, seed))
    return LeafSurface(rgba, height, normals.encode(n))


def leaf_texture(kind: str = "broad", size: int = 256, seed: int = 0, tint: str = "none",
                 color=DEFAULT_LEAF_COLOR) -> np.ndarray:
    """An RGBA leaf card of ``kind`` on a transparent background, (size, size, 4) float32,
    coloured by ``tint`` (``color``, sRGB 0..1, for "custom"); the kinds are described in
    this module's docstring, the tints in palette.py's.

    Raises ValueError naming an unknown kind or tint, or a colour that is not three
    values in 0..1.
    """
    return leaf_surface(kind, size, seed, tint, color).color


def leaf_cluster_texture(size: int = 256, seed: int = 0) -> np.ndarray:
    """The default leaf card (``broad``, tint ``none``) on a transparent background;
    (size, size, 4) float32.

    Green almond leaves with a midrib, each on a thin brown stalk; all stalks meet at the
    bottom centre of the image (row 0 is the bottom), where the frond quad attaches to
    its branch. Alpha is 1 inside leaves and stalks, 0 elsewhere, with a one-pixel soft
    edge.
    """
    return leaf_texture("broad", size, seed)
