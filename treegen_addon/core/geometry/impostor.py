"""Impostor far LOD: the views the tree is rendered from, where each lands in one atlas, and
the card mesh that shows them (beyond the chapter).

The cards are vertical quads crossing at the trunk, one per view, view k seen along the
horizontal direction at azimuth 180 deg x k / views (an orthographic view seen from behind is
the mirror image, so half a turn covers every side). Each quad is cropped to the opaque
pixels of its view, so the card's outline is the tree's. The rendering itself happens in
blender/impostor.py; everything measured or laid out lives here, as arrays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..model import MeshArrays

MARGIN = 0.02         # of the view's size, around the tree's projected bounds
ALPHA_OPAQUE = 0.5    # an atlas pixel counts as the tree above this alpha (the MASK cutoff)


@dataclass(frozen=True)
class View:
    azimuth: float            # radians
    normal: np.ndarray        # (3,) horizontal, toward the camera
    right: np.ndarray         # (3,) horizontal, the card's +s
    centre: tuple             # (s, z) of the view's square in card coordinates
    size: float               # side of the square the camera sees, metres


def atlas_grid(views: int) -> tuple[int, int]:
    """(columns, rows) of the atlas: as square as possible."""
    cols = int(math.ceil(math.sqrt(views)))
    return cols, int(math.ceil(views / cols))


def plan_views(positions: np.ndarray, views: int) -> list[View]:
    """One square orthographic view per azimuth, framing the tree's projection with a
    small margin (the same size for every view, so the atlas cells share one scale)."""
    pos = np.asarray(positions, np.float64)
    out = []
    frames = []
    for k in range(views):
        a = math.pi * k / views
        normal = np.array([math.cos(a), math.sin(a), 0.0])
        right = np.array([-math.sin(a), math.cos(a), 0.0])
        s = pos @ right
        frames.append((a, normal, right, s.min(), s.max()))
    z0, z1 = float(pos[:, 2].min()), float(pos[:, 2].max())
    size = max(max(f[4] - f[3] for f in frames), z1 - z0) * (1.0 + 2.0 * MARGIN)
    for a, normal, right, s0, s1 in frames:
        out.append(View(azimuth=a, normal=normal, right=right,
                        centre=((s0 + s1) / 2.0, (z0 + z1) / 2.0), size=size))
    return out


def alpha_box(alpha: np.ndarray, threshold: float = ALPHA_OPAQUE):
    """(x0, x1, y0, y1) pixel edges of the pixels above ``threshold`` in a (rows, cols)
    alpha image stored bottom row first (Blender's order); None when there are none."""
    ys, xs = np.nonzero(alpha > threshold)
    if len(xs) == 0:
        return None
    return int(xs.min()), int(xs.max()) + 1, int(ys.min()), int(ys.max()) + 1


def card_corners(view: View, box, resolution: int) -> np.ndarray:
    """(4, 2) card coordinates (s, z) of a pixel box of the view: bottom-left, bottom-right,
    top-right, top-left."""
    x0, x1, y0, y1 = box
    px = view.size / resolution
    s0 = view.centre[0] - view.size / 2.0
    z0 = view.centre[1] - view.size / 2.0
    return np.array([[s0 + x0 * px, z0 + y0 * px], [s0 + x1 * px, z0 + y0 * px],
                     [s0 + x1 * px, z0 + y1 * px], [s0 + x0 * px, z0 + y1 * px]])


def card_mesh(views: list, boxes: list, resolution: int, root_bone: int = 0) -> MeshArrays:
    """The crossed cards: one quad per view with an opaque box, in its vertical plane through
    the trunk (the tree-space Z axis), UVs into the view's atlas cell; every vertex on the
    root bone (so the cards sway with the trunk's base, i.e. stand still)."""
    cols, rows = atlas_grid(len(views))
    positions, uvs, tris = [], [], []
    for k, (view, box) in enumerate(zip(views, boxes)):
        if box is None:
            continue
        sz = card_corners(view, box, resolution)
        base = len(positions) * 4
        positions.append(sz[:, :1] * view.right[None, :] + sz[:, 1:] * np.array([0, 0, 1.0]))
        col, row = k % cols, k // cols
        x0, x1, y0, y1 = box
        cell = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], np.float64) / resolution
        uvs.append((cell + [col, row]) / [cols, rows])
        tris.append([[base, base + 1, base + 2], [base, base + 2, base + 3]])
    pos = np.concatenate(positions).astype(np.float32) if positions else np.zeros((0, 3), np.float32)
    uv = np.concatenate(uvs).astype(np.float32) if uvs else np.zeros((0, 2), np.float32)
    triangles = np.array(tris, np.int32).reshape(-1, 3)
    n_faces, n_verts = len(triangles), len(pos)
    return MeshArrays(
        positions=pos,
        triangles=triangles,
        corner_uv=uv[triangles.ravel()] if n_faces else np.zeros((0, 2), np.float32),
        material_index=np.zeros(n_faces, np.int32),
        smooth=np.zeros(n_faces, bool),
        vertex_bone=np.full(n_verts, root_bone, np.int32),
        vertex_node=np.zeros(n_verts, np.int32),
        branch_vertex_range=np.array([[0, n_verts]], np.int64),
        branch_face_range=np.array([[0, n_faces]], np.int64),
    )


def card_wind(card: MeshArrays, height: float) -> None:
    """Shader-wind channels for the cards (see vertex_wind.py): no flutter, phase or branch
    bend, no occlusion (it is in the picture); main bend and movement by height."""
    h = np.clip(card.positions[:, 2] / max(height, 1e-6), 0.0, 1.0).astype(np.float32)
    card.wind_color = np.zeros((card.vertex_count, 4), np.float32)
    card.wind_color[:, 3] = 1.0
    card.wind_uv = np.stack([h, h], axis=1)


def silhouette_bounds(card: MeshArrays, view: View) -> tuple:
    """(s0, s1, z0, z1) of the card quad in a view's plane (for tests and stats)."""
    s = card.positions.astype(np.float64) @ view.right
    return float(s.min()), float(s.max()), float(card.positions[:, 2].min()), \
        float(card.positions[:, 2].max())
