"""The shade grid: Palubicki et al. 2009's shadow propagation over a bounded voxel grid.

Palubicki, Horel, Longay, Runions, Lane, Mech and Prusinkiewicz, "Self-organizing tree
models for image synthesis", ACM SIGGRAPH 2009, section 4.2 ("shadow propagation"): space
is divided into cubic voxels; a bud in voxel (I, J, K) (here K is up) adds

    delta s = a * b ** -q     to every voxel (I +- p, J +- p, K - q),  q = 0..q_max, p <= q

so each bud shades a pyramid of cells below it, weaker with depth. The light exposure of a
bud in a voxel with shadow value s is Q = max(C - s + a, 0): C is full light, and + a takes
out the bud's own share. The bud's optimal growth direction V points to the least shaded
voxel within its perception cone. Here: ``a`` = light_shadow_strength, ``b`` =
light_shadow_falloff, ``q_max`` = light_shadow_depth, the voxel edge = light_cell_size,
C = 1 (exposures are fractions of full light), and the perception cone is
light_perception_angle wide and reaches light_perception_distance. Obstacles are voxelized
into the same grid (``solid``) and shade like buds.

The pyramid takes light from straight above only, so a taller neighbour beside a tree
shades its near side hardly more than its far side. With light as vigour the grid can also
hold the *diffuse sky* (``enable_sky``): every node adds its cover to its cell's ``density``,
and a bud's sky light is the standard overcast sky (CIE: a patch at zenith angle theta is
(1 + 2 cos theta) / 3 as bright as the zenith) seen through it, in SKY_DIRECTIONS (the
zenith and two rings of eight, weighted by the sky's brightness times each band's solid
angle): along each direction the ray's cells are read every cell length out to a reach,
each hides min(opacity x its covers, 1) of what reaches it (an obstacle's cell all of it),
and the direction passes the product of what its cells let through. Products and sums run
in a fixed order, so this too is the same on every numpy build.

The grid covers what can grow (the trees' reach) and never holds more than MAX_CELLS
cells: a finer cell size than that allows is coarsened, and the cell size used is reported.
Only IEEE-exact numpy operations (+ - * / sqrt, comparisons, gathers and np.add.at, which
adds in index order) are used, so the same input gives the same grid on every numpy build.
"""

from __future__ import annotations

import math

import numpy as np

FULL_LIGHT = 1.0            # C: the exposure of a bud no shadow reaches
MAX_CELLS = 4_000_000       # the grid's bound: 32 MB of float64 shade + 4 MB of solid flags
CAST_BATCH = 1_000_000      # shadow increments added per np.add.at call (its index arrays)


def _unit_directions() -> np.ndarray:
    """The 26 directions to a voxel's neighbours, as unit vectors (the candidate growth
    directions V and the deflections around an obstacle), in a fixed order."""
    dirs = [(x, y, z) for z in (1, 0, -1) for y in (-1, 0, 1) for x in (-1, 0, 1)
            if (x, y, z) != (0, 0, 0)]
    d = np.array(dirs, dtype=np.float64)
    return d / np.sqrt(d[:, 0] ** 2 + d[:, 1] ** 2 + d[:, 2] ** 2)[:, None]


NEIGHBOUR_DIRECTIONS = _unit_directions()


def _sky_directions() -> tuple[np.ndarray, np.ndarray]:
    """The diffuse sky's sample directions (unit vectors, up = +Z) and their weights
    (summing to 1): the hemisphere cut into bands 0-30, 30-60 and 60-90 degrees from the
    zenith, one direction for the cap and eight (every 45 degrees, the first toward +X) in
    the middle of each ring. A band's weight is the overcast sky's light from it, the
    integral of (1 + 2 cos theta) sin theta, which is (c1 - c2) + (c1^2 - c2^2) with c the
    cosines of its edges; the bud is taken as a small sphere (no cosine of incidence), as
    a bud senses light from every side. The cap weighs 0.19, each ring 0.43 and 0.38: the
    low sky, which a neighbour hides, carries over a third of the light."""
    dirs, weights = [], []
    for lo, hi, count in ((0.0, 30.0, 1), (30.0, 60.0, 8), (60.0, 90.0, 8)):
        c1, c2 = math.cos(math.radians(lo)), math.cos(math.radians(hi))
        band = (c1 - c2) + (c1 * c1 - c2 * c2)
        theta = 0.0 if count == 1 else math.radians((lo + hi) / 2.0)
        for k in range(count):
            phi = 2.0 * math.pi * k / count
            dirs.append((math.sin(theta) * math.cos(phi), math.sin(theta) * math.sin(phi),
                         math.cos(theta)))
            weights.append(band / count)
    total = 0.0
    for w in weights:
        total += w
    return np.array(dirs, dtype=np.float64), np.array(weights, dtype=np.float64) / total


