"""The maths of the wind curves' keys, without Blender: key times to scene frames, the
frame range of one loop, quaternion keys made hemisphere-continuous, the one axis and the
angles of a bone that sways about a fixed axis, and the distinct sways of a rig (bones
that sway alike share their handles). blender/animation.py writes the curves from these."""

from __future__ import annotations

import math

import numpy as np


def key_frames(times_seconds, fps: float, frame_start: float = 1) -> np.ndarray:
    """Key times in seconds -> (fractional) scene frames."""
    return frame_start + np.asarray(times_seconds, dtype=np.float64) * fps


def loop_frame_range(times_seconds, fps: float, frame_start: float = 1) -> tuple[int, int]:
    """(start, end) integer scene frames that play exactly one loop.

    ``end`` is the last frame *before* the loop's closing key: playback wraps from ``end`` to
    ``start``, and the closing key shows the same pose as ``start``, so repeating it would
    stutter. When the period is not a whole number of frames the loop length is rounded."""
    times = np.asarray(times_seconds, dtype=np.float64)
    start = int(math.floor(frame_start + times[0] * fps + 0.5))
    length = max(1, int(round((times[-1] - times[0]) * fps)))
    return start, start + length - 1


def hemisphere_continuous(quats: np.ndarray) -> np.ndarray:
    """Flip signs along each bone's keys so neighbours lie in the same hemisphere.

    q and -q are the same rotation, but F-curves interpolate components one by one, and a
    sign jump between two keys would swing the bone through a full turn in between."""
    dots = np.einsum("bki,bki->bk", quats[:, 1:], quats[:, :-1])
    signs = np.concatenate(
        [np.ones((len(quats), 1)), np.cumprod(np.where(dots < 0.0, -1.0, 1.0), axis=1)],
        axis=1)
    return quats * signs[..., None]


def sway_axes_and_angles(quats: np.ndarray, axes=None, tolerance: float = 1e-6):
    """(B, 3) unit rotation axes and (B, K) angles (radians) of rotations about one fixed axis
    per bone, from (B, K, 4) quaternions (w, x, y, z).

    ``axes`` (B, 3), when given, are the axes (the builder passes up x wind in each bone's
    rest space, so a bone that never moves still has the sway axis); otherwise each bone's
    axis is taken from its largest rotation, and a bone that never moves gets +X. The angle
    is 2 atan2(v . axis, w), unwrapped along the keys so that a sign-flipped key (the same
    rotation) does not swing the bone through a full turn. Raises ValueError when a bone's
    keys do not turn about one axis."""
    w, v = quats[..., 0], quats[..., 1:]
    if axes is None:
        norms = np.linalg.norm(v, axis=-1)                       # (B, K)
        biggest = v[np.arange(len(v)), np.argmax(norms, axis=1)]  # (B, 3)
        size = np.linalg.norm(biggest, axis=-1, keepdims=True)
        axes = np.where(size > 1e-12, biggest / np.where(size > 0, size, 1.0),
                        np.array([1.0, 0.0, 0.0]))
    else:
        axes = np.asarray(axes, dtype=np.float64)
        axes = axes / np.linalg.norm(axes, axis=-1, keepdims=True)
        if axes.shape != (len(quats), 3):
            raise ValueError(f"axes must have shape {(len(quats), 3)}, got {axes.shape}")
    along = np.einsum("bki,bi->bk", v, axes)
    off = v - along[..., None] * axes[:, None, :]
    if quats.size and float(np.abs(off).max()) > tolerance:
        raise ValueError("the keys of a bone do not turn about one fixed axis; "
                         "use rotation='QUATERNION'")
    return axes, np.unwrap(2.0 * np.arctan2(along, w), axis=1)


def distinct_rows(rows: np.ndarray):
    """(first, inverse): the index of each distinct row's first occurrence, in order, and
    per row the position of its distinct row in ``first``; rows compare by their float32
    bytes (as an F-curve stores them). A dict: np.unique(axis=0) sorts, 8x slower here."""
    rows = np.ascontiguousarray(rows, np.float32)
    seen = {}
    owner = np.array([seen.setdefault(row.tobytes(), r) for r, row in enumerate(rows)],
                     dtype=np.int64)
    first = np.array(sorted(seen.values()), dtype=np.int64)
    return first, np.searchsorted(first, owner)
