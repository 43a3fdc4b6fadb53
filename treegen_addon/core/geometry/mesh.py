"""Phase two, geometry: branch rings, tips and fronds as flat arrays (seed AddBranchSegment,
AddBranchFrond, BuildSkinInfo), built with numpy - one array operation per node kind.

Layout: vertices and triangles are grouped by branch (in BEGIN order); inside a branch come
the rings and the tip along the branch, then the branch's fronds (their cards or, with
twig_leaves, their twigs: core/geometry/twigs.py). Each vertex is bound with weight 1 to one bone, as
the seed's rigid skin.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from ..growth.fronds import frond_sizes
from ..model import BEGIN, END, FROND, SEGMENT, MeshArrays, Nodes
from ..params import TreeGrowthProperties
from . import clearance, foliage, leaf_outline, twigs
from .skeleton import chain_order

FROND_VERTS = 16   # per leaf card of the chapter's full quads (cut-out cards: frond_layout)
FROND_TRIS = 8


@dataclass(frozen=True)
class FrondLayout:
    """One leaf card's vertices and triangles: two crossed planes (along right, then along
    ortho), each a front and a back copy of the card's outline, a triangle fan each.

    Per vertex: ``side`` and ``up``, coefficients on (right*fX or ortho*fY, axis*fZ), i.e.
    the outline corner (u, v) as side = 2u - 1, up = v, so its UV is its place in the
    texture; ``along_ortho`` says which plane; ``uv``. ``tris`` index the card's vertices,
    face after face. With the full quad this is the seed's 16 vertices (its UVs flipped to
    Blender's V-up convention) and 8 triangles, in the seed's order."""

    side: np.ndarray
    up: np.ndarray
    along_ortho: np.ndarray
    uv: np.ndarray
    tris: np.ndarray

    @property
    def verts(self) -> int:
        return len(self.side)

    @property
    def tri_count(self) -> int:
        return len(self.tris)


@functools.lru_cache(maxsize=None)
def frond_layout(outline: tuple = leaf_outline.QUAD) -> FrondLayout:
    """The card layout for a counter-clockwise UV outline (see core/geometry/leaf_outline.py). The
    front runs clockwise in UV from the outline's first corner, as the seed's quad
    (0,0), (0,1), (1,1), (1,0); the back is the front reversed."""
    ccw = np.asarray(outline, np.float64)
    front = np.concatenate([ccw[:1], ccw[:0:-1]])     # clockwise, same first corner
    back = front[::-1]
    k = len(front)
    face_uv = np.concatenate([front, back, front, back])
    fan = np.array([[0, i, i + 1] for i in range(1, k - 1)], np.int32)
    tris = np.concatenate([fan + f * k for f in range(4)]).astype(np.int32)
    return FrondLayout(
        side=face_uv[:, 0] * 2.0 - 1.0,
        up=face_uv[:, 1].copy(),
        along_ortho=np.array([0] * (2 * k) + [1] * (2 * k), bool),
        uv=face_uv.astype(np.float32),
        tris=tris,
    )


def card_layout(p: TreeGrowthProperties) -> FrondLayout:
    """The layout of the tree's leaf cards: cut out (leaf_card_cutout) or the full quad."""
    return frond_layout(leaf_outline.card_outline(p.leaf_kind, p.leaf_card_cutout,
                                                  p.leaf_image))


def ring_angles(sides: int):
    """cos and sin of the ring's vertex angles. Branch_Resolution counts the seam twice, so
    a ring has Branch_Resolution - 1 distinct vertices (Blender keeps UVs per corner, so the
    seam needs no duplicated vertex). libm, not numpy, for bit-identical results."""
    a = [2.0 * math.pi * j / sides for j in range(sides)]
    return (np.array([math.cos(x) for x in a]), np.array([math.sin(x) for x in a]))


