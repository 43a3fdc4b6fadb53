"""The layered wind model (``wind_model = "layered"``): a mean lean into the wind, sway in
layers (trunk, branches, twigs) and gusts that travel across a grove, baked as the same
per-bone angle keys about up x wind that the chapter's model bakes (core/motion/wind.py), so
every writer and exporter plays it unchanged. docs/wind.md has the model, its sources
(SpeedTree's layers, Pivot Painter 2's per-level pivots, Stam's spectral synthesis) and
what it measures.

Every bone belongs to one branch (the trunk is a branch too). A branch's own motion, the
turn of its tip relative to its base, is shared among its bones in proportion to their
length (a uniform bend: a branch bends as far whether it has 3 bones or 10). The bones'
rotations are local, so a child rides on everything its parents do: a twig's world angle is
the trunk's sway plus each branch's on the way out plus its own.

Per branch, about the one axis up x wind:

    turn(t) = lean(U) (1 + G gust(t)) + sway(U) s(t)

* ``lean(U)``: the mean bend, ``wind_lean`` at 10 m/s, scaled by (U / 10) ** drag exponent
  (plant drag grows as U^1 to U^1.5: Barois & de Langre 2013).
* ``s(t)``: unit-RMS broadband sway, drawn by spectral synthesis on the loop's frequency
  grid k / T (so it loops exactly, value and slope): per bin the power of a damped
  oscillator at the branch's natural frequency driven by a wind spectrum falling as
  f^(-5/3) (Kaimal's inertial range), and a phase from a hash of the middle of the branch's
  first bone in world space (neighbours and neighbouring trees are out of step; the trunk,
  forks and all, one signal from the tree's place). Below half the natural frequency the bin
  is empty, and a branch's below 1.5 trunk frequencies: there the parents' layers and the
  lean carry the motion, so a twig moves with the trunk on the trunk's band.
* Frequencies: the trunk 490 d / H^2 Hz (Milne 1991; d at breast height), held within
  TRUNK_HZ; a branch 2-4 times that, higher as the length it carries is shorter
  (elastic similarity, f ~ L^-1/2), jittered per branch; bones at the ends of chains add a
  twig layer at TWIG_HZ. Nothing above BONE_TOP_HZ is keyed (leaf flutter is for the shader
  data, core/motion/vertex_wind.py).
* Amplitudes: the trunk's and branches' sway grow as U, the twigs' as sqrt(U) (flutter
  depends only weakly on wind speed: Tadrist et al. 2018), so a storm moves the branches
  more than the twigs, and the lean (U^1.3 by default) outgrows the sway.
* Across the wind: a second sway per branch from the same spectrum, out of step with the
  first (other phases), ``wind_cross`` times its size, no lean and no gust, about the
  horizontal downwind axis. One curve a bone turns it about one axis, so every other bone of
  a branch carries it (``layout_of``) and the branch's tip traces an ellipse.
* ``gust(t)``: ``wind_gusts`` crests a loop, each a fast rise and a slow fall (three terms of
  a sawtooth's series, smoothed), mean 0 so the mean pose is the lean; it travels downwind
  at the wind speed, in world space: a tree d metres further downwind meets it d / U later.
  G is the clip's gustiness. The gust surges the lean (the trees bow one after another);
  the sway keeps its size.

Each key comes with its exact rate (the derivative of the same sums), which the Bezier
handles carry (blender/animation.py), so 12 keys a second suffice for a 4 Hz band.

Numbers are computed so the keys are the same bit for bit wherever they are built: the
trigonometry from libm tables (``math``) or a libm table and elementwise arithmetic
(``exact_cos_sin``; numpy's own sin, cos and pow differ between builds), and the sums as
elementwise numpy operations in a fixed order (never a matrix product: BLAS rounds as its
build likes). Whole rows of bones at a time: a Regenerate waits for this.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..model import Nodes, Skeleton, WindKeys
from ..params import TreeGrowthProperties

REFERENCE_SPEED = 10.0          # m/s at which wind_lean is the trunk's lean
TRUNK_HZ = (0.15, 0.6)          # trunk frequency bounds: open-grown broadleaves sway at
                                # 0.26-0.56 Hz, conifers ~0.35 Hz; the top keeps the branch
                                # band (2-4x) below the twig layer
BRANCH_RATIO = (2.0, 4.0)       # branch frequency over the trunk's (cantilever scaling)
FREQUENCY_JITTER = 0.1          # a branch's frequency varies by +-10% (hash of its position)
TWIG_HZ = 3.2                   # the twig layer at the ends of chains
BONE_TOP_HZ = 4.0               # the highest frequency bone keys carry
KEYS_PER_CYCLE = 3              # at BONE_TOP_HZ: 12 keys a second (a key every other frame
                                # at 24 fps). Each key carries its exact slope (the Bezier
                                # handles), so the cubic between two keys stays within 2% of
                                # a bone's RMS sway of the band-limited signal (docs/wind.md);
                                # 24 keys a second cost twice the keys for nothing visible
MAX_KEYS = 2400                 # a longer loop is keyed more sparsely (and its top lower)
DAMPING = {"trunk": 0.12, "branch": 0.15, "twig": 0.25}   # damping ratios (>= 0.08: Moore
                                                          # & Maguire 2004)
HIGH_PASS = 0.5                 # a layer's bins start at this share of its frequency,
TRUNK_BAND = 1.5                # and a branch's or twig's above this many trunk frequencies:
                                # slower, it moves with the trunk (large eddies are coherent)
SPECTRUM_SLOPE = -5.0 / 3.0     # the driving wind spectrum's slope (Kaimal, inertial range)
# Sway RMS of each layer at REFERENCE_SPEED, as a share of wind_lean, and its growth with U.
SWAY = {"trunk": (0.8, 1.0), "branch": (0.45, 1.0), "twig": (0.4, 0.5)}
BRANCH_LEAN = 0.6               # a branch's lean (its tip against its base) over the trunk's
ORDER_FALLOFF = 0.6             # each branch order sways this much less than the one it grows
                                # on, so a twig's branch band stays bounded however deep it is
GUST_HARMONICS = 3              # terms of a gust's series: rising for 31% of each gust and
                                # falling for the rest, smooth, far below the bone band's top
BREAST_HEIGHT = 1.3             # m: where the trunk's diameter is taken (or at 10% of height)


@dataclass(frozen=True)
class Layout:
    """What the layered wind reads off a skeleton standing at its place."""

    branch_of_bone: np.ndarray      # (B,) index into the branches below
    weight: np.ndarray              # (B,) the bone's share of its branch's turn along the
                                    # wind (0 on a cross bone)
    cross: np.ndarray               # (B,) bool: the bone turns across the wind instead
    cross_weight: np.ndarray        # (B,) its share of the branch's cross-wind turn
    is_trunk: np.ndarray            # (nb,) bool per branch
    frequency: np.ndarray           # (nb,) natural frequency of each branch (Hz)
    branch_key: np.ndarray          # (nb,) uint64 hash of the branch's first bone's middle
    order: np.ndarray               # (nb,) branch order (0: a trunk)
    twig: np.ndarray                # (B,) bool: the bone carries a twig layer
    bone_key: np.ndarray            # (B,) uint64 hash of the bone's middle (world space)
    trunk_hz: float


# --- Hashes (exact integer arithmetic: the same everywhere) --------------------------------

def _mix(x: np.ndarray) -> np.ndarray:
    """splitmix64's finaliser: every input bit reaches every output bit."""
    x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return x ^ (x >> np.uint64(31))


