"""Wind sway keys (seed GenerateAnimation / BuildNodeAnimation).

Per bone, keys evenly over one loop. A bone deeper in the tree lags (delay) and swings
further (movement); the cosine cycle is lifted by -0.25 so a branch overshoots its rest pose
on the way back. The rotation axis, up x wind, is expressed in each bone's rest space, as
Blender's pose-bone quaternions are.
"""

from __future__ import annotations

import math

import numpy as np

from .model import Skeleton, WindKeys
from .params import UP, TreeGrowthProperties

OVERSHOOT = 0.25


def sway_axis(wind_direction) -> np.ndarray:
    """Unit up x wind: rotating about it by a positive angle tips the up axis downwind."""
    axis = np.cross(np.array(UP), np.asarray(wind_direction, dtype=np.float64))
    return axis / math.sqrt(float(axis @ axis))


def sway_half_angle_cos_sin(iteration: np.ndarray, p: TreeGrowthProperties):
    """(B, K) cos and sin of half the sway angle, per bone and key.

    The angle depends only on the bone's iteration, so it is computed once per distinct
    iteration, with libm (numpy's trigonometry differs between numpy builds)."""
    keys = p.wind_keys
    t = [k / (keys - 1) for k in range(keys)]
    levels, inverse = np.unique(iteration, return_inverse=True)
    table = np.empty((2, len(levels), keys))
    for row, level in enumerate(levels.tolist()):
        movement = level / p.max_iteration_count   # and the delay is -movement
        for k, tk in enumerate(t):
            cycle = (math.cos((tk - movement) * 2.0 * math.pi) + 1.0) / 2.0
            half = math.radians((cycle - OVERSHOOT) * movement * p.wind_strength) / 2.0
            table[0, row, k], table[1, row, k] = math.cos(half), math.sin(half)
    table[:, :, -1] = table[:, :, 0]  # the loop closes exactly, not to a rounding error
    return table[0][inverse.reshape(-1)], table[1][inverse.reshape(-1)]


def rest_space_axes(bones: Skeleton, axis) -> np.ndarray:
    """(B, 3) the tree-space ``axis`` in each bone's rest space (unit vectors): the axis
    every key of a bone turns about."""
    # The bone's rest rotation maps bone space to tree space; its transpose maps back.
    local_axis = np.einsum("bji,j->bi", bones.matrix[:, :3, :3], np.asarray(axis, np.float64))
    local_axis /= np.linalg.norm(local_axis, axis=1, keepdims=True)
    return local_axis


def build_wind(bones: Skeleton, p: TreeGrowthProperties) -> WindKeys:
    axis = sway_axis(p.wind_direction)
    local_axis = rest_space_axes(bones, axis)
    cos, sin = sway_half_angle_cos_sin(bones.iteration, p)
    quats = np.empty(cos.shape + (4,))
    quats[..., 0] = cos
    quats[..., 1:] = local_axis[:, None, :] * sin[..., None]
    times = np.arange(p.wind_keys) / (p.wind_keys - 1) * p.wind_period
    return WindKeys(times=times, quaternions=quats, period=p.wind_period, axis=axis)
