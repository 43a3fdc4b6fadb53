"""Cut-out leaf cards: the small convex polygon around the opaque pixels of a leaf texture,
as game foliage artists cut their cards so an engine does not shade (and Cycles does not
bounce through) the card's empty corners.

``outline_from_alpha(alpha)`` computes it: the convex hull of the pixels the leaf material
keeps (alpha >= 160/255, whole pixel squares), every hull edge pushed out by ``MARGIN_PX``
pixels (so texture filtering never meets a cut: nothing opaque is lost), clipped to the unit
square, then reduced to at most ``MAX_VERTICES`` corners by removing, again and again, the
edge whose removal - extending its two neighbours until they meet - adds the least area.
Each step only ever grows the polygon, so it keeps enclosing the hull and stays convex.
Fewer corners are kept when they cost little: the smallest count whose area is within
``SLACK`` of the ``MAX_VERTICES`` polygon's.

``LEAF_OUTLINES`` holds the result for every generated leaf kind (the material's 512 px
texture, seed 0), counter-clockwise in UV space (U right, V up, 0..1). It is a table
rather than computed when a tree is built for two reasons: the textures use transcendental
functions that may differ by an ulp between numpy builds (one pixel could flip and move a
corner, and the mesh must be bit-identical on every Blender line), and generating the
textures costs 0.1-0.3 s a kind. ``python tools/gen_leaf_outlines.py`` rewrites the table;
tests/core/test_leaf_outline.py checks it against the textures.
"""

from __future__ import annotations

import math

import numpy as np

from ..textures import ALPHA_CUTOFF

TEXTURE_SIZE = 512             # the material's generated texture (materials.GENERATED_SIZE)
MARGIN_PX = 2.0
MAX_VERTICES = 8
SLACK = 0.08
DECIMALS = 5                   # the table's rounding: far below the margin (2 / 512 = 0.0039)

QUAD = ((0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0))

# Written by tools/gen_leaf_outlines.py from textures.leaf_texture(kind, 512, 0).
LEAF_OUTLINES = {
    'broad': (
        (0.03397, 0.10503), (0.47343, 0.0), (0.9745, 0.0), (0.96566, 0.64524),
        (0.51352, 0.8089), (0.02882, 0.73821),
    ),
    'oval': (
        (0.49144, 0.0), (0.51209, 0.0), (0.94332, 0.34718), (0.7486, 0.83135),
        (0.45189, 0.97264), (0.04034, 0.69716),
    ),
    'needles': (
        (0.49154, 0.0), (0.50877, 0.0), (0.79229, 0.3832), (0.73355, 0.80743),
        (0.52984, 0.94239), (0.13234, 0.59971),
    ),
    'pine': (
        (0.24728, 0.32405), (0.48927, 0.0), (0.67668, 0.0), (0.86217, 0.58297),
        (0.52543, 0.91054), (0.19518, 0.8555),
    ),
    'strap': (
        (0.48142, 0.0), (0.50907, 0.0), (0.88641, 0.43569), (0.96909, 0.81016),
        (0.73346, 0.97026), (0.3123, 0.96449),
    ),
    'palm': (
        (0.26412, 0.27387), (0.48909, 0.0), (0.51343, 0.0), (0.78397, 0.26202),
        (0.86099, 0.65262), (0.68238, 0.97289), (0.23642, 0.96643),
    ),
    'blossom': (
        (0.48808, 0.0), (0.51443, 0.0), (0.88559, 0.57045), (0.52056, 0.92832),
        (0.24405, 0.74686),
    ),
    'tufts': (
        (0.0981, 0.31026), (0.48593, 0.0), (0.51394, 0.0), (0.94121, 0.3536),
        (0.9444, 0.47813), (0.52097, 0.9085), (0.05153, 0.49166),
    ),
    'spruce': (
        (0.49308, 0.0), (0.50901, 0.0), (0.87252, 0.43246), (0.77597, 0.78072),
        (0.5157, 0.93874), (0.07166, 0.53548),
    ),
    'douglas': (
        (0.49348, 0.0), (0.50832, 0.0), (0.80538, 0.56354), (0.72097, 0.90843),
        (0.27477, 0.89741), (0.26557, 0.37595),
    ),
    'fir': (
        (0.49172, 0.0), (0.50975, 0.0), (0.89308, 0.34477), (0.80755, 0.65951),
        (0.51811, 0.93436), (0.20558, 0.70085), (0.16412, 0.25723),
    ),
}