def position_keys(points: np.ndarray) -> np.ndarray:
    """(n,) uint64 per world position (n, 3), from its millimetres."""
    mm = np.round(np.asarray(points, np.float64) * 1000.0).astype(np.int64).view(np.uint64)
    h = np.full(len(mm), np.uint64(0x9E3779B97F4A7C15))
    with np.errstate(over="ignore"):
        for axis in range(3):
            h = _mix(h ^ mm[:, axis])
    return h


def unit_hash(keys: np.ndarray, salt: int) -> np.ndarray:
    """[0, 1) per key and salt."""
    with np.errstate(over="ignore"):
        h = _mix(keys ^ _mix(np.full(len(keys), np.uint64(salt))))
    return (h >> np.uint64(11)).astype(np.float64) / float(1 << 53)


# --- The skeleton's layout -----------------------------------------------------------------

def carried_length(bones: Skeleton) -> np.ndarray:
    """(B,) the summed length of each bone and every bone it carries (parents precede
    their children, so one backward pass adds each bone into its parent)."""
    carried = np.linalg.norm(bones.tail - bones.head, axis=1).tolist()
    parent = bones.parent.tolist()          # lists: numpy's scalar indexing is 10x slower
    for b in range(len(parent) - 1, -1, -1):
        if parent[b] >= 0:
            carried[parent[b]] += carried[b]
    return np.array(carried)


