"""Shader-wind vertex data: per-vertex channels that game foliage shaders read to sway a tree
without its skeleton (GPU Gems 3, ch. 16, "Vegetation Procedural Animation and Shading in
Crysis"; Unity's tree shaders use the same ideas).

The layout is defined once, here (``COLOR_CHANNELS``, ``UV_CHANNELS``, ``UV_MAPS``), and
described in docs/export.md, which a test keeps in step with this table. Every value is
computed from the node arrays the bones are grown from, so the shader wind and the baked
skeletal sway agree on which parts move and how much.

Six channels, all in [0, 1], travel as three extra UV maps after the bark's: UV maps are
read as data by every engine we document (three.js ``uv1``..``uv3``, Godot 4 ``UV2`` and
``CUSTOM0`` from TEXCOORD_2/3, Unity ``UV1``..``UV3``, Unreal ``TexCoord[1..3]``) and
tinted by none, where a colour attribute (glTF ``COLOR_0``) is multiplied into the base
colour by glTF viewers. The four "colour" channels (R edge flutter, G branch phase, B branch
bend, A ambient occlusion; ``mesh.wind_color``) and the two "UV" channels (U main bend, V
movement; ``mesh.wind_uv``) keep the Crysis names. Nothing here changes the mesh itself.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry.skeleton import node_arc
from ..model import BEGIN, FROND, MeshArrays, Nodes

# (channel, name, meaning) - the order is the order of the components.
COLOR_CHANNELS = (
    ("R", "edge flutter", "0 on bark and at a leaf card's stalk, rising to 1 at the card's "
     "far corners: the card vertex's distance from its stalk over the largest on the card"),
    ("G", "branch phase", "a stable random value per branch (a hash of the branch index), "
     "the same on its bark and its leaves, so neighbouring branches move out of step"),
    ("B", "branch bend", "0 at a branch's base to 1 at its tip: t ** s, t the distance "
     "along the branch over its length, s the branch's base radius over the trunk's, so "
     "thin high-order branches bend along more of their length; 0 on the trunk (the main "
     "bend moves it); a leaf takes the value of the branch point it grows from"),
    ("A", "ambient occlusion", "1 outside the crown, darker toward its centre (0.35 there): "
     "0.35 + 0.65 x the vertex's distance from the centre of the leaves' bounding box, in "
     "units of its half extents, capped at 1"),
)
UV_CHANNELS = (
    ("U", "main bend", "0 at the ground, growing with height: the vertex's height over the "
     "tree's height (clamped to [0, 1]); a shader bends the whole tree by this, squared"),
    ("V", "movement", "the seed's movement factor of the vertex's node, iteration / "
     "max_iteration_count: the skeletal sway's amplitude and lag (delay = -movement x "
     "period) at that point, so a shader can follow the baked Wind clip's phase"),
)

# The UV maps that carry the channels: (Blender UV map, glTF attribute, (u, v) channels).
# They follow the bark's UVMap (TEXCOORD_0), which stays the active map.
UV_MAPS = (
    ("WindUV", "TEXCOORD_1", ("U", "V")),
    ("WindUV2", "TEXCOORD_2", ("R", "G")),
    ("WindUV3", "TEXCOORD_3", ("B", "A")),
)

def uv_map_arrays(wind_color: np.ndarray, wind_uv: np.ndarray) -> list:
    """Per UV_MAPS entry, its (V, 2) float32 array from the mesh's channels."""
    return [np.ascontiguousarray(a, np.float32)
            for a in (wind_uv, wind_color[:, 0:2], wind_color[:, 2:4])]


AO_MIN = 0.35
# Knuth's multiplicative hash constant: consecutive branch indices land far apart in [0, 1).
_HASH = np.uint64(2654435761)


@dataclass(frozen=True)
class Frame:
    """What the channels are measured against, fixed by the full-detail mesh so every level
    of detail carries the same values: tree height and the crown's box."""

    height: float
    crown_centre: np.ndarray     # (3,)
    crown_half: np.ndarray       # (3,) half extents, > 0


def frame_of(mesh: MeshArrays, nodes: Nodes) -> Frame:
    pos = mesh.positions.astype(np.float64)
    height = float(max(pos[:, 2].max(), 1e-6)) if len(pos) else 1.0
    leaf = nodes.type[mesh.vertex_node] == FROND
    # A column at a time: min(axis=0) of (N, 3) rows costs 20x as much for the same values.
    crown = [np.compress(leaf, c) for c in pos.T] if leaf.any() else list(pos.T)
    if len(crown[0]) == 0:
        crown = [np.zeros(1)] * 3
    lo = np.array([c.min() for c in crown])
    hi = np.array([c.max() for c in crown])
    half = np.maximum((hi - lo) / 2.0, 1e-3 * max(height, 1e-3))
    return Frame(height=height, crown_centre=(lo + hi) / 2.0, crown_half=half)


