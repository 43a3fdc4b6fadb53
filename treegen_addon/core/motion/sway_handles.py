"""The angle handles that make one axis-angle curve per bone play the rotation that four
quaternion curves played (numpy; the quaternion curves' own handles come from Blender, see
``blender/animation.py``'s ``looping_curve_handles``).

Why: the wind used to be four curves per bone keying the quaternion (w, x, y, z); between
keys Blender interpolates each component and normalises the result. One curve keying the
angle, with Blender's automatic handles, turns the bone at a slightly different rate between
keys - an interpolated angle is not a normalised interpolated chord (measured on W-large seed
1: pose matrices up to 1.0e-5 apart, 7e-6 in the rotation part). So the angle curve gets
FREE handles, a third of the way to the neighbouring keys as Blender's own, at heights that
make each segment pass through the quaternion curves' angle at one and two thirds of the
segment: two conditions, two handle heights per segment.

Blender facts used (measured on 4.2 and 5.0): an F-curve's automatic handles reach a third
of the way to the neighbouring key along the frame axis, so a segment's frame is linear in
the Bezier parameter and a third of the way in frames is u = 1/3; their heights come from
Blender's smoothing (``auto_smoothing``, Continuous Acceleration by default), which couples
all keys of a curve and wraps around a cyclic one, so the quaternion curves' handles are
computed by Blender itself, on a scratch curve.
"""

from __future__ import annotations

import numpy as np

FRACTIONS = (1.0 / 3.0, 2.0 / 3.0)


def _stored(values) -> np.ndarray:
    """Values as an F-curve stores them (float32), in float64 for the arithmetic."""
    return np.asarray(values, np.float64).astype(np.float32).astype(np.float64)


def _bernstein(u: float):
    v = 1.0 - u
    return v**3, 3 * u * v * v, 3 * u * u * v, u**3


def angle_handles(frames, angles, w, s, w_handles, s_handles):
    """FREE handles (left, right), each (B, K, 2) frame and value, for angle curves (B, K)
    that play what the quaternion layout played: four curves keyed with w (B, K) and the
    axis times s (B, K), the vector part's length along each bone's constant axis, with
    the handle heights (left, right) Blender gives curves keyed with w and with s."""
    frames, angles = _stored(frames), _stored(angles)
    rows = []
    for u in FRACTIONS:
        b = _bernstein(u)
        w_u, s_u = (b[0] * c[:, :-1] + b[1] * right[:, :-1] + b[2] * left[:, 1:]
                    + b[3] * c[:, 1:]
                    for c, (left, right) in ((_stored(w), w_handles), (_stored(s), s_handles)))
        target = 2.0 * np.arctan2(s_u, w_u)
        rows.append((b[1], b[2], target - b[0] * angles[:, :-1] - b[3] * angles[:, 1:]))
    (a11, a12, r1), (a21, a22, r2) = rows
    det = a11 * a22 - a12 * a21
    right_y = (r1 * a22 - a12 * r2) / det     # right handle of each segment's first key
    left_y = (a11 * r2 - a21 * r1) / det      # left handle of each segment's second key
    # Across the seam the first and the last key are one key.
    left_y = np.concatenate([left_y[:, -1:], left_y], axis=1)
    right_y = np.concatenate([right_y, right_y[:, :1]], axis=1)
    gap = np.diff(frames) / 3.0
    left_x = frames - np.concatenate([gap[-1:], gap])
    right_x = frames + np.concatenate([gap, gap[:1]])
    shape = angles.shape
    return (np.stack([np.broadcast_to(left_x, shape), left_y], axis=-1),
            np.stack([np.broadcast_to(right_x, shape), right_y], axis=-1))