@dataclass(frozen=True)
class Detail:
    """How much of the virtual tree a mesh shows (levels of detail drop some of it).

    ``sides``: ring sides (None: Branch_Resolution - 1). ``ring_stride``: on nodes thinner
    than ``thin_radius`` only every stride-th SEGMENT ring is kept (a branch's BEGIN ring and
    its tip always are). ``frond_stride``: every stride-th frond is kept. ``twigs``: with
    twig_leaves set, fronds are twigs (core/geometry/twigs.py); off, the chapter's cluster cards,
    which cover the same space with fewer triangles (what a distant level wants)."""

    sides: int | None = None
    ring_stride: int = 1
    thin_radius: float = 0.0
    frond_stride: int = 1
    twigs: bool = True


FULL_DETAIL = Detail()


def build_mesh(nodes: Nodes, governing: np.ndarray, p: TreeGrowthProperties,
               n_branches: int, detail: Detail = FULL_DETAIL, obstacles=None) -> MeshArrays:
    """The mesh of ``nodes``. ``obstacles`` (growth.obstacles.Obstacles in tree space, or
    None): bark, twigs and leaf cards are kept out of them (core/geometry/clearance.py)."""
    sides = detail.sides or p.branch_resolution - 1
    kind = nodes.type
    is_ring = _kept_rings(nodes, detail)
    is_frond = _kept_fronds(nodes, detail)
    ring_parent = _ring_parents(nodes, is_ring)
    kept_segment = (kind == SEGMENT) & is_ring
    layout = card_layout(p)
    use_twigs = twigs.enabled(p) and detail.twigs
    v_coord = _ring_v(nodes, p)
    fronds = _frond_blocks(nodes, np.flatnonzero(is_frond), p, layout, v_coord, use_twigs)
    if obstacles is not None:
        fronds = clearance.fit_fronds(fronds, nodes, obstacles, p.obstacle_response)
        is_frond = np.zeros(len(nodes), bool)
        is_frond[fronds.uids] = True
    frond_verts, frond_tris = fronds.verts, len(fronds.triangles)
    vert_count = np.where(is_ring, sides, 0) + np.where(kind == END, 1, 0)
    vert_count += np.where(is_frond, frond_verts, 0)
    face_count = np.where(kept_segment, 2 * sides, 0) + np.where(kind == END, sides, 0)
    face_count += np.where(is_frond, frond_tris, 0)

    uid = np.arange(len(nodes))
    order = np.lexsort((uid, is_frond, nodes.branch))
    order = order[(vert_count[order] > 0)]
    vstart = _starts(vert_count, order)
    fstart = _starts(face_count, order)
    n_verts, n_faces = int(vert_count.sum()), int(face_count.sum())

    positions = np.empty((n_verts, 3), np.float64)
    triangles = np.empty((n_faces, 3), np.int32)
    corner_uv = np.empty((n_faces, 3, 2), np.float32)

    _rings(nodes, np.flatnonzero(is_ring), vstart, positions, sides, p)
    if obstacles is not None:
        clearance.pull_back_rings(nodes, np.flatnonzero(is_ring), vstart, sides, positions,
                                  obstacles)
    _segments(nodes, ring_parent, np.flatnonzero(kept_segment), vstart, fstart, sides,
              v_coord, p.texture_scale_u, triangles, corner_uv)
    _tips(nodes, ring_parent, np.flatnonzero(kind == END), vstart, fstart, sides, v_coord,
          p.texture_scale_u, positions, triangles, corner_uv)
    face_node = np.repeat(order, face_count[order])
    leaf_face = kind[face_node] == FROND
    _place_fronds(fronds, vstart, fstart, positions, triangles, corner_uv, leaf_face)

    vertex_node = np.repeat(order, vert_count[order]).astype(np.int32)
    branch_of_sorted = nodes.branch[order]
    return MeshArrays(
        positions=positions.astype(np.float32),
        triangles=triangles,
        corner_uv=corner_uv.reshape(-1, 2),
        material_index=leaf_face.astype(np.int32),
        smooth=~leaf_face,
        vertex_bone=governing[vertex_node],
        vertex_node=vertex_node,
        branch_vertex_range=_ranges(branch_of_sorted, vert_count[order], n_branches),
        branch_face_range=_ranges(branch_of_sorted, face_count[order], n_branches),
    )


