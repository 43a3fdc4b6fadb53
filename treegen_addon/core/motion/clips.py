"""The animation clips of a tree, in ``animation_clips`` order: the wind clips
(core/motion/wind.py: Calm, Breeze, Storm) and the Grow clip (core/motion/grow_clip.py)."""

from __future__ import annotations

from ..clip_list import WIND_CLIPS, parse_clip_list
from ..model import Nodes, Skeleton
from ..params import TreeGrowthProperties
from .grow_clip import build_grow
from .wind import build_wind, sway_of


def build_clips(bones: Skeleton, nodes: Nodes, p: TreeGrowthProperties,
                place=(0.0, 0.0, 0.0)) -> list:
    """One WindKeys or GrowKeys per clip named; wind clips only when wind_enabled. ``place``:
    where the tree stands in the world (its grove place), which the layered wind's
    travelling gusts and phases read."""
    clips = []
    for name in parse_clip_list(p.animation_clips):
        if name in WIND_CLIPS:
            if p.wind_enabled:
                clips.append(build_wind(bones, p, sway_of(p, name), nodes, place))
        else:
            clips.append(build_grow(bones, nodes, p.grow_duration, p.grow_keys))
    return clips