def trunk_frequency(bones: Skeleton, nodes: Nodes) -> float:
    """490 d / H^2 Hz (d the trunk's diameter at breast height, H the tree's height, in
    metres), held within TRUNK_HZ."""
    height = max(float(np.max(bones.tail[:, 2])), 1e-3)
    trunk = np.flatnonzero(nodes.order[bones.node] == 0)
    breast = min(BREAST_HEIGHT, 0.1 * height)
    above = trunk[bones.head[trunk, 2] >= breast]
    at = above[np.argmin(bones.head[above, 2])] if len(above) else trunk[0]
    diameter = float(nodes.dimensions[bones.node[at], :2].sum())
    return min(max(490.0 * diameter / height**2, TRUNK_HZ[0]), TRUNK_HZ[1])


def layout_of(bones: Skeleton, nodes: Nodes, place, cross_wind: bool = True) -> Layout:
    """The branches, weights and frequencies of the layered wind on ``bones``, standing at
    ``place`` (world position of the tree's origin); ``cross_wind``: every other bone of a
    branch turns across the wind (else every bone along it)."""
    branches, branch_of_bone = np.unique(bones.branch, return_inverse=True)
    branch_of_bone = branch_of_bone.reshape(-1)
    length = np.maximum(np.linalg.norm(bones.tail - bones.head, axis=1), 1e-9)
    total = np.zeros(len(branches))
    np.add.at(total, branch_of_bone, length)
    # Python lists in the loops over bones: numpy's scalar indexing is 10x slower.
    parents = bones.parent.tolist()
    _, base = np.unique(branch_of_bone, return_index=True)      # each branch's first bone
    is_trunk = nodes.order[bones.node[base]] == 0
    # The trunk, forks and all, bends as one: its share per bone is the bone's length over
    # the longest trunk path, so no fork doubles the trunk's turn.
    on_trunk = is_trunk[branch_of_bone]
    trunk_list = on_trunk.tolist()
    reach_list = length.tolist()
    for b, parent in enumerate(parents):
        if parent >= 0 and trunk_list[b]:
            reach_list[b] += reach_list[parent]
    reach = np.array(reach_list)
    weight = np.where(on_trunk, length / float(reach[on_trunk].max()),
                      length / total[branch_of_bone])
    has_child = np.zeros(len(bones), bool)
    has_child[bones.parent[bones.parent >= 0]] = True
    # Cross-wind: one angle curve a bone turns it about one axis, so every other bone of a
    # branch (counted from its base; the trunk's from the root, forks and all) turns about
    # the cross-wind axis instead, and the branch's tip traces an ellipse. Chain ends stay
    # along the wind (they carry the twig layer). Each set takes the whole branch's turn of
    # its kind, shared by length, so the branch bends as far along the wind as before.
    group = np.where(on_trunk, len(branches), branch_of_bone)
    group_list = group.tolist()
    step = [0] * len(parents)
    for b, parent in enumerate(parents):
        if parent >= 0 and group_list[parent] == group_list[b]:
            step[b] = step[parent] + 1
    cross = (np.array(step, np.int64) % 2 == 1) & has_child & cross_wind
    whole = np.zeros(len(branches) + 1)
    along_sum = np.zeros(len(branches) + 1)
    cross_sum = np.zeros(len(branches) + 1)
    np.add.at(whole, group, weight)
    np.add.at(along_sum, group, np.where(cross, 0.0, weight))
    np.add.at(cross_sum, group, np.where(cross, weight, 0.0))
    cross_weight = np.where(cross, weight * whole[group]
                            / np.where(cross_sum[group] > 0, cross_sum[group], 1.0), 0.0)
    weight = np.where(cross, 0.0, weight * whole[group] / along_sum[group])
    # The middle of a bone, not its head: sibling branches start at one point.
    world = (np.asarray(bones.head, np.float64) + bones.tail) / 2.0 + np.asarray(place,
                                                                              np.float64)
    branch_key = position_keys(world[base])
    # One trunk signal a tree (from its root's position), shared by every fork of it.
    branch_key[is_trunk] = position_keys(np.asarray(place, np.float64)[None, :])[0]
    bone_key = position_keys(world)
    order = nodes.order[bones.node[base]]
    height = max(float(np.max(bones.tail[:, 2])), 1e-3)
    carried = carried_length(bones)
    f_trunk = trunk_frequency(bones, nodes)
    jitter = 1.0 + FREQUENCY_JITTER * (2.0 * unit_hash(branch_key, 1) - 1.0)
    ratio = np.clip(np.sqrt(height / np.maximum(carried[base], 1e-9)), *BRANCH_RATIO)
    frequency = np.where(is_trunk, f_trunk, f_trunk * ratio * jitter)
    twig = ~has_child & ~is_trunk[branch_of_bone]
    return Layout(branch_of_bone=branch_of_bone, weight=weight, cross=cross,
                  cross_weight=cross_weight, is_trunk=is_trunk,
                  frequency=frequency, branch_key=branch_key, order=order, twig=twig,
                  bone_key=bone_key, trunk_hz=f_trunk)