def card_outline(leaf_kind: str, cutout: bool, leaf_image: str = "") -> tuple:
    """The UV polygon (counter-clockwise) a leaf card of this kind is cut to: the full quad
    unless ``cutout`` is on and the leaves are generated (a user's leaf_image is not read,
    so its cards keep the whole quad)."""
    if not cutout or leaf_image:
        return QUAD
    return LEAF_OUTLINES[leaf_kind]


def polygon_area(poly) -> float:
    """Area of a simple polygon (shoelace), positive when counter-clockwise."""
    p = np.asarray(poly, np.float64)
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def outline_from_alpha(alpha: np.ndarray, cutoff: float = ALPHA_CUTOFF,
                       margin_px: float = MARGIN_PX, max_vertices: int = MAX_VERTICES,
                       slack: float = SLACK) -> tuple:
    """The cut-out polygon of a leaf texture's alpha (rows bottom first, as Blender's
    pixels): ((u, v), ...) counter-clockwise, 3..max_vertices corners, rounded to ``DECIMALS``. The full quad when no pixel is kept."""
    alpha = np.asarray(alpha)
    if alpha.ndim != 2:
        raise ValueError(f"alpha must be a 2-D array, got shape {alpha.shape}")
    if max_vertices < 4:
        raise ValueError(f"max_vertices must be at least 4, got {max_vertices}")
    height, width = alpha.shape
    kept = alpha >= cutoff
    if not kept.any():
        return QUAD
    hull = _hull(_pixel_corners(kept))
    margin = margin_px / max(width, height)
    poly = _clip_to_unit_square(_offset(hull, margin))
    sizes = _reductions(poly, max_vertices)
    best = sizes[max_vertices] if max_vertices in sizes else min(sizes.values(),
                                                                  key=polygon_area)
    limit = polygon_area(best) * (1.0 + slack)
    count = min(k for k, p in sizes.items() if polygon_area(p) <= limit)
    return _rounded(sizes[count])


# --- steps --------------------------------------------------------------------------------

def _pixel_corners(kept: np.ndarray) -> np.ndarray:
    """The UV corners of the leftmost and rightmost kept pixel square of every row: all the
    hull needs of the kept pixels."""
    height, width = kept.shape
    rows = np.flatnonzero(kept.any(axis=1))
    first = kept[rows].argmax(axis=1)
    last = width - 1 - kept[rows, ::-1].argmax(axis=1)
    pts = []
    for col, dc in ((first, 0), (last + 1, 0)):
        for dr in (0, 1):
            pts.append(np.stack([(col + dc) / width, (rows + dr) / height], axis=1))
    return np.concatenate(pts)


def _cross(o, a, b) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def _hull(points: np.ndarray) -> list:
    """Convex hull, counter-clockwise, no collinear corners (Andrew's monotone chain)."""
    pts = sorted(set(map(tuple, points.tolist())))
    if len(pts) < 3:
        return pts
    lower, upper = [], []
    for p in pts:
        while len(lower) >= 2 and _cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and _cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return lower[:-1] + upper[:-1]


def _intersect(a0, a1, b0, b1):
    """The point where line a0-a1 meets line b0-b1, with the parameters along each
    (t from a1 onwards in a1 - a0's direction, s backwards from b0 against b1 - b0's);
    None when parallel."""
    dx, dy = a1[0] - a0[0], a1[1] - a0[1]
    ex, ey = b1[0] - b0[0], b1[1] - b0[1]
    den = dx * ey - dy * ex
    if abs(den) < 1e-15:
        return None
    # a1 + t (a1 - a0) = b0 - s (b1 - b0)
    rx, ry = b0[0] - a1[0], b0[1] - a1[1]
    t = (rx * ey - ry * ex) / den
    s = (dx * ry - dy * rx) / den
    return (a1[0] + t * dx, a1[1] + t * dy), t, s


