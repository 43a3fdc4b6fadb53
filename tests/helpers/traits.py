"""The traits that make a species read as itself (../shared/notes/species.md, docs/species.md),
measured on a grown tree's core model: its mesh (``MeshArrays``: material 1 is foliage) and
its nodes. Every measure is in tree space (the root at the origin, Z up) and needs no
Blender.

- ``wh``: crown width over total height; the width is the mean of the tree's X and Y
  extents (bark and leaves), the height its top.
- ``crown_base``: where the foliage starts, as a share of the height: the 2 % quantile of
  the leaf vertices' heights (a stray low card does not move it).
- ``widest_at``: the height (share of H) of the tenth of the crown whose leaves spread
  widest.
- ``hanging_share``: the share of leaf vertices lower than the node their frond grew from
  by at least 5 % of the tree's height: foliage that hangs from its limb.
- ``drooping_share``: the share of leaf vertices lower than their frond's node at all
  (by 2 cm): twigs that arch over and hang (a birch's), against twigs held up (an aspen's).
- ``strand_verticality``: for the points of the twigs (bark vertices made for a frond) more
  than 0.3 m from their frond's node, the mean downward component of the direction from the
  node to the point: 1 for strands hanging plumb (a willow's), 0 level, below 0 rising
  (0 without twigs).
- ``tip_share``: per leaf vertex, where its frond sits along its branch (0 at the branch's
  base, 1 at its tip); the share of leaf vertices on the outer fifth of their branch
  (needles in tufts at the shoot ends, a bare inner crown).
- ``leader_reaches_top``: whether the trunk's own line (the first branch, from the root)
  reaches within 10 % of the tree's top (a spruce's leader does; an open-grown oak's trunk
  vanishes into its limbs).
- ``stems_at_base``: branches of order 0 or 1 starting below 10 % of the height (a bush's
  and a shrub's several stems).
- ``inner_share``: the share of leaf vertices nearer the trunk's axis than 40 % of the
  crown's reach at their height (the 95 % quantile of the leaves' distance from the axis in
  their tenth of the crown): a pine's bare inner crown is low, a spruce's full one high.
- ``near_end_share``: the share of fronds growing from a node at most END_YEARS iterations
  (the growth's years) before its branch's last node: needles on the last years of each
  shoot (a pine's tufts) are near 1, needles along the whole branch lower.
- ``j_share``: the share of the limbs (order-1 branches) shaped like a J: leaving the trunk
  heading below level and ending heading up (a Douglas-fir's limbs).
- ``flat_share``: the share of leaf triangles (by area) facing within 30 degrees of straight
  up or down: a fir's flat sprays open to the sky are high, hanging curtains low.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from treegen_addon.core import BEGIN, FROND
from treegen_addon.core.geometry.skeleton import node_arc

LEAVES = 1
LOW_QUANTILE = 0.02
HANG_DROP = 0.05
DROOP_DROP = 0.02
STRAND_REACH = 0.3
TIP_ZONE = 0.8
BANDS = 10
INNER = 0.4
END_YEARS = 3
FLAT_COS = float(np.cos(np.radians(30.0)))


@dataclass(frozen=True)
class Traits:
    height: float
    wh: float
    crown_base: float
    widest_at: float
    hanging_share: float
    drooping_share: float
    strand_verticality: float
    tip_share: float
    leader_reaches_top: bool
    stems_at_base: int
    leaf_vertices: int
    inner_share: float = 0.0
    flat_share: float = 0.0
    near_end_share: float = 0.0
    j_share: float = 0.0

    def row(self) -> str:
        return (f"H {self.height:5.1f} m  W/H {self.wh:4.2f}  crown from {self.crown_base:4.2f}"
                f"  widest at {self.widest_at:4.2f}  hanging {self.hanging_share:4.2f}"
                f"  droop {self.drooping_share:4.2f}  plumb {self.strand_verticality:4.2f}"
                f"  tips {self.tip_share:4.2f}  leader {'yes' if self.leader_reaches_top else 'no '}"
                f"  stems {self.stems_at_base}  inner {self.inner_share:4.2f}"
                f"  flat {self.flat_share:4.2f}  near end {self.near_end_share:4.2f}"
                f"  J {self.j_share:4.2f}")


def leaf_positions(model) -> np.ndarray:
    mesh = model.mesh
    leaf_tris = mesh.triangles[mesh.material_index == LEAVES]
    return mesh.positions[np.unique(leaf_tris)].astype(np.float64)


def _leaf_vertex_ids(model) -> np.ndarray:
    mesh = model.mesh
    return np.unique(mesh.triangles[mesh.material_index == LEAVES])


def measure(model) -> Traits:
    mesh, nodes = model.mesh, model.nodes
    pos = mesh.positions.astype(np.float64)
    height = float(pos[:, 2].max())
    width = float(np.mean(pos[:, :2].max(0) - pos[:, :2].min(0)))
    leaf_ids = _leaf_vertex_ids(model)
    leaf = pos[leaf_ids]
    strands = _strand_verticality(model)
    if len(leaf) == 0:
        crown_base = widest_at = hanging = drooping = tips = inner = flat = 0.0
    else:
        crown_base = float(np.quantile(leaf[:, 2], LOW_QUANTILE)) / height
        widest_at = _widest_band(leaf, height)
        frond = mesh.vertex_node[leaf_ids]
        below = leaf[:, 2] < nodes.position[frond, 2] - HANG_DROP * height
        hanging = float(below.mean())
        drooping = float((leaf[:, 2] < nodes.position[frond, 2] - DROOP_DROP).mean())
        arc, length = node_arc(nodes)
        on_branch = nodes.parent[frond]                 # the node the frond hangs from
        along = arc[on_branch] / np.maximum(length[on_branch], 1e-9)
        tips = float((along >= TIP_ZONE).mean())
        inner = _inner_share(leaf)
        flat = _flat_share(mesh)
    trunk = (nodes.branch == 0) & (nodes.type != FROND)
    leader = bool(nodes.position[trunk, 2].max() >= 0.9 * height) if trunk.any() else False
    starts = (nodes.type == BEGIN) & (nodes.order <= 1) & (nodes.position[:, 2] < 0.1 * height)
    return Traits(height, width / height, crown_base, widest_at, hanging, drooping, strands,
                  tips, leader, int(starts.sum()), len(leaf), inner, flat,
                  _near_end_share(nodes), _j_share(nodes))


def _strand_verticality(model) -> float:
    mesh, nodes = model.mesh, model.nodes
    bark = np.ones(mesh.vertex_count, bool)
    bark[np.unique(mesh.triangles[mesh.material_index == LEAVES])] = False
    twig = bark & (nodes.type[mesh.vertex_node] == FROND)
    rel = mesh.positions[twig].astype(np.float64) - nodes.position[mesh.vertex_node[twig]]
    dist = np.linalg.norm(rel, axis=1)
    far = dist > STRAND_REACH
    if not far.any():
        return 0.0
    return float(np.mean(-rel[far, 2] / dist[far]))


def _near_end_share(nodes) -> float:
    """Share of fronds whose node is at most END_YEARS iterations before its branch's last."""
    wood = nodes.type != FROND
    last = np.full(int(nodes.branch.max()) + 1, -1)
    np.maximum.at(last, nodes.branch[wood], nodes.iteration[wood])
    on = nodes.parent[nodes.type == FROND]
    if len(on) == 0:
        return 0.0
    return float((last[nodes.branch[on]] - nodes.iteration[on] <= END_YEARS).mean())


