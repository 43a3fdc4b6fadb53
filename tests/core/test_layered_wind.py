"""The layered wind (issue 31, docs/wind.md), measured on its baked keys: the loop closes,
a twig tip moves in three bands, a bone's frequency falls with the length it carries,
siblings are out of step and twigs in step with the trunk, the lean grows as U^1..1.5, a
storm moves branches more than twigs, a gust crosses a row of trees at the wind speed, the
sway crosses the wind too (ellipses), and the keys' slopes make the cubic between them
follow the sway.
The test tree is the issue's: the oak, seed 2. tests/helpers/wind_measure.py reads the keys
as an exporter would; nothing here calls the model's own code."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from tests.helpers import wind_measure as wm
from treegen_addon.core import TreeGrowthProperties, build_tree
from treegen_addon.core.grove import build_grove
from treegen_addon.formats import presets

FPS = 24.0


@pytest.fixture(scope="module")
def oak():
    p = dataclasses.replace(presets.load_preset("oak"), seed=2, wind_model="layered",
                            animation_clips="calm,breeze,storm")
    return build_tree(p)


def angles(model, name):
    clip = next(c for c in model.clips if c.name == name)
    local = wm.local_angles(clip, model.bones, model.params.wind_direction)
    return local, wm.world_angles(local, model.bones.parent), clip.period


def test_every_clip_loops_with_value_and_slope_continuous(oak):
    """The last key is the first, and the keys repeated loop after loop are band-limited:
    nothing above 4 Hz in their spectrum (along the wind or across it), which a jump in
    value or slope at the seam would spread up to the 6 Hz Nyquist limit of the keys. The
    budget stated in docs/wind.md: 12 keys a second a bone, and one more to close the loop
    (three per cycle at 4 Hz, a key every other frame at 24 fps); faster flutter is shader
    data."""
    for clip in oak.clips:
        q = clip.quaternions
        assert np.array_equal(q[:, 0], q[:, -1]), clip.name
        assert np.array_equal(clip.rates[:, 0], clip.rates[:, -1]), clip.name
        assert clip.times[0] == 0.0 and clip.times[-1] == pytest.approx(clip.period)
        keys = q.shape[1] - 1
        assert keys == math.ceil(clip.period * 12 - 1e-9), clip.name
        own = wm.own_angles(clip, oak.bones, oak.params.wind_direction)
        f, power = wm.power(own, clip.period)
        assert power[:, f > 4.0 + 1e-9].sum() <= 1e-20 * power.sum(), clip.name


def test_each_key_carries_the_sways_exact_slope_and_the_cubic_follows_it(oak):
    """The keys' rates (the Bezier handles' slopes) are the derivative of the band-limited
    signal the keys sample (its spectral derivative), and the cubic through two keys with
    those slopes - what Blender and glTF's CUBICSPLINE play between them - passes within
    3% of the bone's RMS sway of that signal halfway between the keys, on every bone of
    every clip. Straight lines between the keys would miss it by about a quarter."""
    for clip in oak.clips:
        own = wm.own_angles(clip, oak.bones, oak.params.wind_direction)
        keys = own.shape[1]
        step = clip.period / keys
        spectrum = np.fft.rfft(own, axis=1)
        f = np.fft.rfftfreq(keys, step)
        slope = np.fft.irfft(spectrum * (2j * np.pi * f), n=keys, axis=1)
        rates = clip.rates[:, :-1]
        assert np.abs(slope - rates).max() < 1e-9 * np.abs(rates).max(), clip.name
        halfway = np.fft.irfft(spectrum, n=2 * keys, axis=1)[:, 1::2] * 2.0
        after, rate_after = np.roll(own, -1, axis=1), np.roll(rates, -1, axis=1)
        cubic = (own + after) / 2.0 + step * (rates - rate_after) / 8.0
        rms = np.sqrt(np.mean((own - own.mean(axis=1, keepdims=True)) ** 2, axis=1))
        moving = rms > 0.0
        miss = np.sqrt(np.mean((cubic - halfway) ** 2, axis=1))[moving] / rms[moving]
        assert miss.max() < 0.03, (clip.name, miss.max())
        straight = np.sqrt(np.mean(((own + after) / 2.0 - halfway) ** 2, axis=1))
        assert np.median(straight[moving] / rms[moving]) > 0.1, clip.name


def test_twig_tips_move_in_three_bands(oak):
    """Trunk band 0.5-1.5 f_T, branches 1.5-4.5 f_T, twigs above: each at least 10% of a
    twig tip's rotation energy, on every twig tip."""
    _, world, loop = angles(oak, "breeze")
    f_t = wm.trunk_frequency(oak)
    tips = wm.twig_tips(oak)
    assert len(tips) > 50
    f, power = wm.power(world[tips], loop)
    total = power.sum(axis=1)
    shares = [power[:, (f >= lo) & (f <= hi)].sum(axis=1) / total
              for lo, hi in ((0.5 * f_t, 1.5 * f_t), (1.5 * f_t + 1e-9, 4.5 * f_t),
                             (4.5 * f_t + 1e-9, 12.0))]
    assert (np.min(shares, axis=0) >= 0.10).all(), np.median(shares, axis=1)