def _offset(poly: list, margin: float) -> list:
    """Every edge of a counter-clockwise convex polygon moved out by ``margin``; the new
    corners are where neighbouring moved edges meet."""
    n = len(poly)
    moved = []
    for i in range(n):
        a, b = poly[i], poly[(i + 1) % n]
        dx, dy = b[0] - a[0], b[1] - a[1]
        length = math.hypot(dx, dy)
        nx, ny = dy / length * margin, -dx / length * margin   # outward for CCW
        moved.append(((a[0] + nx, a[1] + ny), (b[0] + nx, b[1] + ny)))
    out = []
    for i in range(n):
        (a0, a1), (b0, b1) = moved[i - 1], moved[i]
        hit = _intersect(a0, a1, b0, b1)
        out.append(a1 if hit is None else hit[0])
    return out


def _clip_to_unit_square(poly: list) -> list:
    """Sutherland-Hodgman against 0 <= u, v <= 1 (a UV outside would repeat the texture)."""
    for axis, bound, keep_below in ((0, 0.0, False), (0, 1.0, True), (1, 0.0, False),
                                    (1, 1.0, True)):
        def inside(p):
            return p[axis] <= bound if keep_below else p[axis] >= bound
        out = []
        for i in range(len(poly)):
            cur, nxt = poly[i], poly[(i + 1) % len(poly)]
            if inside(cur):
                out.append(cur)
            if inside(cur) != inside(nxt):
                f = (bound - cur[axis]) / (nxt[axis] - cur[axis])
                p = [cur[0] + f * (nxt[0] - cur[0]), cur[1] + f * (nxt[1] - cur[1])]
                p[axis] = bound
                out.append(tuple(p))
        poly = out
    return _without_collinear(poly)


def _without_collinear(poly: list, eps: float = 1e-12) -> list:
    changed = True
    while changed and len(poly) > 3:
        changed = False
        for i in range(len(poly)):
            a, b, c = poly[i - 1], poly[i], poly[(i + 1) % len(poly)]
            if abs(_cross(a, b, c)) <= eps:
                del poly[i]
                changed = True
                break
    return poly


def _on_square_side(a, b, eps: float = 1e-12) -> bool:
    return any(abs(a[k] - v) <= eps and abs(b[k] - v) <= eps for k in (0, 1) for v in (0.0, 1.0))


def _removal(poly: list, i: int):
    """(added area, new corner) for removing edge i (poly[i] -> poly[i+1]) by extending
    its neighbours until they meet; None when they do not meet beyond it inside the unit
    square, or when the edge lies on the square's border (the card ends there)."""
    n = len(poly)
    p_prev, a, b, p_next = poly[i - 1], poly[i], poly[(i + 1) % n], poly[(i + 2) % n]
    if _on_square_side(a, b):
        return None
    hit = _intersect(p_prev, a, b, p_next)
    if hit is None:
        return None
    x, t, s = hit
    if t < 0.0 or s < 0.0 or not (-1e-12 <= x[0] <= 1 + 1e-12 and -1e-12 <= x[1] <= 1 + 1e-12):
        return None
    x = (min(max(x[0], 0.0), 1.0), min(max(x[1], 0.0), 1.0))
    return abs(_cross(a, x, b)) / 2.0, x


def _reductions(poly: list, max_vertices: int) -> dict:
    """{corner count: polygon} for every count from max_vertices down to where no edge can
    go any more (or 4), by least-area edge removal."""
    poly = list(poly)
    out = {}
    while True:
        if len(poly) <= max_vertices:
            out[len(poly)] = list(poly)
        if len(poly) <= 4:
            break
        best = None
        for i in range(len(poly)):
            r = _removal(poly, i)
            if r is not None and (best is None or r[0] < best[0]):
                best = (r[0], i, r[1])
        if best is None:
            break
        _, i, x = best
        j = (i + 1) % len(poly)
        poly[i] = x
        del poly[j]
        poly = _without_collinear(poly)
    if not out:
        raise ValueError(f"the outline cannot be reduced to {max_vertices} corners")
    return out


def _rounded(poly: list) -> tuple:
    """Corners rounded to DECIMALS (moving a corner by at most 5e-6, a thousandth of the
    margin) and clamped to the unit square."""
    return tuple((round(min(max(x, 0.0), 1.0), DECIMALS), round(min(max(y, 0.0), 1.0), DECIMALS))
                 for x, y in poly)