def _j_share(nodes) -> float:
    """Share of order-1 branches whose first node heads below level and whose last node
    heads up."""
    wood = nodes.type != FROND
    limbs = np.flatnonzero((nodes.type == BEGIN) & (nodes.order == 1))
    if len(limbs) == 0:
        return 0.0
    j = 0
    for begin in limbs:
        own = np.flatnonzero(wood & (nodes.branch == nodes.branch[begin]))
        tip = own[np.argmax(nodes.iteration[own])]
        j += nodes.direction[begin, 2] < 0.0 and nodes.direction[tip, 2] > 0.0
    return j / len(limbs)


def _inner_share(leaf: np.ndarray) -> float:
    """Share of leaf vertices nearer the trunk's axis (the root's vertical) than INNER of
    the crown's reach in their band of BANDS (its leaves' 95 % quantile distance)."""
    r = np.hypot(leaf[:, 0], leaf[:, 1])
    edges = np.linspace(leaf[:, 2].min(), leaf[:, 2].max(), BANDS + 1)
    band = np.clip(np.searchsorted(edges, leaf[:, 2], side="right") - 1, 0, BANDS - 1)
    reach = np.zeros(BANDS)
    for b in range(BANDS):
        if (band == b).any():
            reach[b] = np.quantile(r[band == b], 0.95)
    return float((r < INNER * reach[band]).mean())