# --- Time ----------------------------------------------------------------------------------

def key_count(loop: float) -> int:
    """Keys over one loop, the closing key not counted: KEYS_PER_CYCLE at BONE_TOP_HZ, at
    most MAX_KEYS."""
    return max(8, min(MAX_KEYS, int(math.ceil(loop * BONE_TOP_HZ * KEYS_PER_CYCLE))))


def top_bin(loop: float, keys: int) -> int:
    """The highest bin k (frequency k / loop) keyed: BONE_TOP_HZ, or lower when the loop is
    keyed more sparsely than KEYS_PER_CYCLE there."""
    return max(1, int(math.floor(min(BONE_TOP_HZ * loop, keys / KEYS_PER_CYCLE))))


def trig_tables(keys: int):
    """cos and sin of 2 pi j / keys for j = 0 .. keys - 1, with libm: bin k at key j is
    entry k j mod keys."""
    turn = [2.0 * math.pi * j / keys for j in range(keys)]
    return (np.array([math.cos(x) for x in turn]), np.array([math.sin(x) for x in turn]))


def gust_envelope(keys: int, crests: int, lag_share: float, top: int, loop: float = 1.0):
    """(keys,) the gust at each key, in [-1, 1] with mean 0 over the loop, arriving
    ``lag_share`` of the loop late, and (keys,) its rate per second (the loop ``loop``
    seconds long): ``crests`` gusts a loop, each a fast rise and a slow fall - the first
    GUST_HARMONICS terms of a sawtooth's series (sum of sin(2 pi n u) / n),
    Lanczos-smoothed so it does not ring, none above bin ``top``."""
    terms = [n for n in range(1, GUST_HARMONICS + 1) if n * crests <= top]
    width = math.pi / (GUST_HARMONICS + 1)
    sigma = {n: math.sin(width * n) / (width * n) for n in terms}
    values, rates = [], []
    for j in range(keys):
        u = (j / keys - lag_share) * crests
        values.append(math.fsum(sigma[n] * math.sin(2.0 * math.pi * n * u) / n for n in terms))
        rates.append(math.fsum(sigma[n] * math.cos(2.0 * math.pi * n * u) for n in terms)
                     * (2.0 * math.pi * crests / loop))
    peak = max(abs(v) for v in values) or 1.0
    return np.array(values) / peak, np.array(rates) / peak


# --- Sway ----------------------------------------------------------------------------------

