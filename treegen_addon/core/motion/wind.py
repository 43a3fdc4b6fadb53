"""Wind sway keys (seed GenerateAnimation / BuildNodeAnimation).

Per bone, keys evenly over one loop. A bone deeper in the tree lags (delay) and swings
further (movement); the cosine cycle is lifted by -0.25 so a branch overshoots its rest pose
on the way back. The rotation axis, up x wind, is expressed in each bone's rest space, as
Blender's pose-bone quaternions are.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..model import Nodes, Skeleton, WindKeys
from ..params import UP, TreeGrowthProperties
from . import layered_wind

OVERSHOOT = 0.25
# A gusty loop holds this many sways under one surge of its strength envelope, so the crown
# surges and settles within a loop that still closes exactly.
GUST_SWAYS = 3


@dataclass(frozen=True)
class Sway:
    """One wind clip's settings: ``strength`` (degrees at the deepest iteration), ``period``
    (seconds per sway) and ``gustiness`` (0: even; up to 1: the strength falls to
    1 - gustiness between gusts)."""

    name: str
    strength: float
    period: float
    gustiness: float = 0.0
    speed: float = 0.0          # m/s, read by the layered wind only

    @property
    def sways(self) -> int:
        return GUST_SWAYS if self.gustiness else 1

    def keys(self, keys_per_sway: int) -> int:
        """Keys over one loop: ``keys_per_sway`` per sway, the sways sharing their ends."""
        return (keys_per_sway - 1) * self.sways + 1

    @property
    def loop(self) -> float:
        """Seconds of one loop."""
        return self.period * self.sways


def breeze(p: TreeGrowthProperties) -> Sway:
    """Today's loop: wind_strength, wind_period, wind_gustiness."""
    return Sway("breeze", p.wind_strength, p.wind_period, p.wind_gustiness, p.wind_speed)


def sway_of(p: TreeGrowthProperties, name: str) -> Sway:
    """The settings of wind clip ``name`` (calm, breeze, storm) from the parameters."""
    if name == "breeze":
        return breeze(p)
    return Sway(name, getattr(p, f"{name}_strength"), getattr(p, f"{name}_period"),
                getattr(p, f"{name}_gustiness"), getattr(p, f"{name}_speed"))


def gust_envelope(t: float, gustiness: float) -> float:
    """The strength factor at loop fraction ``t``: 1 - gustiness at the loop's ends, rising
    to 1 at mid-loop and settling again (one raised cosine: it loops smoothly)."""
    surge = (1.0 - math.cos(2.0 * math.pi * t)) / 2.0
    return 1.0 - gustiness * (1.0 - surge)


def sway_axis(wind_direction) -> np.ndarray:
    """Unit up x wind: rotating about it by a positive angle tips the up axis downwind."""
    axis = np.cross(np.array(UP), np.asarray(wind_direction, dtype=np.float64))
    return axis / math.sqrt(float(axis @ axis))


def sway_half_angle_cos_sin(iteration: np.ndarray, p: TreeGrowthProperties,
                            sway: "Sway | None" = None):
    """(B, K) cos and sin of half the sway angle, per bone and key.

    The angle depends only on the bone's iteration, so it is computed once per distinct
    iteration, with libm (numpy's trigonometry differs between numpy builds). ``sway``
    (default: Breeze, the chapter's loop) sets the strength and the gusts; a gusty clip's
    loop holds GUST_SWAYS sways, each keyed as densely as the even loop."""
    sway = sway or breeze(p)
    sways = sway.sways
    keys = sway.keys(p.wind_keys)
    t = [k / (keys - 1) for k in range(keys)]
    levels, inverse = np.unique(iteration, return_inverse=True)
    table = np.empty((2, len(levels), keys))
    for row, level in enumerate(levels.tolist()):
        movement = level / p.max_iteration_count   # and the delay is -movement
        for k, tk in enumerate(t):
            cycle = (math.cos((tk * sways - movement) * 2.0 * math.pi) + 1.0) / 2.0
            angle = (cycle - OVERSHOOT) * movement * sway.strength
            if sway.gustiness:
                angle *= gust_envelope(tk, sway.gustiness)
            half = math.radians(angle) / 2.0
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


def build_wind(bones: Skeleton, p: TreeGrowthProperties, sway: Sway | None = None,
               nodes: Nodes | None = None, place=(0.0, 0.0, 0.0)) -> WindKeys:
    """The keys of one wind clip (default: Breeze, the chapter's loop), by ``wind_model``:
    the chapter's sway here, or the layered wind (core/motion/layered_wind.py, which needs
    the ``nodes`` and the tree's world ``place``). Both turn each bone about up x wind."""
    sway = sway or breeze(p)
    axis = sway_axis(p.wind_direction)
    local_axis = rest_space_axes(bones, axis)
    if p.wind_model == "layered":
        wind = layered_wind.Wind(speed=sway.speed, gustiness=sway.gustiness, loop=sway.loop)
        cross = rest_space_axes(bones, layered_wind.cross_axis(axis))
        return layered_wind.build_layered_wind(bones, nodes, p, sway.name, wind, axis,
                                               local_axis, place, cross)
    cos, sin = sway_half_angle_cos_sin(bones.iteration, p, sway)
    quats = np.empty(cos.shape + (4,))
    quats[..., 0] = cos
    quats[..., 1:] = local_axis[:, None, :] * sin[..., None]
    keys = sway.keys(p.wind_keys)
    times = np.arange(keys) / (keys - 1) * sway.loop
    return WindKeys(times=times, quaternions=quats, period=sway.loop, axis=axis,
                    name=sway.name)
