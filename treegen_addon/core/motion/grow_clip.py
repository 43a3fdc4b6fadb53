"""The Grow clip: the tree grows from a seedling at its root to its full form, by bone scale.

The growth front reaches iteration i at FRONT_SHARE i / last of the clip (last: the
deepest node's iteration). A bone starts growing when the front reaches its node - the
iteration it was born at - and reaches its full size with everything else at the clip's
end, each bone on
one world-space curve, ``world = ease(u)``, u its share of its own growing time (above
a floor, below). Scale is uniform, so a bone lengthens and thickens together, and its
leaves (skinned to it) scale in with it.

Bone scale is inherited (glTF and Blender's default Full inheritance alike), so a bone's
key is its world target over its parent's: ``local = world / world(parent)``. A child
hangs on its parent's scaled frame, so it stays attached where it was born (no branch
floats free) and its head moves out along the parent as the parent lengthens. The last key
is 1 exactly (every world target is 1), so the clip ends in the rest pose.

Before the front reaches it a bone waits at EPSILON of its parent's size, not 0: a zero
scale has no inverse (the child's local key would divide by it, and a zero-scale joint
breaks engines' skinning). Waiting relative to the parent keeps a waiting bone's key
constant: Blender and glTF interpolate the local keys linearly, and a local key falling
while the parent's rises (a world target held still) would make the product overshoot
between keys - the tree would grow and shrink again. With every local key non-decreasing
(a child's eased curve catches up with its parent's), every bone's world scale only grows,
between keys too. At the first key the whole tree is EPSILON of its size around the root: a
millimetre for a 10 m tree.
"""

from __future__ import annotations

import numpy as np

from ..model import GrowKeys, Nodes, Skeleton

EPSILON = 1e-4
# The growth front reaches the deepest iteration at this share of the clip; every bone then
# goes on growing to the end. With the front taking the whole clip (1.0) each bone would
# start so late that the young tree is a squat cone (uniform scale thickens a bone as it
# lengthens, and the trunk's base would be near full girth under a short top); sharing the
# last 40% among all bones keeps a young tree closer to the grown one's proportions.
FRONT_SHARE = 0.6


def ease(u: np.ndarray) -> np.ndarray:
    """Fast at first, settling at the end (quadratic ease-out); 0 -> 0, 1 -> 1 exactly."""
    return 1.0 - (1.0 - u) ** 2


def world_scales(birth: np.ndarray, parent: np.ndarray, last: float,
                 t: np.ndarray) -> np.ndarray:
    """(B, K) world scale of each bone, born at iteration ``birth`` (B,), under ``parent``
    (B,) (-1 for a root; parents precede their children), at clip fractions ``t`` (K,):
    from the moment the front reaches its birth to the clip's end."""
    start = np.minimum(birth / last, 1.0) * FRONT_SHARE          # clip fraction
    span = np.maximum(1.0 - start, 1e-9)[:, None]
    u = np.clip((t[None, :] - start[:, None]) / span, 0.0, 1.0)
    curve = ease(u)
    world = np.empty_like(curve)
    for b in range(len(birth)):
        floor = EPSILON if parent[b] < 0 else EPSILON * world[parent[b]]
        world[b] = np.maximum(curve[b], floor)
    world[:, t >= 1.0] = 1.0     # the rest pose exactly
    return world


def build_grow(bones: Skeleton, nodes: Nodes, duration: float, keys: int) -> GrowKeys:
    """The Grow clip's keys: ``keys`` evenly over ``duration`` seconds."""
    last = float(max(int(nodes.iteration.max()), 1))
    birth = bones.iteration.astype(np.float64)
    t = np.arange(keys) / (keys - 1)
    world = world_scales(birth, bones.parent, last, t)
    parent_world = np.where(bones.parent[:, None] >= 0, world[bones.parent], 1.0)
    scales = world / parent_world
    times = np.arange(keys) / (keys - 1) * duration
    return GrowKeys(times=times, scales=scales, world=world, duration=float(duration))