def _flat_share(mesh) -> float:
    """Area share of leaf triangles whose normal is within 30 degrees of the vertical."""
    tris = mesh.triangles[mesh.material_index == LEAVES]
    p = mesh.positions.astype(np.float64)
    n = np.cross(p[tris[:, 1]] - p[tris[:, 0]], p[tris[:, 2]] - p[tris[:, 0]])
    area = np.linalg.norm(n, axis=1)
    ok = area > 0
    cos = np.abs(n[ok, 2]) / area[ok]
    return float(area[ok][cos >= FLAT_COS].sum() / max(area[ok].sum(), 1e-12))


def _widest_band(leaf: np.ndarray, height: float) -> float:
    """Middle height (share of H) of the band of BANDS whose leaves spread widest."""
    lo = leaf[:, 2].min()
    edges = np.linspace(lo, leaf[:, 2].max(), BANDS + 1)
    band = np.clip(np.searchsorted(edges, leaf[:, 2], side="right") - 1, 0, BANDS - 1)
    spread = np.zeros(BANDS)
    for b in range(BANDS):
        xy = leaf[band == b, :2]
        if len(xy) > 1:
            spread[b] = float(np.mean(xy.max(0) - xy.min(0)))
    best = int(spread.argmax())
    return float((edges[best] + edges[best + 1]) / 2.0) / height


def median_traits(preset_id: str, seeds=(1, 2, 3)) -> dict:
    """Each trait's median over ``seeds`` of the built-in preset (and the per-seed values)."""
    from treegen_addon.core import build_tree
    from treegen_addon.formats import presets
    params = presets.load_preset(preset_id)
    each = [measure(build_tree(params.replace(seed=s))) for s in seeds]
    fields = [f for f in Traits.__dataclass_fields__]
    return {f: float(np.median([getattr(t, f) for t in each])) for f in fields} | {"each": each}


def out_of_range(measured: dict, ranges: dict) -> list[str]:
    """The traits whose median lies outside its (lo, hi) range, as readable lines."""
    return [f"{name} {measured[name]:.2f} not in [{lo}, {hi}]"
            for name, (lo, hi) in ranges.items() if not lo <= measured[name] <= hi]


def porosity(model, cells: int = 160) -> float:
    """The share of sky seen through the crown from the side (looking along +Y): the mesh's
    triangles (bark, and leaf cards as cut out) rasterised on a square grid of ``cells``
    across the tree's height, and within each row of the crown (from where the foliage
    starts to the top) the cells between the row's outermost covered cells that no triangle
    covers. Each triangle marks the cells of a barycentric lattice of points fine enough
    for its size (two points a cell), so a leaf card drawn as a whole quad (not cut out)
    counts as opaque: the estimate is a lower bound of what a render shows."""
    mesh = model.mesh
    pos = mesh.positions.astype(np.float64)
    height = pos[:, 2].max()
    size = height / cells
    x0 = pos[:, 0].min()
    cols = int(np.ceil((pos[:, 0].max() - x0) / size)) + 1
    grid = np.zeros((cells + 1, cols), bool)
    tri = pos[mesh.triangles][:, :, [0, 2]]
    tri[:, :, 0] = (tri[:, :, 0] - x0) / size
    tri[:, :, 1] = tri[:, :, 1] / size
    extent = (tri.max(1) - tri.min(1)).max(1)
    steps = np.ceil(2.0 * extent).astype(int) + 1
    for k in np.unique(steps):
        group = tri[steps == k]
        i, j = np.meshgrid(np.arange(k + 1), np.arange(k + 1))
        keep = i + j <= k
        u, v = i[keep] / k, j[keep] / k
        pts = (group[:, None, 0] * (1 - u - v)[None, :, None] + group[:, None, 1] * u[None, :, None]
               + group[:, None, 2] * v[None, :, None]).reshape(-1, 2)
        cx = np.clip(pts[:, 0].astype(int), 0, cols - 1)
        cz = np.clip(pts[:, 1].astype(int), 0, cells)
        grid[cz, cx] = True
    base = int(measure(model).crown_base * cells)
    crown = grid[max(base, 0):]
    filled = crown.any(1)
    first = np.argmax(crown, 1)
    last = cols - 1 - np.argmax(crown[:, ::-1], 1)
    span = np.where(filled, last - first + 1, 0)
    return float(1.0 - crown.sum() / max(span.sum(), 1))
