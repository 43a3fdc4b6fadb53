"""Twigs: a frond card turned into a thin twig carrying small leaf cards (beyond the chapter).

The chapter hangs one big cluster card (1.5-2 m across at its demo sizes) at each frond
node, which reads as a solid lump in a close render. With ``twig_leaves`` > 0, each of a
frond's cards (as ``foliage.card_frames`` turns and ``foliage.card_sizes`` sizes them)
becomes instead:

- a twig: a tapered three-sided tube from the frond node, as long as the card was tall
  (or as its tip can reach before the ground), along the card's axis and sagging by
  ``twig_droop`` (a parabola: the tip sits droop x length below the straight line),
  ending in a point;
- ``twig_leaves`` leaf cards along it, from ``twig_leaf_start`` of its length to the tip:
  one plane each (a front and a back copy of the card's outline, cut out or the whole
  quad), ``twig_leaf_size`` tall and as wide (the textures are square), leaning
  ``twig_leaf_angle`` away from the twig, turned by the golden angle from one leaf to the
  next (alternate phyllotaxis), the last leaf at the tip pointing on along the twig.
  Each card's face turns toward the sky as far as its axis allows, tilted toward its own
  side of the twig (SKY + SIDE_TURN x the side's level part: a leaf under the twig turns
  up, as leaves twist their stalks to the light), so a crown shows leaves seen from above
  and from the side.

Twigs need no bones: every vertex belongs to its frond node (``MeshArrays.vertex_node``),
so it is skinned, swayed and shader-winded exactly as the frond card was. Per twig, a
32-bit hash of the frond's UID (not the growth's random stream, which stays untouched)
turns its first leaf and scales its leaves by 0.8-1.2. Angles come from tables computed
with ``math``; the arrays only see multiplications, additions, divisions and square roots,
so the mesh is bit-identical on every numpy build (as core/geometry/mesh.py).
"""

from __future__ import annotations

import functools
import math

import numpy as np

from . import rows
from ..model import Nodes
from ..params import TreeGrowthProperties

SIDES = 3                       # a twig's ring: a triangle (it is millimetres thick)
RINGS = (0.0, 0.5)              # where along a twig its rings sit; the tip closes it at 1
RING_TAPER = (1.0, 0.55)        # ring radius over the base radius
TWIG_VERTS = SIDES * len(RINGS) + 1
TWIG_TRIS = 2 * SIDES * (len(RINGS) - 1) + SIDES
GOLDEN_ANGLE = math.pi * (3.0 - math.sqrt(5.0))
TURNS = 64                      # a twig's first leaf turns by one of this many steps
SIZE_SPREAD = 0.4               # leaf cards scale by 1 - spread/2 .. 1 + spread/2
GROUND_REACH = 0.95             # a twig's tip stops this share of its height above ground
SKY = np.array([0.0, 0.0, 1.0])
LEVEL = np.array([1.0, 1.0, 0.0])
SIDE_TURN = 0.5                 # how far a leaf's face turns from the sky to its side
DOWN = np.array([0.0, 0.0, -1.0])
_HASH_A, _HASH_B = np.uint64(2654435761), np.uint64(40503)


def enabled(p: TreeGrowthProperties) -> bool:
    return p.twig_leaves > 0


def block_size(p: TreeGrowthProperties, layout) -> tuple[int, int]:
    """(vertices, triangles) of one twig with its leaves; ``layout`` is the leaf card's
    (core/geometry/mesh.py FrondLayout), of which a twig leaf uses the first plane."""
    leaf_v, leaf_t = layout.verts // 2, layout.tri_count // 2
    return TWIG_VERTS + p.twig_leaves * leaf_v, TWIG_TRIS + p.twig_leaves * leaf_t


def twig_hash(uids: np.ndarray, salt: int) -> np.ndarray:
    """[0, 1) per frond UID and salt: the top 24 bits of a 32-bit multiplicative hash."""
    h = ((uids.astype(np.uint64) + np.uint64(1)) * _HASH_A
         + np.uint64(salt) * _HASH_B) & np.uint64(0xFFFFFFFF)
    return (h >> np.uint64(8)).astype(np.float64) / float(1 << 24)


