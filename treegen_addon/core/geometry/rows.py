"""Row-wise vector arithmetic on (..., 3) float arrays, spelt out per component.

Why: numpy reduces a short last axis slowly - ``(a * b).sum(axis=-1)``,
``np.linalg.norm(v, axis=-1)`` and ``np.cross(a, b)`` on (N, 3) rows cost 5-20x the same
arithmetic written component by component (20,000 twig leaves: 1.4 ms against 0.1 per
call). The results are the same bits: a sum over three components is added left to right
either way ((x + y) + z), and np.cross computes exactly these products and differences.
"""

from __future__ import annotations

import numpy as np


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(...,) the rows' dot products, as ``(a * b).sum(axis=-1)``."""
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(..., 3) the rows' cross products, as ``np.cross(a, b)``."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def length(v: np.ndarray) -> np.ndarray:
    """(...,) the rows' lengths, as ``np.sqrt((v * v).sum(axis=-1))``."""
    return np.sqrt(dot(v, v))
