"""Measuring a baked wind clip from its keys alone (issue 31; docs/wind.md): angles about each
bone's sway axis, world angles down the chains, spectra over the loop, band-passed signals,
rank correlation. Nothing here calls the layered wind's code: the keys are read as an
exporter would, and the tree's sizes from the bones and nodes.

Every bone turns about up x wind (in its rest space), or in the layered wind's cross-wind
sway about the horizontal downwind axis, and a rotation about an axis leaves that axis where
it is, so a bone's world angle about either is the sum of its own and its ancestors' (to
first order when the rig turns about both).
"""

from __future__ import annotations

import numpy as np

UP = np.array([0.0, 0.0, 1.0])


def _rest_axes(bones, axis) -> np.ndarray:
    local = np.einsum("bji,j->bi", bones.matrix[:, :3, :3], axis)
    return local / np.linalg.norm(local, axis=1, keepdims=True)


def axis_angles(clip, bones, wind_direction):
    """(B, K) radians twice: each bone's key rotations about its rest-space sway axis (up x
    wind) and about its rest-space cross-wind axis (horizontal downwind: turning about it
    tips a bone across the wind), the closing key dropped, so K keys span the loop once,
    evenly. Every bone turns about one of the two (the other angle is 0)."""
    wind = np.asarray(wind_direction, float)
    axis = np.cross(UP, wind)
    axis /= np.linalg.norm(axis)
    across = wind - (wind @ UP) * UP
    across /= np.linalg.norm(across)
    q = clip.quaternions
    out = []
    for a in (_rest_axes(bones, axis), _rest_axes(bones, across)):
        along = np.einsum("bkj,bj->bk", q[..., 1:], a)
        out.append((along, np.unwrap(2.0 * np.arctan2(along, q[..., 0]), axis=1)[:, :-1]))
    (va, along), (vc, cross) = out
    off = np.minimum(np.abs(va).max(axis=1), np.abs(vc).max(axis=1))
    assert float(off.max()) < 1e-9, "a bone turns about both axes, or another one"
    return along, cross


def local_angles(clip, bones, wind_direction) -> np.ndarray:
    """(B, K) radians: each bone's key rotations about its rest-space sway axis (up x wind);
    0 on a bone that turns across the wind."""
    return axis_angles(clip, bones, wind_direction)[0]


def own_angles(clip, bones, wind_direction) -> np.ndarray:
    """(B, K) radians: each bone's key rotations about its own axis, along or across."""
    along, cross = axis_angles(clip, bones, wind_direction)
    return along + cross


def world_angles(local: np.ndarray, parent: np.ndarray) -> np.ndarray:
    """(B, K) each bone's angle plus its ancestors' (parents precede their children): exact
    about one axis, and to first order in the angles (a few degrees here) for the along- and
    cross-wind angles of a rig that turns about both."""
    world = np.array(local, copy=True)
    for b in range(len(parent)):
        if parent[b] >= 0:
            world[b] += world[parent[b]]
    return world


def frequencies(keys: int, loop: float) -> np.ndarray:
    return np.fft.rfftfreq(keys, loop / keys)


def power(signal: np.ndarray, loop: float):
    """(frequencies, power per bin) of a signal sampled evenly over one loop, mean removed."""
    s = np.asarray(signal, float)
    spectrum = np.fft.rfft(s - s.mean(axis=-1, keepdims=True), axis=-1)
    return frequencies(s.shape[-1], loop), np.abs(spectrum) ** 2


def band(signal: np.ndarray, loop: float, lo: float, hi: float) -> np.ndarray:
    """The part of a looping signal between lo and hi Hz (bins outside zeroed)."""
    s = np.asarray(signal, float)
    spectrum = np.fft.rfft(s, axis=-1)
    f = frequencies(s.shape[-1], loop)
    spectrum[..., (f < lo) | (f > hi)] = 0.0
    return np.fft.irfft(spectrum, n=s.shape[-1], axis=-1)


def pearson(a: np.ndarray, b: np.ndarray) -> float:
    a = a - a.mean()
    b = b - b.mean()
    return float(a @ b / np.sqrt((a @ a) * (b @ b)))


def spearman(a, b) -> float:
    def ranks(x):
        x = np.asarray(x, float)
        order = np.argsort(x, kind="stable")
        r = np.empty(len(x))
        r[order] = np.arange(len(x))
        for value in np.unique(x):          # ties share their mean rank
            tie = x == value
            r[tie] = r[tie].mean()
        return r
    return pearson(ranks(a), ranks(b))


def carried_length(bones) -> np.ndarray:
    """(B,) the length of each bone plus every bone it carries."""
    carried = np.linalg.norm(bones.tail - bones.head, axis=1)
    for b in range(len(bones) - 1, -1, -1):
        if bones.parent[b] >= 0:
            carried[bones.parent[b]] += carried[b]
    return carried


def trunk_frequency(model) -> float:
    """The layered wind's trunk frequency as docs/wind.md states it: 490 d / H^2 Hz, d the
    trunk's diameter at breast height (1.3 m, or a tenth of the height), within 0.15-0.6."""
    bones, nodes = model.bones, model.nodes
    height = float(bones.tail[:, 2].max())
    trunk = np.flatnonzero(nodes.order[bones.node] == 0)
    breast = min(1.3, 0.1 * height)
    above = trunk[bones.head[trunk, 2] >= breast]
    at = above[np.argmin(bones.head[above, 2])]
    d = float(nodes.dimensions[bones.node[at], :2].sum())
    return float(np.clip(490.0 * d / height**2, 0.15, 0.6))


def trunk_top(model) -> int:
    """The highest bone of the trunk (order 0)."""
    trunk = np.flatnonzero(model.nodes.order[model.bones.node] == 0)
    return int(trunk[np.argmax(model.bones.tail[trunk, 2])])


def twig_tips(model) -> np.ndarray:
    """Bones that carry no other bone, on branches (not the trunk)."""
    bones = model.bones
    has_child = np.zeros(len(bones), bool)
    has_child[bones.parent[bones.parent >= 0]] = True
    return np.flatnonzero(~has_child & (model.nodes.order[bones.node] > 0))


def branch_turns(local: np.ndarray, bones) -> dict:
    """Per branch index, its own motion: the summed local angles of its bones (its tip's turn
    against its base, the parent's motion removed)."""
    out = {}
    for b in np.unique(bones.branch):
        out[int(b)] = local[bones.branch == b].sum(axis=0)
    return out


def branch_parent_bone(bones) -> dict:
    """Per branch index, the bone its first bone hangs from (-1 for a trunk)."""
    out = {}
    for i in range(len(bones)):
        b = int(bones.branch[i])
        if b not in out:
            out[b] = int(bones.parent[i])
    return out