def _unit(v: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    n = rows.length(v)[..., None]
    ok = n > 1e-9
    return np.where(ok, v / np.where(ok, n, 1.0), fallback)


def _leaf_places(p: TreeGrowthProperties) -> np.ndarray:
    """Where along the twig (0..1) each leaf sits: evenly from the start to the tip."""
    n = p.twig_leaves
    start = min(max(p.twig_leaf_start, 0.0), 1.0)
    return np.array([start + (1.0 - start) * (i + 1) / n for i in range(n)])


def build(nodes: Nodes, uids: np.ndarray, frames: list, size: np.ndarray,
          p: TreeGrowthProperties, layout, v_node: np.ndarray) -> dict:
    """Every twig of the fronds ``uids``: per frond, its cards' twigs one after another.

    ``frames`` are the card frames (right, ortho, axis), each (n, 3); ``size`` the cards'
    (n, 3) sizes, whose height is the twig's length; ``v_node`` the fronds' bark V.
    Returns ``positions`` (n, V, 3) and ``uv`` (n, T, 3, 2) per frond, ``triangles``
    (T, 3) indexing a frond's block (the same for every frond) and ``bark`` (T,), which of
    those faces are bark."""
    n = len(uids)
    tv, tt = block_size(p, layout)
    blocks = [_one_twig(nodes, uids, frame, size, p, layout, v_node, card)
              for card, frame in enumerate(frames)]
    positions = np.concatenate([b[0] for b in blocks], axis=1)
    triangles = np.concatenate([b[1] + k * tv for k, b in enumerate(blocks)], axis=0)
    uv = np.concatenate([b[2] for b in blocks], axis=1)
    bark = np.tile(np.arange(tt) < TWIG_TRIS, len(frames))
    return {"positions": positions.reshape(n, -1, 3), "triangles": triangles,
            "uv": uv, "bark": bark}


def _one_twig(nodes, uids, frame, size, p, layout, v_node, card):
    """One card's twig for every frond: (positions (n, V, 3), triangles (T, 3), uv)."""
    right, ortho, axis = frame
    base = nodes.position[uids]
    length = _above_ground(size[:, 2:3], base[:, 2:3], axis[:, 2:3], p.twig_droop)

    def point(t: float) -> np.ndarray:
        return base + axis * (length * t) + DOWN * (length * (p.twig_droop * t * t))

    def tangent(t: float) -> np.ndarray:
        return _unit(axis + DOWN * (2.0 * p.twig_droop * t), axis)

    host_radius = nodes.dimensions[nodes.parent[uids], :2].mean(axis=1)
    tube = _tube(point, right, ortho, np.minimum(p.twig_radius, host_radius)[:, None])
    tube_tris, tube_uv = _tube_faces(p, v_node)
    leaves, leaf_tris, leaf_uv = _leaves(uids, point, tangent, right, ortho, p, layout, card)
    positions = np.concatenate([tube, leaves], axis=1)
    triangles = np.concatenate([tube_tris, leaf_tris]).astype(np.int32)
    uv = np.concatenate([tube_uv, np.broadcast_to(leaf_uv, (len(uids),) + leaf_uv.shape)],
                        axis=1)
    return positions, triangles, uv


def _above_ground(length, height, rise, droop) -> np.ndarray:
    """Twig lengths (n, 1) shortened so that each twig's tip stays above the ground: the
    tip is at height + (rise - droop) x length, and a sagging centre line is lowest at an
    end. (mesh.py then lays what still reaches lower - a leaf's corner - on the ground.)"""
    fall = droop - rise                          # how far the tip drops per metre of twig
    room = np.maximum(height, 0.0) * GROUND_REACH
    limit = np.where(fall > 0.0, room / np.where(fall > 0.0, fall, 1.0), np.inf)
    return np.minimum(length, limit)


def _tube(point, right, ortho, radius) -> np.ndarray:
    """(n, TWIG_VERTS, 3): the rings on the card's (right, ortho), then the tip vertex."""
    cos = [math.cos(2.0 * math.pi * j / SIDES) for j in range(SIDES)]
    sin = [math.sin(2.0 * math.pi * j / SIDES) for j in range(SIDES)]
    tube = np.empty((len(right), TWIG_VERTS, 3))
    for r, (t, taper) in enumerate(zip(RINGS, RING_TAPER)):
        centre = point(t)
        for j in range(SIDES):
            tube[:, r * SIDES + j] = centre + (right * cos[j] + ortho * sin[j]) * (radius * taper)
    tube[:, -1] = point(1.0)
    return tube


def _leaves(uids, point, tangent, right, ortho, p, layout, card):
    """The twig's leaf cards, one plane each with its base on the twig: positions
    (n, leaves x k, 3), their triangles (numbered after the tube's vertices) and UVs."""
    n = len(uids)
    leaf_v, leaf_t = layout.verts // 2, layout.tri_count // 2
    turn0 = np.floor(twig_hash(uids, 2 * card) * TURNS).astype(np.int64)
    scale = 1.0 - SIZE_SPREAD / 2.0 + SIZE_SPREAD * twig_hash(uids, 2 * card + 1)
    leaf_size = (p.twig_leaf_size * p.leaf_scale) * scale[:, None]
    lean = math.radians(p.twig_leaf_angle)
    places = _leaf_places(p)
    # All of a twig's leaves at once, leaf by leaf along the first axis (L, n, ...): the
    # arrays are small, so numpy's cost is per call, and one pass instead of one a leaf
    # (oak: 4 leaves a twig) costs a fraction. The same operations on the same values.
    t = places[:, None, None]
    along = tangent(t)
    turn = np.stack([_turn_table(i)[turn0] for i in range(len(places))])   # cos, sin
    side = _unit(right * turn[..., 0:1] + ortho * turn[..., 1:2], right)
    last = np.arange(len(places)) == len(places) - 1   # the tip's leaf points on, unleaned
    c = np.where(last, 1.0, math.cos(lean))[:, None, None]
    s = np.where(last, 0.0, math.sin(lean))[:, None, None]
    leaf_axis = _unit(along * c + side * s, along)
    face = SKY + (side * LEVEL) * SIDE_TURN
    face = face - leaf_axis * rows.dot(face, leaf_axis)[..., None]
    face = _unit(face, side)
    leaf_right = _unit(rows.cross(face, leaf_axis), right)
    across = (leaf_size / 2.0 * layout.side[:leaf_v])[:, :, None]
    up = (leaf_size * layout.up[:leaf_v])[:, :, None]
    leaves = (point(t)[:, :, None, :] + leaf_right[:, :, None, :] * across
              + leaf_axis[:, :, None, :] * up)                  # (L, n, k, 3)
    leaves = leaves.transpose(1, 0, 2, 3)
    tris = np.concatenate([layout.tris[:leaf_t] + TWIG_VERTS + i * leaf_v
                           for i in range(p.twig_leaves)])
    uv = np.tile(layout.uv[layout.tris[:leaf_t]], (p.twig_leaves, 1, 1))
    return leaves.reshape(n, -1, 3), tris, uv


@functools.lru_cache(maxsize=None)
def _turn_table(i: int) -> np.ndarray:
    """(TURNS, 2) cos and sin of leaf i's turn around its twig for each first-leaf step
    (made once a session: the same for every tree; read-only, as it is shared)."""
    a = [2.0 * math.pi * k / TURNS + i * GOLDEN_ANGLE for k in range(TURNS)]
    table = np.array([[math.cos(x), math.sin(x)] for x in a])
    table.flags.writeable = False
    return table


def _tube_faces(p: TreeGrowthProperties, v_node: np.ndarray):
    """The tube's triangles (outward, as mesh.py's rings) and their UVs per frond."""
    tris, corner_u, corner_t = [], [], []
    for r in range(len(RINGS) - 1):
        for j in range(SIDES):
            j1 = (j + 1) % SIDES
            a, b = r * SIDES + j, r * SIDES + j1
            c, d = a + SIDES, b + SIDES
            tris += [(a, b, d), (a, d, c)]
            corner_u += [(j, j + 1, j + 1), (j, j + 1, j)]
            corner_t += [(RINGS[r], RINGS[r], RINGS[r + 1]), (RINGS[r], RINGS[r + 1],
                                                                RINGS[r + 1])]
    last = (len(RINGS) - 1) * SIDES
    for j in range(SIDES):
        tris.append((last + j, last + (j + 1) % SIDES, TWIG_VERTS - 1))
        corner_u.append((j, j + 1, j + 0.5))
        corner_t.append((RINGS[-1], RINGS[-1], 1.0))
    u = np.array(corner_u) / SIDES * p.texture_scale_u
    # Along the twig the bark's V advances as over one iteration of its branch.
    dv = p.texture_scale_v / p.max_iteration_count
    v = v_node[:, None, None] + np.array(corner_t)[None] * dv
    uv = np.empty((len(v_node), len(tris), 3, 2), np.float32)
    uv[..., 0] = u[None]
    uv[..., 1] = v
    return np.array(tris, np.int32), uv