def bin_amplitudes(frequencies, zetas, floors, loop: float, top: int) -> np.ndarray:
    """(n, top) per sway and bin k = 1 .. top the amplitude of a unit-RMS sway at
    ``frequencies`` (n,) with damping ratios ``zetas``: the power of a damped oscillator
    driven by a f^(-5/3) spectrum, none below HIGH_PASS of the frequency or below
    ``floors`` Hz. Elementwise arithmetic, libm's pow per bin, fsum per row: the same
    everywhere."""
    f = np.asarray(frequencies, np.float64)[:, None]
    zeta = np.asarray(zetas, np.float64)[:, None]
    bins = np.arange(1, top + 1, dtype=np.float64)[None, :] / loop
    r = bins / f
    empty = (r < HIGH_PASS) | (bins < np.asarray(floors, np.float64)[:, None])
    r = np.where(empty, 1.0, r)
    # r^(-5/3) = (k / loop)^(-5/3) f^(5/3): libm's pow once a bin and once a row.
    per_bin = np.array([math.pow(x, SPECTRUM_SLOPE) for x in bins[0].tolist()])
    per_row = np.array([math.pow(x, -SPECTRUM_SLOPE) for x in f[:, 0].tolist()])
    slope = per_row[:, None] * per_bin[None, :]
    detune = 1.0 - r * r
    damp = 2.0 * zeta * r
    power = np.where(empty, 0.0, slope / (detune * detune + damp * damp))
    total = np.array([math.fsum(row) for row in power.tolist()])
    # A band that lies above what the keys carry stays silent.
    scale = np.where(total > 0.0, 2.0 / np.where(total > 0.0, total, 1.0), 0.0)
    return np.sqrt(power * scale[:, None])


def exact_matmul(a: np.ndarray, t: np.ndarray, product=np.matmul) -> np.ndarray:
    """``a`` (n, m) @ ``t`` (m, K), ``t``'s entries within [-1, 1], to about 1e-14 of each
    row's size and the same bits from every BLAS: a matrix product sums in whatever order
    and with whatever fused multiply-adds its build likes, which only matters when a sum
    rounds. So each row of ``a`` is scaled by a power of two (exact) to entries below
    2^-L (2^L >= m, so every partial sum stays below 1), both factors are split into a
    high part on a grid of 2^-b (of their scale) and a low part on a grid of 2^-2b, with 2b
    + L <= 53: every product and partial sum of hi @ hi, hi @ lo and lo @ hi is then a
    float64 exactly, whatever the order. The three are added elementwise, in a fixed order
    (lo @ lo, below 2^-2b, is dropped). ``product``: the matrix product used (a test
    swaps in other summation orders)."""
    n, m = a.shape
    if n == 0 or m == 0:
        return np.zeros((n, t.shape[1]))
    bits = max(1, (m - 1).bit_length())                  # 2^bits >= m
    grid = (53 - bits) // 2
    peak = np.abs(a).max(axis=1)
    exponent = np.frexp(peak)[1].astype(np.int64) + bits     # exact, as math.frexp
    # Multiplying by a power of two is exact (and far quicker than np.ldexp).
    down = np.ldexp(1.0, -exponent)[:, None]
    a = a * down                                         # |a| < 2^-bits

    def split(x, top):
        """x = hi + lo + (below 2^-(top + grid)), hi on 2^-top, lo on 2^-(top + grid)."""
        up, fine = 2.0 ** top, 2.0 ** (top + grid)
        hi = np.round(x * up) / up
        lo = np.round((x - hi) * fine) / fine
        return hi, lo

    a_hi, a_lo = split(a, grid + bits)
    t_hi, t_lo = split(np.asarray(t, np.float64), grid)
    out = product(a_hi, t_hi) + (product(a_hi, t_lo) + product(a_lo, t_hi))
    return out / down


def sway_signals(amplitudes: np.ndarray, keys_hash, salt: int, loop: float, keys: int,
                 tables):
    """(n, keys) unit-RMS looping sways with bin amplitudes ``amplitudes`` (n, top), phases
    drawn from ``keys_hash`` (n,) uint64 and ``salt``, and (n, keys) their rates per second:
    sum over bins of a_k cos(2 pi k j / keys + phi_k) = c_k cos_kj - s_k sin_kj, with c_k =
    a_k cos phi_k and s_k = a_k sin phi_k, and its derivative -w_k (c_k sin_kj + s_k cos_kj):
    two matrix products over the bins that carry any sway, made exact (exact_matmul)."""
    n = amplitudes.shape[0]
    if n == 0:
        return np.zeros((n, keys)), np.zeros((n, keys))
    cos_table, sin_table = tables
    keys_hash = np.asarray(keys_hash, np.uint64)
    used = np.flatnonzero(amplitudes.any(axis=0)) + 1          # the bins k that sway
    salts = np.uint64(salt * 1000003) + used.astype(np.uint64)
    with np.errstate(over="ignore"):
        h = _mix(keys_hash[:, None] ^ _mix(salts)[None, :])        # (n, bins)
    phase = (h >> np.uint64(11)).astype(np.float64) / float(1 << 53) * (2.0 * math.pi)
    cos_phase, sin_phase = exact_cos_sin(phase)
    amps = amplitudes[:, used - 1]
    c, s = cos_phase * amps, sin_phase * amps
    idx = (used[:, None] * np.arange(keys)[None, :]) % keys
    cos_kj, sin_kj = cos_table[idx], sin_table[idx]               # (bins, keys)
    w = (2.0 * math.pi / loop) * used.astype(np.float64)
    value = exact_matmul(np.concatenate([c, s], axis=1),
                         np.concatenate([cos_kj, -sin_kj], axis=0))
    rate = exact_matmul(np.concatenate([c * w, s * w], axis=1),
                        np.concatenate([-sin_kj, -cos_kj], axis=0))
    return value, rate