def _row_lengths(x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
    """sqrt(x^2 + y^2 + z^2) per row, from the three components: the same sums in the
    same order as np.linalg.norm(..., axis=1) on (N, 3) rows, at a fifth of its cost."""
    return np.sqrt(x * x + y * y + z * z)


def branch_phase(branch: np.ndarray) -> np.ndarray:
    """[0, 1) per branch index: the top 24 bits of a 32-bit multiplicative hash."""
    h = ((branch.astype(np.uint64) + np.uint64(1)) * _HASH) & np.uint64(0xFFFFFFFF)
    return (h >> np.uint64(8)).astype(np.float64) / float(1 << 24)


def node_branch_bend(nodes: Nodes) -> np.ndarray:
    """The B channel per node (see COLOR_CHANNELS)."""
    arc, length = node_arc(nodes)
    t = np.clip(np.where(length > 0, arc / np.where(length > 0, length, 1.0), 0.0), 0.0, 1.0)
    begin = np.flatnonzero(nodes.type == BEGIN)
    base_radius = np.zeros(int(nodes.branch.max()) + 1)
    base_radius[nodes.branch[begin]] = nodes.dimensions[begin, :2].mean(axis=1)
    root_radius = max(float(nodes.dimensions[0, :2].mean()), 1e-9)
    stiffness = np.clip(base_radius[nodes.branch] / root_radius, 1e-3, 1.0)
    bend = t ** stiffness
    return np.where(nodes.order > 0, bend, 0.0)


def edge_flutter(mesh: MeshArrays, nodes: Nodes) -> np.ndarray:
    """The R channel: per leaf vertex its distance from the stalk (the frond node, where
    every card of the frond starts) over the largest on that frond; 0 on bark."""
    node = mesh.vertex_node
    leaf = nodes.type[node] == FROND
    out = np.zeros(mesh.vertex_count)
    if not leaf.any():
        return out
    leaf_vertex = np.flatnonzero(leaf)
    leaf_node = node[leaf_vertex]
    d = _row_lengths(*(np.take(mesh.positions[:, k], leaf_vertex).astype(np.float64)
                       - np.take(nodes.position[:, k], leaf_node) for k in range(3)))
    far = np.zeros(len(nodes))
    np.maximum.at(far, node[leaf], d)
    out[leaf] = np.where(far[node[leaf]] > 0, d / np.where(far[node[leaf]] > 0,
                                                            far[node[leaf]], 1.0), 0.0)
    return out


def ambient_occlusion(positions: np.ndarray, frame: Frame) -> np.ndarray:
    d = _row_lengths(*((positions[:, k] - frame.crown_centre[k]) / frame.crown_half[k]
                       for k in range(3)))
    return AO_MIN + (1.0 - AO_MIN) * np.clip(d, 0.0, 1.0)


def vertex_wind(mesh: MeshArrays, nodes: Nodes, max_iteration_count: int,
                frame: Frame | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(V, 4) float32 colours (R flutter, G phase, B branch bend, A occlusion) and (V, 2)
    float32 second UVs (U main bend, V movement) for ``mesh``."""
    frame = frame or frame_of(mesh, nodes)
    node = mesh.vertex_node
    pos = mesh.positions.astype(np.float64)
    color = np.empty((mesh.vertex_count, 4), np.float32)
    color[:, 0] = edge_flutter(mesh, nodes)
    color[:, 1] = branch_phase(nodes.branch[node])
    color[:, 2] = node_branch_bend(nodes)[node]
    color[:, 3] = ambient_occlusion(pos, frame)
    uv = np.empty((mesh.vertex_count, 2), np.float32)
    uv[:, 0] = np.clip(pos[:, 2] / frame.height, 0.0, 1.0)
    uv[:, 1] = np.clip(nodes.iteration[node] / max_iteration_count, 0.0, 1.0)
    return color, uv


def with_vertex_wind(meshes: list, nodes: Nodes, max_iteration_count: int) -> None:
    """Fill ``wind_color`` and ``wind_uv`` of each mesh (levels of detail measured against
    the first, the full-detail mesh)."""
    if not meshes:
        return
    frame = frame_of(meshes[0], nodes)
    for mesh in meshes:
        mesh.wind_color, mesh.wind_uv = vertex_wind(mesh, nodes, max_iteration_count, frame)
