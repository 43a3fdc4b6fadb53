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
    x, y, z = a   # unpacked once: six subscripts cost a third of the call (growth's hot path)
    n = math.sqrt(x * x + y * y + z * z)
    if n == 0.0:
        return a
    return (x / n, y / n, z / n)


def rotate(v, axis, angle_deg):
    """Rotate v about the unit axis by angle (right-handed, Rodrigues)."""
    t = math.radians(angle_deg)
    return rotate_cs(v, axis, math.cos(t), math.sin(t))


def rotate_cs(v, axis, c, s):
    """``rotate`` by the angle whose cosine and sine are ``c`` and ``s`` (two rotations by
    one angle share them). Spelt out in locals - growth's hottest line, 26,000 calls a
    willow - with the products and sums of the textbook form in its order, so the same bits:
    v c + (k x v) s + k (k . v)(1 - c)."""
    k0, k1, k2 = axis
    v0, v1, v2 = v
    f = (k0 * v0 + k1 * v1 + k2 * v2) * (1.0 - c)
    return (v0 * c + (k1 * v2 - k2 * v1) * s + k0 * f,
            v1 * c + (k2 * v0 - k0 * v2) * s + k1 * f,
            v2 * c + (k0 * v1 - k1 * v0) * s + k2 * f)
