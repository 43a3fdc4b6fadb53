"""The normal and roughness maps: made from the same relief as the colour, unit normals in
the OpenGL (glTF) convention, mostly facing out, their slopes the relief's gradient."""

import numpy as np
import pytest

from treegen_addon.core import textures
from treegen_addon.core.textures import normals
from treegen_addon.core.textures.raster import _Card, _fitted_leaf, _ovate

BARKS = sorted(textures.BARK_KINDS)
LEAVES = sorted(textures.LEAF_KINDS)


def _raw(image):
    """The normals an encoded map stores, not renormalised."""
    return 2.0 * np.asarray(image[..., :3], dtype=np.float64) - 1.0


def _tilt_deg(n):
    return np.degrees(np.arccos(np.clip(n[..., 2], -1.0, 1.0)))


# --- the convention ------------------------------------------------------------------------


def test_normals_follow_opengl_convention():
    """A bump in the middle of the image: its right side faces +X (red up), its upper side
    (higher rows, v up) faces +Y (green up), as glTF and Blender's Normal Map node read."""
    u, v = np.meshgrid((np.arange(64) + 0.5) / 64, (np.arange(64) + 0.5) / 64)
    bump = np.exp(-((u - 0.5) ** 2 + (v - 0.5) ** 2) / 0.02)
    img = normals.encode(normals.normals_from_height(bump, 0.05, periodic=False))
    right, above = img[32, 40], img[40, 32]
    assert right[0] > 0.55 and abs(right[1] - 0.5) < 0.02
    assert above[1] > 0.55 and abs(above[0] - 0.5) < 0.02


# --- bark ------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def barks():
    return {kind: textures.bark_surface(128, seed=2, kind=kind) for kind in BARKS}


@pytest.mark.parametrize("kind", BARKS)
def test_bark_surface_colour_is_bark_texture(barks, kind):
    assert np.array_equal(barks[kind].color, textures.bark_texture(128, 2, kind))


@pytest.mark.parametrize("kind", BARKS)
def test_bark_normals_unit_and_mostly_out(barks, kind):
    s = barks[kind]
    assert s.normal.shape == (128, 128, 4) and s.normal.dtype == np.float32
    n = _raw(s.normal)
    assert np.allclose(np.linalg.norm(n, axis=-1), 1.0, atol=1e-5)
    assert (n[..., 2] > 0.2).all()
    tilt = _tilt_deg(n)
    assert np.median(tilt) < 20.0
    assert tilt.mean() > 0.5          # not flat: the relief shows


@pytest.mark.parametrize("kind", BARKS)
def test_bark_slopes_are_the_height_gradient(barks, kind):
    s = barks[kind]
    n = _raw(s.normal)
    h = s.height.astype(np.float64)
    size = h.shape[0]
    # Periodic central differences, u along columns and v along rows (rows bottom first).
    du = s.depth * (np.roll(h, -1, 1) - np.roll(h, 1, 1)) * size / 2
    dv = s.depth * (np.roll(h, -1, 0) - np.roll(h, 1, 0)) * size / 2
    assert np.allclose(-n[..., 0] / n[..., 2], du, atol=2e-4)
    assert np.allclose(-n[..., 1] / n[..., 2], dv, atol=2e-4)
    assert s.depth == textures.BARK_DEPTH[kind]


@pytest.mark.parametrize("kind", BARKS)
def test_bark_normals_tile(barks, kind):
    """The last row (column) of normals continues into the first like neighbours do: within
    1.6 times the mean step, or, for barks whose marks are a pixel or two at this size (the
    kinds that span the tree's height, with many cells along V), within the 95th percentile
    of the neighbouring rows' steps, as the colour's seam test allows."""
    n = _raw(barks[kind].normal)
    for axis in (0, 1):
        pairs = np.abs(np.diff(n, axis=axis)).mean(axis=(1 - axis, 2))
        seam = np.abs(np.take(n, -1, axis) - np.take(n, 0, axis)).mean()
        assert seam < max(1.6 * pairs.mean(), np.percentile(pairs, 95)), axis


@pytest.mark.parametrize("kind", BARKS)
def test_bark_roughness_in_range_and_varies(barks, kind):
    r = barks[kind].roughness
    assert r.shape == (128, 128) and r.dtype == np.float32
    assert r.min() >= 0.4 and r.max() <= 1.0   # bark is never glossy
    assert r.std() > 0.015