@dataclass(frozen=True)
class Wind:
    """One layered clip's wind: speed (m/s), gustiness, loop length (s)."""

    speed: float
    gustiness: float
    loop: float


def layer_angles(layout: Layout, p: TreeGrowthProperties, wind: Wind, place):
    """(B, keys + 1) local angles in degrees over one loop (the last key is the first), each
    bone's about its own axis (up x wind, or the cross-wind axis on ``layout.cross``), and
    (B, keys + 1) their rates in degrees per second."""
    keys = key_count(wind.loop)
    top = top_bin(wind.loop, keys)
    tables = trig_tables(keys)
    ratio = wind.speed / REFERENCE_SPEED
    lean = p.wind_lean * math.pow(ratio, p.wind_drag_exponent)

    def sway(layer):
        share, exponent = SWAY[layer]
        return p.wind_lean * share * math.pow(ratio, exponent)

    zetas = np.where(layout.is_trunk, DAMPING["trunk"], DAMPING["branch"])
    floors = np.where(layout.is_trunk, 0.0, TRUNK_BAND * layout.trunk_hz)
    amps = bin_amplitudes(layout.frequency, zetas, floors, wind.loop, top)
    branch_sway, branch_rate = sway_signals(amps, layout.branch_key, 2, wind.loop, keys,
                                            tables)
    falloff = np.array([math.pow(ORDER_FALLOFF, max(int(o) - 1, 0))
                        for o in layout.order.tolist()])
    amplitude = np.where(layout.is_trunk, sway("trunk"), sway("branch") * falloff)
    branch_lean = np.where(layout.is_trunk, lean, lean * BRANCH_LEAN)
    # The gust arrives when it has travelled from the origin along the wind to the tree
    # (plain floats: a BLAS dot product may round differently from build to build).
    direction = [float(c) for c in p.wind_direction]
    along = (math.fsum(float(x) * d for x, d in zip(place, direction))
             / math.sqrt(math.fsum(d * d for d in direction)))
    lag_share = along / max(wind.speed, 1e-6) / wind.loop
    gust, gust_rate = gust_envelope(keys, p.wind_gusts, lag_share, top, wind.loop)
    gust, gust_rate = wind.gustiness * gust, wind.gustiness * gust_rate
    # The gust surges the lean (the trees bow as it passes); the sway keeps its size, so its
    # bands stay where the frequencies put them.
    turn = (branch_lean[:, None] * (1.0 + gust)[None, :]
            + amplitude[:, None] * branch_sway)
    turn_rate = branch_lean[:, None] * gust_rate[None, :] + amplitude[:, None] * branch_rate
    weight = layout.weight[:, None]
    angles = weight * turn[layout.branch_of_bone]
    rates = weight * turn_rate[layout.branch_of_bone]
    cross = np.flatnonzero(layout.cross)
    if len(cross) and p.wind_cross > 0.0:
        # Across the wind: the same spectrum on a sway of its own (another salt: out of step
        # with the along-wind sway), no lean and no gust (both push along the wind).
        # Only the branches that have cross bones (short ones have none).
        rows, branch_of = np.unique(layout.branch_of_bone[cross], return_inverse=True)
        cross_sway, cross_rate = sway_signals(amps[rows], layout.branch_key[rows], 4,
                                              wind.loop, keys, tables)
        size = (p.wind_cross * amplitude[rows])[:, None]
        share = layout.cross_weight[cross][:, None]
        angles[cross] = share * (size * cross_sway)[branch_of.reshape(-1)]
        rates[cross] = share * (size * cross_rate)[branch_of.reshape(-1)]
    twigs = np.flatnonzero(layout.twig)
    if len(twigs):
        # Every twig has the same spectrum: one row of amplitudes, repeated.
        twig_amps = np.repeat(bin_amplitudes([TWIG_HZ], [DAMPING["twig"]],
                                             [TRUNK_BAND * layout.trunk_hz], wind.loop, top),
                              len(twigs), axis=0)
        twig_sway, twig_rate = sway_signals(twig_amps, layout.bone_key[twigs], 3, wind.loop,
                                            keys, tables)
        angles[twigs] += sway("twig") * twig_sway
        rates[twigs] += sway("twig") * twig_rate
    return (np.concatenate([angles, angles[:, :1]], axis=1),
            np.concatenate([rates, rates[:, :1]], axis=1))