def _kept_rings(nodes: Nodes, detail: Detail) -> np.ndarray:
    kind = nodes.type
    ring = (kind == BEGIN) | (kind == SEGMENT)
    if detail.ring_stride > 1:
        thin = nodes.dimensions[:, 0] < detail.thin_radius
        skipped = (kind == SEGMENT) & thin & (nodes.branch_segment % detail.ring_stride != 0)
        ring &= ~skipped
    return ring


def _kept_fronds(nodes: Nodes, detail: Detail) -> np.ndarray:
    frond = nodes.type == FROND
    if detail.frond_stride > 1:
        ordinal = np.cumsum(frond) - 1
        frond &= ordinal % detail.frond_stride == 0
    return frond


def _ring_parents(nodes: Nodes, is_ring: np.ndarray) -> np.ndarray:
    """Per branch node, the nearest kept ring before it along its branch - the ring its
    quads (or tip fan) join. With every ring kept this is simply the parent node."""
    order = chain_order(nodes)
    m = len(order)
    kept = np.where(is_ring[order], np.arange(m), -1)
    last = np.maximum.accumulate(kept)
    previous = np.append(-1, last[:-1])   # a BEGIN opens each branch, so never -1 inside
    out = np.full(len(nodes), -1, dtype=np.int64)
    out[order] = np.where(previous >= 0, order[np.maximum(previous, 0)], -1)
    return out


def _starts(counts: np.ndarray, order: np.ndarray) -> np.ndarray:
    """Per node, where its block starts when blocks are laid out in ``order``."""
    start = np.empty(len(counts), np.int64)
    sorted_counts = counts[order]
    start[order] = np.cumsum(sorted_counts) - sorted_counts
    return start


def _ranges(branch_of_sorted, counts_sorted, n_branches) -> np.ndarray:
    totals = np.bincount(branch_of_sorted, weights=counts_sorted, minlength=n_branches)
    totals = totals.astype(np.int64)
    return np.stack([np.cumsum(totals) - totals, totals], axis=1)


def _ring_v(nodes: Nodes, p: TreeGrowthProperties) -> np.ndarray:
    """V per node: (Iteration + 1) / Max_Iteration_Count x Texture_Scale_V, 0 at a trunk's
    root (the seed's first two nodes share iteration 0; the +1 separates them)."""
    v = (nodes.iteration + 1) / p.max_iteration_count * p.texture_scale_v
    return np.where(nodes.parent < 0, 0.0, v)


def _ortho(nodes: Nodes, uids: np.ndarray) -> np.ndarray:
    """The node plane's second axis: direction x right (right-handed: right, ortho, dir)."""
    return np.cross(nodes.direction[uids], nodes.right[uids])


def _rings(nodes, uids, vstart, positions, sides, p):
    cos, sin = ring_angles(sides)
    right = nodes.right[uids][:, None, :]
    ortho = _ortho(nodes, uids)[:, None, :]
    dims = nodes.dimensions[uids]
    if p.base_flare > 0.0:
        dims = dims * foliage.flare_factor(nodes, uids, p)[:, None]
    ring = (nodes.position[uids][:, None, :]
            + right * (dims[:, 0:1] * cos)[:, :, None]
            + ortho * (dims[:, 1:2] * sin)[:, :, None])
    idx = vstart[uids][:, None] + np.arange(len(cos))
    positions[idx] = ring


def _ring_corners(ring_parent, uids, vstart, sides):
    """Vertex indices of each node's parent ring (P) and own ring (C), j and j+1 (seam)."""
    j = np.arange(sides)
    j1 = (j + 1) % sides
    ps = vstart[ring_parent[uids]][:, None]
    cs = vstart[uids][:, None]
    return ps + j, ps + j1, cs + j, cs + j1


