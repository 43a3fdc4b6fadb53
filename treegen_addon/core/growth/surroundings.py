"""Trees that grow into their surroundings: light and shade, obstacles, neighbours, pruning.

growth.py grows each tree as the chapter does (every random draw in the chapter's order).
This module then lets that *potential* tree grow into its surroundings, year by year: the
nodes of all trees of a stand are visited in order of their iteration (a node's parent
always comes first) and each node, standing where its (possibly bent) parent puts it:

1. reads the light exposure where it stands from the shade grid (core/growth/light.py), which
   holds the shadow of every node visited before it, of every tree, and of the obstacles;
2. turns toward the light: direction + light_phototropism * V + light_sky_weight * sky,
   normalized (Palubicki et al. 2009's default direction + xi V + eta tropism), where V is
   the direction to the least shaded cell in its perception cone;
3. stops growing when its exposure is below light_stop_exposure, when it stands in an
   obstacle or when its segment would enter one (with obstacle_response "deflect" it first
   takes the free neighbour direction closest to where it was going): a continuation that
   stops becomes its branch's END (it stays, its subtree does not grow); a new branch or a
   frond that stops is not grown at all; "enters" is tested on the grid's cells and on the
   obstacles' own triangles (core/growth/obstacles.py);
   with light_vigour, a shoot that still grows takes its length from the light allocated
   to it, or stalls (core/growth/vigour.py); that light is the diffuse sky's (light.py,
   light_diffuse), and a node also turns away from what hides its sky
   (light_diffuse_tropism);
4. casts its shadow pyramid into the grid.

After the last year each branch that is not a trunk is shed (with what grows from it) when
the mean exposure of its nodes and its sub-branches' nodes is below light_shed_exposure
(or, with light_vigour, its vigour in the grown tree is below light_vigour_stall): the
self-pruning that leaves a bare lower trunk in a dense stand; then a trunk's own fronds
below its crown go where they are in shade.

A pruned node (pruned_branches) stops like a node in deep shade, whatever the light. With
light and obstacles off, pruning only removes nodes: every other node keeps its position,
direction and size bit for bit. Node UIDs (the numbers in the bone names Branch_<uid>) are
the chapter tree's whatever is removed, so a stored prune always names the same branch.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..model import BEGIN, END, FROND, Branches, Nodes, nearest_marked_ancestor
from ..params import TreeGrowthProperties
from .fronds import frond_sizes
from .light import NEIGHBOUR_DIRECTIONS, ShadeGrid
from .obstacles import Obstacles
from .vigour import Vigour


@dataclass
class Placed:
    """One tree of a stand: its parameters, its grown (chapter) nodes, where it stands."""

    params: TreeGrowthProperties
    nodes: Nodes
    offset: tuple = (0.0, 0.0, 0.0)


def pruned_uids(text: str) -> list[int]:
    """The node UIDs of a pruned_branches value ("12, 40 77"): sorted, without repeats.
    Raises ValueError naming the field for anything but whole numbers >= 0."""
    out = set()
    for word in text.replace(",", " ").split():
        if not (word.isascii() and word.isdigit()):
            raise ValueError(f"pruned_branches: {word!r} is not a node number (expected whole "
                             "numbers >= 0, the <uid> of Branch_<uid> bones, separated by commas)")
        out.add(int(word))
    return sorted(out)


def affects(p: TreeGrowthProperties, obstacles=None) -> bool:
    """Does anything here change a tree grown with ``p``? (False: the chapter's tree.)"""
    return bool(p.light or _has(obstacles) or p.pruned_branches.strip())


def _has(obstacles) -> bool:
    return obstacles is not None and len(obstacles) > 0


def settle(trees: list[Placed], obstacles: np.ndarray | None = None) -> tuple[list, dict]:
    """The trees grown into their surroundings: (a Nodes per tree, stats). ``obstacles``:
    triangles (T, 3, 3) in world space, or None. The stand's light and obstacle settings are
    its first tree's parameters."""
    p = trees[0].params
    stand = _Stand(trees)
    if not p.light and not _has(obstacles):
        stand.prune_only()
        return stand.result(), {"pruned": stand.pruned_count}
    stand.grow(p, obstacles)
    return stand.result(), stand.stats


class _Stand:
    """All trees' nodes in one set of arrays (world space), and the year-by-year pass."""

    def __init__(self, trees: list[Placed]):
        self.trees = trees
        sizes = [len(t.nodes) for t in trees]
        self.base = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        cat = np.concatenate
        self.pos0 = cat([t.nodes.position + np.asarray(t.offset, dtype=np.float64)
                         for t in trees])
        self.dir0 = cat([t.nodes.direction for t in trees])
        self.right0 = cat([t.nodes.right for t in trees])
        self.dims = cat([t.nodes.dimensions for t in trees])
        self.type0 = cat([t.nodes.type for t in trees])
        self.iteration = cat([t.nodes.iteration for t in trees])
        self.order = cat([t.nodes.order for t in trees])
        self.parent = cat([np.where(t.nodes.parent >= 0, t.nodes.parent + b, -1)
                           for t, b in zip(trees, self.base)]).astype(np.int64)
        branch_base = np.concatenate([[0], np.cumsum([int(t.nodes.branch.max()) + 1
                                                       for t in trees])])
        self.branch = cat([t.nodes.branch + b for t, b in zip(trees, branch_base)])
        n = len(self.type0)
        self.cut = np.zeros(n, dtype=bool)
        self.pruned_count = 0
        for t, b in zip(trees, self.base):
            uids = [u for u in pruned_uids(t.params.pruned_branches)
                    if u < len(t.nodes) and t.nodes.parent[u] >= 0]   # a trunk root stays
            self.cut[np.array(uids, dtype=np.int64) + b] = True
            self.pruned_count += len(uids)
        self.alive = np.ones(n, dtype=bool)
        self.area = cat([_silhouette_area(t.nodes, t.params) for t in trees])
        self.type = self.type0.copy()
        self.pos = self.pos0.copy()
        self.dir = self.dir0.copy()
        self.length = self.dims[:, 2].copy()    # segment lengths (light as vigour changes them)
        self.vigour = None
        self.stats = {}

    # -- pruning alone ------------------------------------------------------------------------
    def prune_only(self):
        """Cut branches off and change nothing else."""
        removable = (self.type0 == BEGIN) | (self.type0 == FROND)
        gone_root = self.cut & removable
        stub = self.cut & ~removable
        # Below a stub, everything goes; a removed node takes its subtree with it.
        below_stub = np.zeros_like(stub)
        has_parent = self.parent >= 0
        below_stub[has_parent] = stub[self.parent[has_parent]]
        marked = gone_root | below_stub
        self.alive = nearest_marked_ancestor(self.parent, marked) < 0
        self.type[stub & self.alive] = END

    # -- the year-by-year pass ------------------------------------------------------------------
    def grow(self, p: TreeGrowthProperties, obstacles):
        grid = self._grid(p, obstacles)
        self.exact = Obstacles(obstacles) if _has(obstacles) else None
        self.vigour = (Vigour(self.parent, self.type0, p.light_apical_control)
                       if p.light and p.light_vigour else None)
        self.cover = np.minimum(self.area / (grid.cell * grid.cell), 1.0)
        # The diffuse sky (light.py) only where light vigour reads it: light alone stays the
        # pyramid's, bit for bit.
        self.sky = self.vigour is not None and (p.light_diffuse > 0.0
                                                 or p.light_diffuse_tropism > 0.0)
        if self.sky:
            grid.enable_sky(p.light_diffuse_opacity, p.light_diffuse_reach)
        self.stats.update(light_cell_size=grid.cell, light_grid_cells=int(np.prod(grid.shape)),
                          light_grid_bytes=grid.nbytes, pruned=self.pruned_count)
        n = len(self.type0)
        growing = np.zeros(n, dtype=bool)    # alive and not stopped: may have children
        self.alive[:] = False
        done = np.zeros(n, dtype=bool)
        self.stopped = 0
        for year in np.unique(self.iteration):
            group = np.flatnonzero(self.iteration == year)
            while len(group):   # a root and its first continuation share iteration 0
                par = self.parent[group]
                ready = (par < 0) | done[np.maximum(par, 0)]
                self._visit(group[ready], p, grid, growing)
                done[group[ready]] = True
                group = group[~ready]
        if p.light:
            self._shed(p, grid)

    def _grid(self, p, obstacles) -> ShadeGrid:
        """A grid over every tree's reach (a box of the root's distance to its farthest
        node around each root) and the obstacles inside it."""
        lo, hi = [], []
        for t in self.trees:
            o = np.asarray(t.offset, dtype=np.float64)
            d = t.nodes.position
            reach = float(np.sqrt((d[:, 0] ** 2 + d[:, 1] ** 2 + d[:, 2] ** 2).max()))
            lo.append(o + np.array([-reach, -reach, min(0.0, float(d[:, 2].min()))]))
            hi.append(o + reach)
        grid = ShadeGrid(np.min(lo, axis=0), np.max(hi, axis=0), p.light_cell_size,
                         p.light_shadow_depth, p.light_shadow_strength,
                         p.light_shadow_falloff, reach=p.light_perception_distance)
        if _has(obstacles):
            self.stats["obstacle_cells"] = grid.mark_solid(obstacles)
            if p.light:
                grid.cast_from_solid()
        return grid

    def _visit(self, g, p, grid, growing):
        """One set of nodes whose parents are settled: place, read the light, turn, stop or
        grow, cast shade."""
        par = self.parent[g]
        has_parent = par >= 0
        lives = ~has_parent | growing[np.maximum(par, 0)]
        g = g[lives]
        par, has_parent = par[lives], has_parent[lives]
        if len(g) == 0:
            return
        start = self.pos0[g].copy()
        q = par[has_parent]
        # A frond sits at its parent node, or at the parent's segment end where it was
        # grown at a branch tip (end_frond_at_tip); anything else starts at the segment end.
        frond = (self.type0[g[has_parent]] == FROND)[:, None]
        at_tip = (self.pos0[g[has_parent]] != self.pos0[q]).any(axis=1)[:, None]
        start[has_parent] = np.where(frond & ~at_tip, self.pos[q],
                                     self.pos[q] + self.dir[q] * self.length[q, None])
        d = self.dir0[g].copy()
        stop = self.cut[g].copy()
        if p.light:
            light = grid.exposure(start)
            stop |= (light < p.light_stop_exposure) & has_parent
            if self.vigour is not None:
                sky, push = grid.sky(start) if self.sky else (None, None)
                felt = self._vigour_light(p, light, sky)
                stop |= self._grow_by_vigour(p, g, felt, stop, has_parent)
            d = self._toward_light(p, grid, start, d)
            if self.sky and p.light_diffuse_tropism > 0.0:
                # Phototropism toward the more open sky (Palubicki et al. 2009's shoots
                # turn toward the most light): pushed away from what hides the sky, as
                # hard as the share of light it hides; in an open sky, no turn at all.
                # The trunk is exempt (as from gravity): its own gravitropism holds it
                # upright, and turned like a shoot it laid an oak beside a wall at 45 deg.
                limb = (self.order[g] > 0)[:, None]
                d = _normalized_rows(d + p.light_diffuse_tropism * limb * push, d)
        if self.exact is not None:
            d, blocked = self._around_obstacles(p, grid, self.exact, start, d,
                                                self.length[g, None])
            stop |= blocked & has_parent
        self.pos[g] = start
        self.dir[g] = d
        removable = (self.type0[g] == BEGIN) | (self.type0[g] == FROND)
        removed = stop & removable
        self.alive[g] = ~removed
        growing[g] = ~stop
        self.type[g[stop & ~removable]] = END
        self.stopped += int(stop.sum())
        if p.light:
            grid.cast(start[~removed], self.cover[g[~removed]])

    def _grow_by_vigour(self, p, g, light, stop, has_parent) -> np.ndarray:
        """Light as vigour (core/growth/vigour.py): the shoots of the nodes ``g`` that
        still grow take their length from their vigour; returns which stall."""
        shoot = has_parent & ~stop & (self.type0[g] != FROND)
        buds = g[shoot]
        f = self.vigour.allocate(buds, self._felt(p, light[shoot]))
        self.length[buds] = self.dims[buds, 2] * np.minimum(f, p.light_vigour_max)
        stall = np.zeros(len(g), dtype=bool)
        stall[np.flatnonzero(shoot)[f < p.light_vigour_stall]] = True
        return stall

    def _final_vigour(self, p, grid) -> np.ndarray:
        """Per node, its vigour in the grown tree: the allocation of the light its leaves
        (its branch tips where a branch has none) receive from straight above (the
        pyramid's exposure). Not the diffuse sky's: a crown's inner shoots hide each other's
        low sky, and shedding by it thinned a lone oak to 40-50 % of its leaves; the sky
        already shaped where the tree grew."""
        tips = np.flatnonzero(self.alive & (self.parent >= 0)
                              & ((self.type0 == FROND) | (self.type == END)))
        has_leaf = np.zeros(len(self.type0), dtype=bool)
        has_leaf[self.parent[tips[self.type0[tips] == FROND]]] = True
        tips = tips[(self.type0[tips] == FROND) | ~has_leaf[tips]]
        light = grid.exposure(self.pos[tips], self.cover[tips])
        return self.vigour.through(tips, self._felt(p, light))

    @staticmethod
    def _vigour_light(p, light, sky):
        """The light vigour is allocated from: the pyramid's exposure, with light_diffuse
        of it taken from the diffuse sky instead (the low sky a neighbour hides)."""
        if sky is None or p.light_diffuse == 0.0:
            return light
        return (1.0 - p.light_diffuse) * light + p.light_diffuse * sky

    @staticmethod
    def _felt(p, q):
        """The light a bud feels: Q ** light_vigour_contrast, by exact products."""
        felt = q
        for _ in range(p.light_vigour_contrast - 1):
            felt = felt * q
        return felt

    @staticmethod
    def _toward_light(p, grid, start, d):
        xi, eta = p.light_phototropism, p.light_sky_weight
        if xi == 0.0 and eta == 0.0:
            return d
        out = d
        if xi != 0.0:
            cos_half = math.cos(math.radians(p.light_perception_angle) / 2.0)
            v = grid.least_shaded(start, d, p.light_perception_distance, cos_half)
            out = out + xi * v
        if eta != 0.0:
            out = out + eta * _unit(np.asarray(p.light_sky_direction, dtype=np.float64))
        return _normalized_rows(out, d)

    @staticmethod
    def _around_obstacles(p, grid, exact, start, d, length):
        """(directions, blocked): a node is blocked where it stands in an obstacle's cell
        or its segment passes one, or meets an obstacle's triangles (the cells alone can
        let a segment slip between them). With "deflect", a blocked node takes the first
        free one of the 26 neighbour directions within 90 degrees of its own, closest
        first."""
        inside = grid.solid[grid.index(start)]

        def passes(starts, ends):
            return grid.blocked(starts, ends) | exact.crosses(starts, ends)

        blocked = inside | passes(start, start + d * length)
        if p.obstacle_response == "deflect" and blocked.any():
            rows = np.flatnonzero(blocked & ~inside)
            cand = NEIGHBOUR_DIRECTIONS
            dd = d[rows]
            cos = (dd[:, 0:1] * cand[None, :, 0] + dd[:, 1:2] * cand[None, :, 1]
                   + dd[:, 2:3] * cand[None, :, 2])
            ranked = np.argsort(-cos, axis=1, kind="stable")
            for k in range(len(cand)):
                if len(rows) == 0:
                    break
                pick = ranked[:, k]
                ok_angle = cos[np.arange(len(rows)), pick] > 0.0
                trial = cand[pick]
                free = ok_angle & ~passes(start[rows], start[rows] + trial * length[rows])
                d[rows[free]] = trial[free]
                blocked[rows[free]] = False
                rows, ranked, cos = rows[~free], ranked[~free], cos[~free]
        return d, blocked

    def _shed(self, p, grid):
        """Self-pruning, from the twigs inward: a branch (not a trunk) is shed when the mean
        exposure of its own leaves (of its own nodes where it has no fronds) is below
        light_shed_exposure and every branch growing from it was shed too."""
        threshold = p.light_shed_exposure
        if threshold <= 0.0:
            return
        nb = int(self.branch.max()) + 1
        kept = self.alive & (self.parent >= 0)
        fronds = kept & (self.type0 == FROND)
        has_fronds = np.zeros(nb, dtype=bool)
        has_fronds[self.branch[fronds]] = True
        judged = np.flatnonzero(kept & (fronds | ~has_fronds[self.branch]))
        light = np.bincount(self.branch[judged], minlength=nb,
                            weights=grid.exposure(self.pos[judged], self.cover[judged]))
        count = np.bincount(self.branch[judged], minlength=nb)
        mean = light / np.maximum(count, 1)
        begins = np.flatnonzero(self.type0 == BEGIN)     # branch b starts at begins[b]
        parent_branch = np.full(nb, -1, dtype=np.int64)
        inner = self.parent[begins] >= 0
        parent_branch[inner] = self.branch[self.parent[begins[inner]]]
        dark = ((mean < threshold) | ~self.alive[begins]) & (self.order[begins] >= 1)
        if self.vigour is not None:
            dark |= (self._final_vigour(p, grid)[begins] < p.light_vigour_stall) & (
                self.order[begins] >= 1)
        dark, parent_branch = dark.tolist(), parent_branch.tolist()
        live_kids = [0] * nb
        shed = []
        for b in range(nb - 1, -1, -1):   # a sub-branch's index is above its parent's
            if dark[b] and live_kids[b] == 0:
                shed.append(b)
            elif parent_branch[b] >= 0:
                live_kids[parent_branch[b]] += 1
        marked = np.zeros(len(self.type0), dtype=bool)
        marked[begins[np.array(shed, dtype=np.int64)]] = True
        marked &= self.alive
        self.alive &= nearest_marked_ancestor(self.parent, marked) < 0
        bare = self._bare_trunk_fronds(grid, threshold)
        self.alive[bare] = False
        self.stats.update(shed_branches=int(marked.sum()), stopped_nodes=self.stopped,
                          shed_trunk_fronds=len(bare))

    def _bare_trunk_fronds(self, grid, threshold) -> np.ndarray:
        """The fronds on a trunk below its tree's crown (the lowest living branch start)
        that get less light than ``threshold``: a trunk carries no leaves of its own where
        shade has bared it. A tree without branches (a palm) keeps its trunk's fronds: they
        are its crown."""
        out = []
        for i in range(len(self.trees)):
            s = slice(int(self.base[i]), int(self.base[i + 1]))
            alive, kind = self.alive[s], self.type0[s]
            starts = alive & (kind == BEGIN) & (self.parent[s] >= 0)
            if not starts.any():
                continue
            crown_base = self.pos[s][starts, 2].min()
            low = np.flatnonzero(alive & (kind == FROND) & (self.order[s] == 0)
                                 & (self.pos[s][:, 2] < crown_base)) + int(self.base[i])
            if len(low):
                dark = grid.exposure(self.pos[low], self.cover[low]) < threshold
                out.append(low[dark])
        return np.concatenate(out) if out else np.zeros(0, dtype=np.int64)

    # -- the result -----------------------------------------------------------------------------
    def result(self) -> list:
        out = []
        for i, t in enumerate(self.trees):
            s = slice(int(self.base[i]), int(self.base[i + 1]))
            offset = np.asarray(t.offset, dtype=np.float64)
            dims = self.dims[s]
            if self.vigour is not None:
                dims = dims.copy()
                dims[:, 2] = self.length[s]
            out.append(kept_nodes(t.nodes, self.alive[s], self.type[s],
                                  self.pos[s] - offset, self.dir[s], self.right0[s], dims))
        return out


def kept_nodes(nodes: Nodes, keep: np.ndarray, types: np.ndarray, position: np.ndarray,
               direction: np.ndarray, right: np.ndarray,
               dimensions: np.ndarray | None = None) -> tuple[Nodes, Branches]:
    """The nodes marked ``keep`` (a kept node's parent is kept) with new types, positions,
    directions (and segment lengths: ``dimensions``, None for the grown ones); ``uid`` keeps
    each node's UID in the full tree. Unchanged rows stay bit for bit (right is made
    orthogonal again only where the direction changed)."""
    new_index = np.cumsum(keep) - 1
    uid = np.flatnonzero(keep)
    old_parent = nodes.parent[uid]
    parent = np.where(old_parent >= 0, new_index[np.maximum(old_parent, 0)], -1).astype(np.int32)
    kind = types[uid].astype(np.int8)
    d = direction[uid]
    r = right[uid].copy()
    moved = np.any(d != nodes.direction[uid], axis=1)
    if moved.any():
        r[moved] = _orthonormal_right(d[moved], r[moved])
    children = []
    for u in uid.tolist():
        kids = [int(new_index[c]) for c in nodes.children[u] if keep[c]]
        if any(kind[k] == END for k in kids):   # fronds before the END (see growth.py)
            kids = ([k for k in kids if kind[k] == FROND]
                    + [k for k in kids if kind[k] != FROND])
        children.append(kids)
    begins = np.flatnonzero(kind == BEGIN).astype(np.int32)
    index_of_begin = np.full(len(uid), -1, dtype=np.int32)
    index_of_begin[begins] = np.arange(len(begins), dtype=np.int32)
    branch = index_of_begin[nearest_marked_ancestor(parent, kind == BEGIN)]
    base_uid = nodes.uid if nodes.uid is not None else np.arange(len(nodes))
    dims = nodes.dimensions if dimensions is None else dimensions
    kept = Nodes(position=position[uid], direction=d, right=r,
                 dimensions=dims[uid], type=kind,
                 iteration=nodes.iteration[uid], branch_segment=nodes.branch_segment[uid],
                 parent=parent, branch=branch, children=children, order=nodes.order[uid],
                 uid=base_uid[uid].astype(np.int64))
    return kept, Branches(begin=begins, parent_node=parent[begins])


def _silhouette_area(nodes: Nodes, p: TreeGrowthProperties) -> np.ndarray:
    """What each node hides from the sky (m^2): a frond its leaf card (width x height),
    wood its segment's side (diameter x length)."""
    dims = nodes.dimensions
    area = 2.0 * dims[:, 0] * dims[:, 2]
    fronds = np.flatnonzero(nodes.type == FROND)
    if len(fronds):
        size = frond_sizes(nodes, fronds, p) * p.leaf_scale
        area[fronds] = 2.0 * size[:, 0] * size[:, 2]
    return area


def _unit(v: np.ndarray) -> np.ndarray:
    return v / math.sqrt(float(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]))


def _normalized_rows(v: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    n = np.sqrt(v[:, 0] ** 2 + v[:, 1] ** 2 + v[:, 2] ** 2)
    ok = n > 1e-12
    out = fallback.copy()
    out[ok] = v[ok] / n[ok, None]
    return out


def _orthonormal_right(d: np.ndarray, r: np.ndarray) -> np.ndarray:
    """``r`` made orthogonal to ``d`` (Gram-Schmidt), any perpendicular where parallel."""
    along = d[:, 0] * r[:, 0] + d[:, 1] * r[:, 1] + d[:, 2] * r[:, 2]
    x = r - d * along[:, None]
    n = np.sqrt(x[:, 0] ** 2 + x[:, 1] ** 2 + x[:, 2] ** 2)
    bad = n < 1e-9
    if bad.any():
        alt = np.where(np.abs(d[bad, 0:1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
        along = (d[bad] * alt).sum(axis=1)
        x[bad] = alt - d[bad] * along[:, None]
        n[bad] = np.sqrt((x[bad] ** 2).sum(axis=1))
    return x / n[:, None]