def test_furrows_are_rougher_than_crests(barks):
    s = barks["furrowed"]
    low = s.height < np.percentile(s.height, 20)
    high = s.height > np.percentile(s.height, 80)
    assert s.roughness[low].mean() > s.roughness[high].mean() + 0.08


def test_bark_surface_names_a_bad_kind():
    with pytest.raises(ValueError, match="bark kind 'cork'"):
        textures.bark_surface(32, kind="cork")


# --- leaves ----------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def cards():
    return {kind: textures.leaf_surface(kind, 256, seed=1) for kind in LEAVES}


@pytest.mark.parametrize("kind", LEAVES)
def test_leaf_surface_colour_is_leaf_texture(cards, kind):
    assert np.array_equal(cards[kind].color, textures.leaf_texture(kind, 256, 1))


@pytest.mark.parametrize("kind", LEAVES)
def test_leaf_normals_unit_flat_outside_mostly_out(cards, kind):
    s = cards[kind]
    n = _raw(s.normal)
    assert np.allclose(np.linalg.norm(n, axis=-1), 1.0, atol=1e-5)
    clear = s.color[..., 3] == 0.0
    assert clear.any()
    assert np.allclose(n[clear], [0.0, 0.0, 1.0], atol=1e-6)
    assert (s.height[clear] == 0.0).all()
    opaque = s.color[..., 3] > 160 / 255
    tilt = _tilt_deg(n[opaque])
    assert (n[opaque][:, 2] > 0.0).all()
    assert np.median(tilt) < 35.0


@pytest.mark.parametrize("kind", ["broad", "oval", "strap", "palm"])
def test_leaf_blades_have_relief(cards, kind):
    s = cards[kind]
    opaque = s.color[..., 3] > 160 / 255
    assert _tilt_deg(_raw(s.normal)[opaque]).mean() > 5.0


@pytest.mark.parametrize("kind", ["broad", "oval", "strap", "palm", "blossom"])
def test_leaf_slopes_are_the_height_gradient(cards, kind):
    """Inside the shapes (full cover in a 3x3 neighbourhood) the normals are the relief's
    gradient, except where one shape's edge lies over another (palm leaflets overlap
    most: a fifth of their inner pixels)."""
    s = cards[kind]
    n = _raw(s.normal)
    h = s.height.astype(np.float64)
    size = h.shape[0]
    dv, du = np.gradient(h)
    full = s.color[..., 3] >= 1.0
    inner = full.copy()
    for axis in (0, 1):
        for shift in (-1, 1):
            inner &= np.roll(full, shift, axis)
    inner[[0, -1], :] = inner[:, [0, -1]] = False
    err = np.hypot(-n[..., 0] / n[..., 2] - du * size, -n[..., 1] / n[..., 2] - dv * size)
    assert inner.sum() > 2000
    assert np.mean(err[inner] < 0.02) > 0.75


def test_a_leaf_domes_about_its_midrib():
    """One upright leaf: the blade right of the midrib faces right (+X), left faces left;
    the midrib itself is a groove."""
    card = _Card(256)
    leaf = _fitted_leaf((0.5, 0.1), (0.0, 1.0), 0.7, 0.35, _ovate, bend=0.0,
                        tint=np.zeros(3))
    card.leaf(leaf, np.array([0.2, 0.4, 0.1]), np.array([0.3, 0.5, 0.1]))
    rgba, height, n = card.finish()
    full = rgba[..., 3] >= 1.0
    inner = full & np.roll(full, 1, 0) & np.roll(full, -1, 0) & np.roll(full, 1, 1) \
        & np.roll(full, -1, 1)
    dv, du = np.gradient(height.astype(np.float64))
    assert np.allclose(-n[..., 0][inner] / n[..., 2][inner], 256 * du[inner], rtol=1e-3, atol=1e-3)
    assert np.allclose(-n[..., 1][inner] / n[..., 2][inner], 256 * dv[inner], rtol=1e-3, atol=1e-3)
    row = int(0.4 * 256)
    right, left = n[row, int(0.62 * 256)], n[row, int(0.38 * 256)]
    assert right[0] > 0.1 and left[0] < -0.1
    mid = height[row, 126:131]
    assert height[row, 132:136].max() > mid.min()   # sunk midrib


def test_leaf_surface_names_bad_input():
    with pytest.raises(ValueError, match="leaf kind 'fern'"):
        textures.leaf_surface("fern", 32)
    with pytest.raises(ValueError, match="leaf tint 'winter'"):
        textures.leaf_surface("broad", 32, tint="winter")
