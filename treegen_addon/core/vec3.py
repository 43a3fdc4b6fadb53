"""Vector helpers on 3-tuples of floats, for growth (core/growth/virtual_tree.py, core/growth/shape.py).

Plain floats and libm: numpy's transcendental functions differ between numpy builds, so
growth keeps to ``math`` to give the same tree on every Blender version (see growth.py).
"""

from __future__ import annotations

import math


def add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def scale(a, s):
    return (a[0] * s, a[1] * s, a[2] * s)


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def normalize(a):
    """a / |a|; the zero vector stays as it is."""
    n = math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
    if n == 0.0:
        return a
    return (a[0] / n, a[1] / n, a[2] / n)


def rotate(v, axis, angle_deg):
    """Rotate v about the unit axis by angle (right-handed, Rodrigues)."""
    t = math.radians(angle_deg)
    c, s = math.cos(t), math.sin(t)
    k = axis
    kv = k[0] * v[0] + k[1] * v[1] + k[2] * v[2]
    kxv = cross(k, v)
    f = kv * (1.0 - c)
    return (v[0] * c + kxv[0] * s + k[0] * f,
            v[1] * c + kxv[1] * s + k[1] * f,
            v[2] * c + kxv[2] * s + k[2] * f)