SKY_DIRECTIONS, SKY_WEIGHTS = _sky_directions()


class ShadeGrid:
    """Shadow values and obstacle flags on a box of cubic cells.

    ``lo`` / ``hi``: the corners (metres, world space) of what must fit; the grid adds
    ``depth`` cells around it for the shadow pyramids and the perception reach."""

    def __init__(self, lo, hi, cell: float, depth: int, strength: float, falloff: float,
                 reach: float = 0.0):
        lo = np.asarray(lo, dtype=np.float64)
        hi = np.asarray(hi, dtype=np.float64)
        self.depth = int(depth)
        self.strength = float(strength)
        self.requested_cell = float(cell)
        self.cell = self._fitting_cell(lo, hi, float(cell), self.depth, reach)
        pad = (self.depth + 1) * self.cell + reach
        self.origin = lo - pad
        self.shape = tuple(int(math.ceil(float(e))) for e in (hi - lo + 2 * pad) / self.cell)
        nx, ny, nz = self.shape
        self.strides = np.array([1, nx, nx * ny], dtype=np.int64)
        self.shade = np.zeros(nx * ny * nz, dtype=np.float64)
        self.solid = np.zeros(nx * ny * nz, dtype=bool)
        self.density = None          # the covers per cell, for the diffuse sky (enable_sky)
        self._stamp = self._pyramid(self.depth, self.strength, float(falloff))

    @staticmethod
    def _fitting_cell(lo, hi, cell, depth, reach) -> float:
        """The requested cell size, or the smallest larger one whose grid fits MAX_CELLS."""
        extent = hi - lo
        while True:
            pad = (depth + 1) * cell + reach
            cells = 1
            for e in extent + 2 * pad:
                cells *= int(math.ceil(float(e) / cell))
            if cells <= MAX_CELLS:
                return cell
            cell *= 1.25

    def _pyramid(self, depth, a, b):
        """The shadow stamp: flat offsets of the cells (I +- p, J +- p, K - q), p <= q, and
        their increments a * b ** -q. The grid's padding keeps every offset inside it."""
        offsets, weights = [], []
        sx, sy, sz = (int(s) for s in self.strides)
        for q in range(depth + 1):
            w = a * b ** -q
            for j in range(-q, q + 1):
                for i in range(-q, q + 1):
                    offsets.append(i * sx + j * sy - q * sz)
                    weights.append(w)
        return np.array(offsets, dtype=np.int64), np.array(weights, dtype=np.float64)

    @property
    def nbytes(self) -> int:
        extra = 0 if self.density is None else self.density.nbytes
        return int(self.shade.nbytes + self.solid.nbytes + extra)

    def enable_sky(self, opacity: float, reach: float) -> None:
        """Keep the covers per cell from now on, so sky() can read the diffuse sky through
        them: a cover of 1 in a cell a ray crosses hides ``opacity`` of the light along it
        (1 at most; an obstacle's cell hides all); rays reach ``reach`` metres.

        What a ray reads is kept apart, in ``_block``: each cell's hidden share, on a grid
        one cell larger on every side whose shell stays 0, so a ray leaving the grid reads
        an empty cell by clipping alone (no bounds test per sample)."""
        nx, ny, nz = self.shape
        self.density = np.zeros_like(self.shade)
        self.opacity = float(opacity)
        self.sky_steps = max(1, int(math.ceil(float(reach) / self.cell)))
        self._shell_strides = np.array([1, nx + 2, (nx + 2) * (ny + 2)], dtype=np.int64)
        self._block = np.zeros((nx + 2) * (ny + 2) * (nz + 2))
        solid = np.flatnonzero(self.solid)
        self._block[self._shelled(solid)] = 1.0
        # The rays' sample offsets in cells, step by step (d * step, step = 1 .. steps).
        steps = np.arange(1, self.sky_steps + 1, dtype=np.float64)
        self._ray_offsets = steps[:, None, None] * SKY_DIRECTIONS[None, :, :]

    def _shelled(self, cells: np.ndarray) -> np.ndarray:
        """Flat indices of grid cells in the shelled grid of ``_block``."""
        nx, ny, _ = self.shape
        ijk = np.stack([cells % nx, (cells // nx) % ny, cells // (nx * ny)], axis=1) + 1
        return ijk @ self._shell_strides

    # -- cells -----------------------------------------------------------------------------
    def index(self, points: np.ndarray) -> np.ndarray:
        """Flat cell index of each point (points outside the grid go to its border cells)."""
        ijk = np.floor((points - self.origin) / self.cell).astype(np.int64)
        ijk = np.clip(ijk, 0, np.array(self.shape, dtype=np.int64) - 1)
        return ijk @ self.strides

    def _inner_index(self, points: np.ndarray) -> np.ndarray:
        """As index(), but kept ``depth + 1`` cells from the border so a stamp fits."""
        ijk = np.floor((points - self.origin) / self.cell).astype(np.int64)
        margin = self.depth + 1
        ijk = np.clip(ijk, margin, np.array(self.shape, dtype=np.int64) - 1 - margin)
        return ijk @ self.strides

    # -- shade -----------------------------------------------------------------------------
    def cast(self, points: np.ndarray, cover=None) -> None:
        """Each point shades the pyramid of cells below it, times its ``cover`` (the share
        of a cell's face it hides; 1 where not given)."""
        if len(points) == 0:
            return
        offsets, weights = self._stamp
        # Points in one cell cast one pyramid with their covers summed (in point order).
        cells, inverse = np.unique(self._inner_index(points), return_inverse=True)
        cover = np.ones(len(points)) if cover is None else cover
        if self.density is not None:
            own = self.index(points)
            np.add.at(self.density, own, cover)
            own = np.unique(own)
            self._block[self._shelled(own)] = np.where(
                self.solid[own], 1.0, np.minimum(self.opacity * self.density[own], 1.0))
        total = np.bincount(inverse.ravel(), weights=cover, minlength=len(cells))
        # In slices, so the temporary index arrays stay small (a few MB) for any tree.
        step = max(1, CAST_BATCH // len(offsets))
        for start in range(0, len(cells), step):
            part = slice(start, start + step)
            targets = (cells[part, None] + offsets[None, :]).ravel()
            np.add.at(self.shade, targets, (total[part, None] * weights[None, :]).ravel())

    def exposure(self, points: np.ndarray, own_cover=None) -> np.ndarray:
        """Light exposure in [0, 1] (fractions of C). ``own_cover``: the points already
        cast their shade with this cover, so their own share is given back (the paper's
        + a)."""
        s = self.shade[self.index(points)]
        if own_cover is not None:
            s = s - self.strength * own_cover
        return np.clip(FULL_LIGHT - s, 0.0, FULL_LIGHT) / FULL_LIGHT

    def least_shaded(self, points: np.ndarray, directions: np.ndarray, distance: float,
                     cos_half_angle: float) -> np.ndarray:
        """Per point, the unit direction V (among the 26 neighbour directions inside the
        perception cone about ``directions``) to the least shaded cell ``distance`` away;
        the point's own direction where the cone holds none. Ties go to the first in
        NEIGHBOUR_DIRECTIONS' order."""
        cand = NEIGHBOUR_DIRECTIONS
        targets = points[:, None, :] + cand[None, :, :] * distance
        s = self.shade[self.index(targets.reshape(-1, 3))].reshape(len(points), len(cand))
        # Component by component (no BLAS dot: its summation order varies between builds).
        cos = (directions[:, 0:1] * cand[None, :, 0] + directions[:, 1:2] * cand[None, :, 1]
               + directions[:, 2:3] * cand[None, :, 2])
        s = np.where(cos >= cos_half_angle, s, np.inf)
        best = np.argmin(s, axis=1)
        found = np.isfinite(s[np.arange(len(points)), best])
        return np.where(found[:, None], cand[best], directions)

    def sky(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(light, push) per point, from the diffuse sky (enable_sky first). ``light`` in
        [0, 1]: the share of the overcast sky's light that reaches the point. ``push``: the
        way the shade turns it, minus the sum of each direction's weight times the share of
        it hidden times the direction - zero in an open sky, pointing away from what hides
        the sky, and as long as the light hidden."""
        n = len(points)
        dirs, k = SKY_DIRECTIONS, len(SKY_WEIGHTS)
        passed = np.ones((n, k))
        start = (points - self.origin) / self.cell + 1.0    # in cells of the shelled grid
        top = np.array(self.shape, dtype=np.int64) + 1
        for offset in self._ray_offsets:                # out along every ray, step by step
            at = np.floor(start[:, None, :] + offset[None, :, :]).astype(np.int64)
            np.maximum(at, 0, out=at)
            np.minimum(at, top, out=at)
            cells = at @ self._shell_strides
            passed = passed * (1.0 - self._block[cells])
        hidden = 1.0 - passed
        light = np.zeros(n)
        push = np.zeros((n, 3))
        for j in range(k):                              # a fixed order of sums
            w = SKY_WEIGHTS[j]
            light = light + w * (1.0 - hidden[:, j])
            push = push - (w * hidden[:, j])[:, None] * dirs[j][None, :]
        push[:, 2] = 0.0
        return light, push

    # -- obstacles ---------------------------------------------------------------------------
    def mark_solid(self, triangles: np.ndarray) -> int:
        """Voxelize triangles (T, 3, 3) into ``solid`` (their surface: a cell is solid where
        a triangle passes through it); returns the number of solid cells."""
        tris = np.asarray(triangles, dtype=np.float64).reshape(-1, 3, 3)
        limit = self.cell * 0.5
        grid_lo = self.origin
        grid_hi = self.origin + np.array(self.shape) * self.cell
        points = []
        while len(tris):
            # Pieces wholly outside the grid mark nothing: leave them before dividing.
            touches = np.all((tris.max(axis=1) >= grid_lo) & (tris.min(axis=1) < grid_hi), axis=1)
            tris = tris[touches]
            edges = np.stack([tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 1],
                              tris[:, 0] - tris[:, 2]], axis=1)
            longest = np.sqrt((edges ** 2).sum(axis=2)).max(axis=1)
            small = longest <= limit
            points.append(tris[small].reshape(-1, 3))
            points.append(tris[small].mean(axis=1))
            big = tris[~small]
            if len(big) * 4 > 20_000_000:
                raise ValueError("obstacles: too fine for the grid (more than 20 million "
                                 "pieces); use a larger light_cell_size")
            a, b, c = big[:, 0], big[:, 1], big[:, 2]
            ab, bc, ca = (a + b) / 2, (b + c) / 2, (c + a) / 2
            tris = np.concatenate([np.stack(t, axis=1) for t in
                                   ((a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca))])
        pts = np.concatenate(points) if points else np.zeros((0, 3))
        inside = np.all((pts >= self.origin) & (pts < self.origin + np.array(self.shape)
                                                * self.cell), axis=1)
        self.solid[self.index(pts[inside])] = True
        return int(self.solid.sum())

    def cast_from_solid(self) -> None:
        """Obstacles shade like buds: every solid cell casts the shadow pyramid."""
        cells = np.flatnonzero(self.solid)
        if len(cells) == 0:
            return
        nx, ny, _ = self.shape
        ijk = np.stack([cells % nx, (cells // nx) % ny, cells // (nx * ny)], axis=1)
        centres = self.origin + (ijk + 0.5) * self.cell
        self.cast(centres)

    def blocked(self, starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
        """Does the segment from each start to its end pass a solid cell (sampled every
        half cell, the end included, the start not)?"""
        if not self.solid.any() or len(starts) == 0:
            return np.zeros(len(starts), dtype=bool)
        span = ends - starts
        length = np.sqrt(span[:, 0] ** 2 + span[:, 1] ** 2 + span[:, 2] ** 2)
        steps = max(1, int(math.ceil(float(length.max()) / (self.cell * 0.5))))
        t = np.arange(1, steps + 1, dtype=np.float64) / steps
        samples = starts[:, None, :] + span[:, None, :] * t[None, :, None]
        return self.solid[self.index(samples.reshape(-1, 3))].reshape(len(starts), steps).any(axis=1)
