"""tools/wind_plots.py, which draws docs/wind.md's plots: a clip's plot has the twig tip's
curve and a line per spectral bin, its band shares are shares, and the grove's gust shares
reach each tree a spacing over the wind speed after the one upwind, as the page says."""

import numpy as np

from tools import wind_plots
from treegen_addon.core import TreeGrowthProperties, build_tree


def test_a_clip_plot_draws_the_tip_and_its_spectrum():
    model = build_tree(TreeGrowthProperties(seed=3, max_iteration_count=12,
                                            wind_model="layered"))
    clip = model.clips[0]
    svg, shares = wind_plots.plot(model, clip, wind_plots.farthest_twig_tip(model))
    assert svg.startswith("<svg") and svg.count("<polyline") == 3   # zero, mean, the tip
    keys = clip.quaternions.shape[1] - 1
    assert svg.count("<line ") == np.count_nonzero(
        np.fft.rfftfreq(keys, clip.period / keys)[1:] <= 6.0)
    assert all(0.0 <= s <= 1.0 for s in shares) and 0.5 < sum(shares) <= 1.0 + 1e-12


def test_the_grove_plot_shows_the_gust_arriving_later_downwind():
    params = TreeGrowthProperties(max_iteration_count=10, **wind_plots.GUST_GROVE)
    rows = wind_plots.gust_shares(params)
    assert len(rows) == 5
    loop = rows[0][0].clips[0].period
    step = wind_plots.GUST_SPACING / params.storm_speed
    first = rows[0][2]
    for i, (_, bend, gust) in enumerate(rows[1:], start=1):
        fine = 16 * len(gust)
        xcorr = np.fft.irfft(np.fft.rfft(gust) * np.conj(np.fft.rfft(first)), n=fine)
        spacing = loop / params.wind_gusts
        lag = np.argmax(xcorr) / fine * loop
        assert abs((lag - i * step + spacing / 2) % spacing - spacing / 2) <= 1 / 24
    svg = wind_plots.plot_row(rows)
    assert svg.count("<polyline") == 2 * len(rows)