def test_each_band_is_broadband_not_one_tone(oak):
    """No single spectral line holds more than half of a band's energy at a twig tip."""
    _, world, loop = angles(oak, "breeze")
    f_t = wm.trunk_frequency(oak)
    f, power = wm.power(world[wm.twig_tips(oak)], loop)
    for lo, hi in ((0.5 * f_t, 1.5 * f_t), (1.5 * f_t + 1e-9, 4.5 * f_t), (4.5 * f_t, 12.0)):
        inside = power[:, (f >= lo) & (f <= hi)]
        assert np.median(inside.max(axis=1) / inside.sum(axis=1)) < 0.5, (lo, hi)


def test_dominant_frequency_falls_with_the_length_a_bone_carries(oak):
    clip = next(c for c in oak.clips if c.name == "breeze")
    own = wm.own_angles(clip, oak.bones, oak.params.wind_direction)
    f, power = wm.power(own, clip.period)
    dominant = f[np.argmax(power, axis=1)]
    rho = wm.spearman(dominant, wm.carried_length(oak.bones))
    assert rho <= -0.6, rho


def test_siblings_out_of_step_once_their_parents_motion_is_removed(oak):
    local, _, loop = angles(oak, "breeze")
    turns = wm.branch_turns(local, oak.bones)
    siblings = {}
    for branch, parent in wm.branch_parent_bone(oak.bones).items():
        if parent >= 0:
            siblings.setdefault(parent, []).append(branch)
    r = [abs(wm.pearson(turns[a], turns[b]))
         for group in siblings.values() for i, a in enumerate(group) for b in group[i + 1:]]
    assert len(r) > 30
    assert np.median(r) < 0.5 and np.percentile(r, 90) < 0.5, (np.median(r), max(r))


def test_twigs_move_with_the_trunk_top_on_the_trunk_band(oak):
    _, world, loop = angles(oak, "breeze")
    f_t = wm.trunk_frequency(oak)
    top = wm.band(world[wm.trunk_top(oak)], loop, 0.0, 1.5 * f_t)
    r = [wm.pearson(wm.band(world[t], loop, 0.0, 1.5 * f_t), top) for t in wm.twig_tips(oak)]
    assert min(r) > 0.8, min(r)


def test_mean_pose_leans_downwind_growing_as_u_to_1_to_1_5(oak):
    p = oak.params
    lean = {name: angles(oak, name)[1].mean(axis=1) for name in ("calm", "breeze", "storm")}
    root = oak.bones.parent < 0
    for name, mean in lean.items():
        assert (mean[~root] > 0.0).all(), name     # every bone above the base, downwind
    ratio = lean["storm"].mean() / lean["breeze"].mean()
    speeds = p.storm_speed / p.wind_speed
    assert speeds ** 1.0 <= ratio <= speeds ** 1.5, (ratio, speeds)
    assert lean["breeze"].mean() > lean["calm"].mean()
    # The lean outgrows the sway: its ratio to the trunk top's RMS sway rises with the wind.
    top = wm.trunk_top(oak)
    ratios = [angles(oak, n)[1][top].mean() / angles(oak, n)[1][top].std()
              for n in ("calm", "breeze", "storm")]
    assert ratios[0] < ratios[1] < ratios[2], ratios


