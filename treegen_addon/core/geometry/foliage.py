"""Mesh rules beyond the chapter: how fronds are turned, sized and multiplied into leaf
cards, and the trunk's base flare. ``mesh.py`` (the chapter's skin) calls these; at the defaults
(grown orientation, one card, no flare) they give back the chapter's frames unchanged.

The exact rules are stated in docs/algorithm.md, "Beyond the chapter". Trigonometry runs in
``math`` on a few scalars; the arrays only see multiplications and additions, so the mesh is
bit-identical on every numpy build.
"""

from __future__ import annotations

import math

import numpy as np

from ..model import Nodes
from ..params import TreeGrowthProperties

FLARE_HEIGHT = 1.0   # metres of trunk over which the base flare fades out


def card_frames(nodes: Nodes, uids: np.ndarray, p: TreeGrowthProperties) -> list[tuple]:
    """Per leaf card, the (right, ortho, axis) arrays (n, 3) of the fronds ``uids``: card 0
    points as leaf_orientation says; cards 1.. are card 0 tilted by leaf_fan toward
    directions spaced evenly around its axis (radial: spread evenly around the vertical)."""
    if p.leaf_orientation == "radial":
        return _radial_frames(nodes, uids, p)
    right, ortho, axis = _oriented(nodes, uids, p.leaf_orientation)
    frames = [(right, ortho, axis)]
    extra = p.leaf_cards - 1
    for j in range(extra):
        turn = 2.0 * math.pi * j / extra
        # Tilt about k, perpendicular to the axis and to the tilt direction.
        k = -math.sin(turn) * right + math.cos(turn) * ortho
        frames.append(tuple(_rotate(v, k, math.radians(p.leaf_fan))
                            for v in (right, ortho, axis)))
    return frames


def _radial_frames(nodes: Nodes, uids: np.ndarray, p: TreeGrowthProperties) -> list[tuple]:
    """Radial fronds (a palm's crown): card j points at the frond's own heading (its
    direction made level) turned 360 j / leaf_cards degrees about the vertical, tipped
    leaf_fan below level; it lies as flat as that allows (its right is level)."""
    heading = _level(nodes.direction[uids], fallback=_level(nodes.right[uids], None))
    across = np.cross(np.array([0.0, 0.0, 1.0]), heading)
    c, s = math.cos(math.radians(p.leaf_fan)), math.sin(math.radians(p.leaf_fan))
    frames = []
    for j in range(p.leaf_cards):
        turn = 2.0 * math.pi * j / p.leaf_cards
        level = math.cos(turn) * heading + math.sin(turn) * across
        right = math.cos(turn) * across - math.sin(turn) * heading
        axis = level * c + np.array([0.0, 0.0, -s])
        frames.append((right, np.cross(axis, right), axis))
    return frames


def _oriented(nodes: Nodes, uids: np.ndarray, orientation: str) -> tuple:
    """Card 0's frame: grown (the node's own, the chapter), hanging (axis straight down),
    upward (axis level, the quad along right lying flat) or along (the twig's frame)."""
    direction = nodes.direction[uids]
    right = nodes.right[uids]
    if orientation == "along":
        parent = nodes.parent[uids]
        axis, right = nodes.direction[parent], nodes.right[parent]
    elif orientation == "hanging":
        axis = np.broadcast_to(np.array([0.0, 0.0, -1.0]), direction.shape)
        right = _level(right, fallback=_level(np.cross(direction, right), None))
    elif orientation == "upward":
        axis = _level(direction, fallback=_level(right, None))
        right = np.cross(np.array([0.0, 0.0, 1.0]), axis)
    else:
        axis = direction
    return right, np.cross(axis, right), axis


def card_sizes(nodes: Nodes, uids: np.ndarray, p: TreeGrowthProperties,
               size: np.ndarray) -> np.ndarray:
    """The chapter's frond sizes (n, 3) scaled by leaf_scale; a hanging card is at most as
    tall as its frond is high above the ground (z = 0, where the trunk stands)."""
    if p.leaf_scale != 1.0:
        size = size * p.leaf_scale
    if p.leaf_orientation == "hanging":
        size = size.copy()
        size[:, 2] = np.minimum(size[:, 2], np.maximum(nodes.position[uids, 2], 0.0))
    return size


def rest_on_ground(verts: np.ndarray, p: TreeGrowthProperties) -> None:
    """Hanging cards' corners (n, vertices per card, 3), in place: none below the ground (a
    card tilted by the fan can still reach under it at full height)."""
    if p.leaf_orientation == "hanging":
        np.maximum(verts[..., 2], 0.0, out=verts[..., 2])


def _level(v: np.ndarray, fallback) -> np.ndarray:
    """v with its vertical part removed, normalised; where v is (nearly) vertical, the
    fallback's row (or world X when there is none)."""
    flat = v * np.array([1.0, 1.0, 0.0])
    n = np.sqrt((flat * flat).sum(axis=1))
    ok = n > 1e-6
    if fallback is None:
        fallback = np.broadcast_to(np.array([1.0, 0.0, 0.0]), v.shape)
    return np.where(ok[:, None], flat / np.where(ok, n, 1.0)[:, None], fallback)


def _rotate(v: np.ndarray, k: np.ndarray, angle: float) -> np.ndarray:
    """Rows of v rotated about the unit rows of k by angle (radians, Rodrigues)."""
    c, s = math.cos(angle), math.sin(angle)
    kv = (k * v).sum(axis=1, keepdims=True)
    return v * c + np.cross(k, v) * s + k * kv * (1.0 - c)


def flare_factor(nodes: Nodes, uids: np.ndarray, p: TreeGrowthProperties) -> np.ndarray:
    """Ring radius factor per node: 1 + base_flare x (1 - h / 1 m)^2 on trunk nodes less
    than a metre up the trunk (h along the initial direction), 1 elsewhere."""
    d = np.array(p.initial_direction, dtype=np.float64)
    d /= math.sqrt(float(d @ d))
    h = nodes.position[uids] @ d
    near = (nodes.order[uids] == 0) & (h < FLARE_HEIGHT)
    fade = np.clip(1.0 - h / FLARE_HEIGHT, 0.0, 1.0)
    return np.where(near, 1.0 + p.base_flare * fade * fade, 1.0)