_STEPS = 4096                    # the table of exact_cos_sin: 2 pi / 4096 apart
_TABLE = np.array([(math.cos(2.0 * math.pi * k / _STEPS), math.sin(2.0 * math.pi * k / _STEPS))
                   for k in range(_STEPS)])


def exact_cos_sin(x: np.ndarray):
    """cos and sin of ``x`` (radians) the same on every numpy build: x = k h + r with h a
    4096th of a turn, the table's libm values at k h turned by r through its Taylor series
    (|r| <= h / 2 < 8e-4, so four terms are exact to well below a float's last bit), in
    elementwise arithmetic only. numpy's own sin and cos are vectorised differently by
    different builds; libm per element takes seconds on a 4,000-bone tree."""
    x = np.asarray(x, np.float64)
    h = 2.0 * math.pi / _STEPS
    k = np.round(x / h)
    r = x - k * h
    r2 = r * r
    cos_r = 1.0 - r2 / 2.0 + r2 * r2 / 24.0 - r2 * r2 * r2 / 720.0
    sin_r = r * (1.0 - r2 / 6.0 + r2 * r2 / 120.0 - r2 * r2 * r2 / 5040.0)
    row = _TABLE[k.astype(np.int64) % _STEPS]
    c, s = row[..., 0], row[..., 1]
    return c * cos_r - s * sin_r, s * cos_r + c * sin_r


def half_angle_cos_sin(angles_deg: np.ndarray):
    """cos and sin of half of each angle (degrees)."""
    return exact_cos_sin(angles_deg * (math.pi / 360.0))


def cross_axis(axis: np.ndarray) -> np.ndarray:
    """The cross-wind sway's axis in tree space: horizontal, downwind (``axis`` x up, with
    ``axis`` = up x wind). Turning about it tips the up axis across the wind."""
    a = np.asarray(axis, np.float64)
    c = np.array([a[1], -a[0], 0.0])        # a x (0, 0, 1), without a BLAS call
    return c / math.sqrt(float(c[0] * c[0] + c[1] * c[1]))


def build_layered_wind(bones: Skeleton, nodes: Nodes, p: TreeGrowthProperties, name: str,
                       wind: Wind, axis: np.ndarray, local_axis: np.ndarray,
                       place=(0.0, 0.0, 0.0), cross_local_axis: np.ndarray | None = None
                       ) -> WindKeys:
    """The keys of one layered wind clip on ``bones``, the tree standing at ``place``:
    ``local_axis`` (B, 3) up x wind and ``cross_local_axis`` (B, 3) the cross-wind axis, in
    each bone's rest space."""
    layout = layout_of(bones, nodes, place, p.wind_cross > 0.0)
    angles, rates = layer_angles(layout, p, wind, place)
    axes = local_axis
    if cross_local_axis is not None:
        axes = np.where(layout.cross[:, None], cross_local_axis, local_axis)
    cos, sin = half_angle_cos_sin(angles)
    quats = np.empty(cos.shape + (4,))
    quats[..., 0] = cos
    quats[..., 1:] = axes[:, None, :] * sin[..., None]
    keys = angles.shape[1]
    times = np.arange(keys) / (keys - 1) * wind.loop
    return WindKeys(times=times, quaternions=quats, period=wind.loop, axis=axis, name=name,
                    local_axes=axes, rates=rates * (math.pi / 180.0))