def test_a_storm_moves_the_branch_layer_more_than_the_twig_layer(oak):
    f_t = wm.trunk_frequency(oak)
    tips = wm.twig_tips(oak)

    def rms(name, lo, hi):
        _, world, loop = angles(oak, name)
        return np.sqrt(np.mean(wm.band(world[tips], loop, lo, hi) ** 2))

    branch = rms("storm", 1.5 * f_t, 4.5 * f_t) / rms("breeze", 1.5 * f_t, 4.5 * f_t)
    twig = rms("storm", 4.5 * f_t, 12.0) / rms("breeze", 4.5 * f_t, 12.0)
    assert branch > twig > 1.0, (branch, twig)


def test_wind_direction_turns_the_lean(oak):
    """Another wind direction: the same layered tree leans about that direction's axis."""
    p = dataclasses.replace(oak.params, wind_direction=(1.0, 0.0, 0.0),
                            animation_clips="breeze")
    turned = build_tree(p)
    local = wm.local_angles(turned.clips[0], turned.bones, (1.0, 0.0, 0.0))
    assert wm.world_angles(local, turned.bones.parent).mean() > 0.0


def cross_and_along(model, name):
    """(B, K) twice, radians: each bone's world angle across the wind and along it, means
    removed (the lean)."""
    clip = next(c for c in model.clips if c.name == name)
    along, cross = wm.axis_angles(clip, model.bones, model.params.wind_direction)
    world = [wm.world_angles(a, model.bones.parent) for a in (cross, along)]
    return [w - w.mean(axis=1, keepdims=True) for w in world]


def test_twig_tips_and_the_trunk_trace_ellipses_across_the_wind(oak):
    """Cross-wind sway (wind_cross 0.5): at the trunk's top and every twig tip the sway
    across the wind has an RMS of 0.5 to 1.5 times wind_cross that along it (the twigs' own
    flutter is along the wind only, so a tip sits lower than the trunk), out of step with
    it (|r| < 0.5 at every tip, every clip), so each path is an ellipse, not a line: its
    minor axis at least a fifth of its major (a single-axis sway has none). No lean across
    the wind."""
    share = oak.params.wind_cross
    points = np.concatenate([[wm.trunk_top(oak)], wm.twig_tips(oak)])
    for name in ("calm", "breeze", "storm"):
        cross, along = (w[points] for w in cross_and_along(oak, name))
        ratio = np.sqrt(np.mean(cross ** 2, axis=1) / np.mean(along ** 2, axis=1))
        assert (0.5 * share <= ratio).all() and (ratio <= 1.5 * share).all(), \
            (name, ratio.min(), ratio.max())
        r = np.array([wm.pearson(c, a) for c, a in zip(cross, along)])
        assert np.abs(r).max() < 0.5, (name, np.abs(r).max())
        spread = np.array([np.linalg.eigvalsh(np.cov(np.stack([c, a]))) for c, a in
                           zip(cross, along)])
        assert np.sqrt(spread[:, 0] / spread[:, 1]).min() >= 0.2, name
        _, local, _ = angles(oak, name)
        clip = next(c for c in oak.clips if c.name == name)
        _, cross_local = wm.axis_angles(clip, oak.bones, oak.params.wind_direction)
        world_cross = wm.world_angles(cross_local, oak.bones.parent)[points]
        assert np.abs(world_cross.mean(axis=1)).max() < 0.05 * np.sqrt(
            np.mean(world_cross ** 2, axis=1)).max(), name