def _segments(nodes, ring_parent, uids, vstart, fstart, sides, v_coord, scale_u, triangles,
              corner_uv):
    """Two triangles per quad between the parent's ring and this ring, outward facing:
    (P_j, P_j+1, C_j+1) and (P_j, C_j+1, C_j). Filled into preallocated blocks: building them
    with nested stacks made int64/float64 temporaries several times the output's size."""
    n = len(uids)
    if n == 0:
        return
    p0, p1, c0, c1 = _ring_corners(ring_parent, uids, vstart, sides)
    tri = np.empty((n, sides, 2, 3), np.int32)
    tri[:, :, 0, 0] = p0
    tri[:, :, 0, 1] = p1
    tri[:, :, 0, 2] = c1
    tri[:, :, 1, 0] = p0
    tri[:, :, 1, 1] = c1
    tri[:, :, 1, 2] = c0
    idx = fstart[uids][:, None] + np.arange(2 * sides)
    triangles[idx] = tri.reshape(n, 2 * sides, 3)

    u0 = (np.arange(sides) / sides * scale_u)[None, :]
    u1 = ((np.arange(sides) + 1) / sides * scale_u)[None, :]   # the seam corner gets U = 1
    vp = v_coord[ring_parent[uids]][:, None]
    vc = v_coord[uids][:, None]
    uv = np.empty((n, sides, 2, 3, 2), np.float32)
    uv[:, :, 0, 0, 0], uv[:, :, 0, 0, 1] = u0, vp
    uv[:, :, 0, 1, 0], uv[:, :, 0, 1, 1] = u1, vp
    uv[:, :, 0, 2, 0], uv[:, :, 0, 2, 1] = u1, vc
    uv[:, :, 1, 0, 0], uv[:, :, 1, 0, 1] = u0, vp
    uv[:, :, 1, 1, 0], uv[:, :, 1, 1, 1] = u1, vc
    uv[:, :, 1, 2, 0], uv[:, :, 1, 2, 1] = u0, vc
    corner_uv[idx] = uv.reshape(n, 2 * sides, 3, 2)


def _tips(nodes, ring_parent, uids, vstart, fstart, sides, v_coord, scale_u, positions,
          triangles, corner_uv):
    """An END node: one tip vertex at the node and a fan to the parent's ring."""
    if len(uids) == 0:
        return
    positions[vstart[uids]] = nodes.position[uids]
    p0, p1, _, _ = _ring_corners(ring_parent, uids, vstart, sides)
    tip = np.broadcast_to(vstart[uids][:, None], p0.shape)
    idx = fstart[uids][:, None] + np.arange(sides)
    triangles[idx] = np.stack([p0, p1, tip], -1)

    j = np.arange(sides)
    vp = np.broadcast_to(v_coord[ring_parent[uids]][:, None], p0.shape)
    vt = np.broadcast_to(v_coord[uids][:, None], p0.shape)
    u0 = np.broadcast_to(j / sides * scale_u, p0.shape)
    u1 = np.broadcast_to((j + 1) / sides * scale_u, p0.shape)
    um = np.broadcast_to((j + 0.5) / sides * scale_u, p0.shape)
    corner_uv[idx] = np.stack([np.stack([u0, vp], -1), np.stack([u1, vp], -1),
                               np.stack([um, vt], -1)], 2)


@dataclass
class FrondBlocks:
    """Every kept frond's block of vertices, the same triangles for each: its cards (the
    chapter's crossed quads or their cut-out outlines) or, with twig_leaves, its twigs.

    ``positions`` (n, V, 3) per frond ``uids``; ``triangles`` (T, 3) index a frond's block;
    ``uv`` (n or 1, T, 3, 2); ``bark`` (T,): which of the faces are bark (the twigs')."""

    uids: np.ndarray
    positions: np.ndarray
    triangles: np.ndarray
    uv: np.ndarray
    bark: np.ndarray

    @property
    def verts(self) -> int:
        return self.positions.shape[1]

    def subset(self, rows: np.ndarray) -> "FrondBlocks":
        uv = self.uv if len(self.uv) == 1 else self.uv[rows]
        return FrondBlocks(self.uids[rows], self.positions[rows], self.triangles, uv,
                           self.bark)


def _frond_blocks(nodes, uids, p, layout, v_coord, use_twigs) -> FrondBlocks:
    if use_twigs:
        return _twig_blocks(nodes, uids, p, layout, v_coord)
    return _card_blocks(nodes, uids, p, layout)