def test_the_cross_wind_sway_scales_with_wind_cross_and_zero_turns_it_off(oak):
    """Half the wind_cross: every bone's cross-wind angle halves, the along-wind ones stay;
    wind_cross 0: every bone turns about up x wind, as before the cross-wind sway."""
    half = build_tree(dataclasses.replace(oak.params, wind_cross=oak.params.wind_cross / 2,
                                          animation_clips="breeze"))
    breeze = next(c for c in oak.clips if c.name == "breeze")
    along, cross = wm.axis_angles(breeze, oak.bones, oak.params.wind_direction)
    along_half, cross_half = wm.axis_angles(half.clips[0], half.bones,
                                            oak.params.wind_direction)
    assert np.abs(cross).max() > 0.0
    np.testing.assert_allclose(cross_half, cross / 2, rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(along_half, along, rtol=1e-12, atol=1e-15)
    none = build_tree(dataclasses.replace(oak.params, wind_cross=0.0,
                                          animation_clips="breeze"))
    along_none, cross_none = wm.axis_angles(none.clips[0], none.bones,
                                            oak.params.wind_direction)
    assert np.abs(cross_none).max() < 1e-15 * np.abs(along_none).max()
    assert (np.ptp(along_none, axis=1) > 0).all()      # every bone sways along the wind


ROW = dict(max_iteration_count=12, wind_model="layered", animation_clips="breeze,storm",
           grove_positions="0,0; 0,3.5; 0,7; 0,10.5; 0,14", seed=4)


@pytest.fixture(scope="module")
def row():
    return [m for m, _ in build_grove(TreeGrowthProperties(**ROW))]


def test_a_gust_crosses_the_row_at_the_wind_speed(row):
    """Trees 3.5 m apart downwind: the storm's gust reaches each d / U later (within a
    frame), read from the slow part of each trunk top's bend (the peak of its circular
    cross-correlation with the first tree's, interpolated 16 times finer than the keys)."""
    p = row[0].params
    slow = []
    for m in row:
        _, world, loop = angles(m, "storm")
        slow.append(wm.band(world[wm.trunk_top(m)], loop, 0.0, 0.26))
    keys = slow[0].shape[-1]
    fine = 16 * keys
    for i in range(1, len(row)):
        xcorr = np.fft.irfft(np.fft.rfft(slow[i]) * np.conj(np.fft.rfft(slow[0])), n=fine)
        lag = np.argmax(xcorr) / fine * loop
        expected = (row[i].stats["grove_place"][1] - row[0].stats["grove_place"][1]) \
            / p.storm_speed
        # The gusts repeat every loop / wind_gusts seconds: a lag is known up to that.
        spacing = loop / p.wind_gusts
        off = (lag - expected + spacing / 2) % spacing - spacing / 2
        assert abs(off) <= 1.0 / FPS, (i, lag, expected)


def test_a_gust_rises_faster_than_it_falls(row):
    """The storm's keys less the same tree's at half the gustiness: half the gust alone,
    which rises faster than it falls and has nothing above its third harmonic."""
    calm_gusts = dataclasses.replace(row[0].params, storm_gustiness=0.3,
                                     animation_clips="storm")
    still = build_tree(calm_gusts)
    _, gusty, loop = angles(row[0], "storm")
    _, even, _ = angles(still, "storm")
    gust = (gusty - even)[wm.trunk_top(row[0])]
    assert abs(gust.mean()) < 1e-3 * np.abs(gust).max()       # the mean pose is the lean
    slope = np.diff(np.concatenate([gust, gust[:1]]))
    assert slope.max() > 1.5 * -slope.min(), (slope.max(), slope.min())
    f, power = wm.power(gust, loop)
    crest = row[0].params.wind_gusts / loop
    assert power[f > 3 * crest + 1e-9].sum() < 1e-20 * power.sum()


def test_trees_the_gust_does_not_join_are_out_of_step(row):
    """Breeze has no gusts (wind_gustiness 0): neighbours' trunks sway out of step."""
    tops = [angles(m, "breeze")[1][wm.trunk_top(m)] for m in row]
    r = [abs(wm.pearson(tops[i], tops[j])) for i in range(5) for j in range(i + 1, 5)]
    assert np.median(r) < 0.5, r


def test_the_chapter_wind_ignores_the_layered_parameters():
    base = TreeGrowthProperties(seed=3, animation_clips="calm,breeze,storm")
    other = dataclasses.replace(base, wind_speed=20.0, calm_speed=9.0, storm_speed=40.0,
                                wind_lean=30.0, wind_drag_exponent=2.0, wind_gusts=5)
    for a, b in zip(build_tree(base).clips, build_tree(other).clips):
        assert np.array_equal(a.quaternions, b.quaternions) and a.name == b.name


def test_layered_keys_are_the_same_every_time():
    p = TreeGrowthProperties(seed=5, wind_model="layered", max_iteration_count=12)
    a, b = build_tree(p).clips[0], build_tree(p).clips[0]
    assert np.array_equal(a.quaternions, b.quaternions)


@pytest.mark.parametrize("field, value", [("wind_model", "breezy"), ("wind_speed", -1.0),
                                          ("storm_speed", float("nan")), ("wind_gusts", 0),
                                          ("wind_drag_exponent", 9.0),
                                          ("wind_cross", 1.5)])
def test_bad_layered_parameters_are_refused_by_name(field, value):
    with pytest.raises(ValueError, match=field):
        TreeGrowthProperties(**{field: value}).validate()


LAYERED_DIGEST = r"""
import hashlib, bpy
from tests.helpers.lines import print_digest
from treegen_addon.core import TreeGrowthProperties
from treegen_addon.core.grove import build_grove
h = hashlib.sha256()
p = TreeGrowthProperties(seed=5, max_iteration_count=16, two_split_chance=30,
                         wind_model="layered", animation_clips="calm,breeze,storm",
                         wind_gustiness=0.3, grove_positions="0,0; 1.5,4")
for m, _ in build_grove(p):
    for clip in m.clips:
        h.update(clip.times.tobytes())
        h.update(clip.quaternions.tobytes())
        h.update(clip.rates.tobytes())
        h.update(clip.local_axes.tobytes())
print_digest(h)
"""


def test_layered_keys_are_identical_under_every_blender_line():
    from tests.helpers.lines import digests_under_every_line
    digests = digests_under_every_line(LAYERED_DIGEST)
    assert len(set(digests.values())) == 1, f"layered wind keys differ between lines: {digests}"


def test_exact_cos_sin_is_libms_within_a_few_ulps():
    from treegen_addon.core.motion.layered_wind import exact_cos_sin
    x = np.linspace(-7.0, 7.0, 20001)
    c, s = exact_cos_sin(x)
    want_c = np.array([math.cos(v) for v in x])
    want_s = np.array([math.sin(v) for v in x])
    assert np.abs(c - want_c).max() < 1e-15 and np.abs(s - want_s).max() < 1e-15   # ~4 ulp


def test_the_sways_matrix_products_do_not_depend_on_the_summation_order():
    """exact_matmul gives the same bits whatever order (and whichever code) sums its
    products: numpy's BLAS, einsum's own loops, and a plain sum in reversed order over a
    shuffled inner axis - and stays within 1e-13 of each row's size of the exactly rounded
    product."""
    from treegen_addon.core.motion.layered_wind import exact_matmul
    rng = np.random.default_rng(7)
    for n, m, k in ((40, 62, 120), (9, 1600, 33), (3, 1, 5)):
        a = rng.normal(size=(n, m)) * np.exp(3.0 * rng.normal(size=(n, 1)))
        t = np.cos(rng.uniform(0.0, 2.0 * math.pi, size=(m, k)))
        want = exact_matmul(a, t)
        order = rng.permutation(m)

        def backwards(x, y):
            out = np.zeros((x.shape[0], y.shape[1]))
            for i in order[::-1]:
                out += x[:, i:i + 1] * y[i:i + 1, :]
            return out

        assert np.array_equal(exact_matmul(a, t, lambda x, y: np.einsum("ij,jk->ik", x, y)),
                              want)
        assert np.array_equal(exact_matmul(a, t, backwards), want)
        exact = np.array([[math.fsum(a[i] * t[:, j]) for j in range(k)] for i in range(n)])
        size = np.abs(a).sum(axis=1, keepdims=True)
        assert (np.abs(want - exact) <= 1e-13 * size).all()