def _card_blocks(nodes, uids, p, layout) -> FrondBlocks:
    """Each frond's cards (Leaf Cards of them, card after card): the seed's two crossed
    quads on the card's frame (right, ortho, axis), or their cut-out outlines."""
    nv, cards = layout.verts, p.leaf_cards
    positions = np.empty((len(uids), nv * cards, 3), np.float64)
    triangles = np.concatenate([layout.tris + card * nv for card in range(cards)])
    uv = np.tile(layout.uv[layout.tris], (cards, 1, 1))[None]
    bark = np.zeros(len(triangles), bool)
    if len(uids):
        size = foliage.card_sizes(nodes, uids, p, frond_sizes(nodes, uids, p))
        side_len = np.where(layout.along_ortho[None, :], size[:, 1:2], size[:, 0:1])
        for card, (right, ortho, axis) in enumerate(foliage.card_frames(nodes, uids, p)):
            right, ortho, axis = right[:, None, :], ortho[:, None, :], axis[:, None, :]
            side_axis = np.where(layout.along_ortho[None, :, None], ortho, right)
            verts = (nodes.position[uids][:, None, :]
                     + side_axis * (side_len * layout.side)[:, :, None]
                     + axis * (size[:, 2:3] * layout.up)[:, :, None])
            foliage.rest_on_ground(verts, p)
            positions[:, card * nv:(card + 1) * nv] = verts
    return FrondBlocks(uids, positions, triangles.astype(np.int32), uv, bark)


def _twig_blocks(nodes, uids, p, layout, v_coord) -> FrondBlocks:
    """Each frond's cards as twigs carrying small leaf cards (core/geometry/twigs.py); the
    twigs' own faces are bark."""
    tv, tt = twigs.block_size(p, layout)
    cards = p.leaf_cards
    if len(uids) == 0:
        bark = np.tile(np.arange(tt) < twigs.TWIG_TRIS, cards)
        return FrondBlocks(uids, np.empty((0, tv * cards, 3)), np.zeros((tt * cards, 3),
                           np.int32), np.empty((0, tt * cards, 3, 2), np.float32), bark)
    size = foliage.card_sizes(nodes, uids, p, frond_sizes(nodes, uids, p))
    block = twigs.build(nodes, uids, foliage.card_frames(nodes, uids, p), size, p, layout,
                        v_coord[uids])
    verts = block["positions"]
    np.maximum(verts[..., 2], 0.0, out=verts[..., 2])   # no twig or leaf below the ground
    return FrondBlocks(uids, verts, block["triangles"], block["uv"], block["bark"])


def _place_fronds(fronds: FrondBlocks, vstart, fstart, positions, triangles, corner_uv,
                  leaf_face):
    """Copy the frond blocks into the mesh; the twigs' faces are bark (``leaf_face``
    False)."""
    uids = fronds.uids
    if len(uids) == 0:
        return
    nt = len(fronds.triangles)
    _copy_blocks(positions, vstart[uids], fronds.positions)
    _copy_blocks(triangles, fstart[uids],
                 vstart[uids][:, None, None].astype(np.int32) + fronds.triangles[None])
    _copy_blocks(corner_uv, fstart[uids], np.broadcast_to(fronds.uv, (len(uids), nt, 3, 2)))
    if fronds.bark.any():
        fidx = fstart[uids][:, None] + np.arange(nt)
        leaf_face[fidx[:, fronds.bark]] = False


def _copy_blocks(dest: np.ndarray, starts: np.ndarray, blocks: np.ndarray):
    """``dest[starts[i]:starts[i] + k] = blocks[i]`` for blocks of k rows each. A branch's
    fronds lie one after another in the mesh, so the blocks are copied a run of them at a
    time, as slices: a fancy index over every row costs several times as much (aspen's
    fronds, 3 ms)."""
    n, k = blocks.shape[:2]
    breaks = (np.flatnonzero(np.diff(starts) != k) + 1).tolist()
    for first, stop in zip([0] + breaks, breaks + [n]):
        at = int(starts[first])
        dest[at:at + (stop - first) * k] = blocks[first:stop].reshape((-1,) + blocks.shape[2:])
