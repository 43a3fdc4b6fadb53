"""Plot a tree's wind clips: per clip, a twig tip's rotation over one loop and its spectrum
(docs/wind.md shows them). SVG written by hand, so nothing beyond the package is needed.

    .venv/bin/python tools/wind_plots.py [--preset oak] [--seed 2] [--out docs/images]

The preset is grown with ``wind_model=layered`` and ``animation_clips=calm,breeze,storm``.
``wind_grove.svg`` is a row of five broadleaves 6 m apart along the wind in the layered
Storm (GUST_GROVE): each trunk top's bend over the loop, and the gust's share of it - the
keys less those baked at half the gustiness, doubled (the bend is linear in the
gustiness) - which reaches each tree a spacing over the wind speed after the one upwind.
The twig tip is the branch's chain end farthest from the root; its
rotation is its world angle about up x wind, the sum of its own key angle and its
ancestors' (read from the baked keys, as an exporter would). The spectrum's bands are
shaded: the trunk's (0.5-1.5 f_T), the branches' (1.5-4.5 f_T) and the twigs' above, with
the share of the tip's energy in each.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from treegen_addon.core.build import build_tree  # noqa: E402
from treegen_addon.core.grove import build_grove  # noqa: E402
from treegen_addon.core.motion import layered_wind  # noqa: E402
from treegen_addon.core.motion.sway_keys import sway_axes_and_angles  # noqa: E402
from treegen_addon.core.motion.wind import rest_space_axes  # noqa: E402
from treegen_addon.formats import presets  # noqa: E402

WIDTH, HEIGHT = 640, 420
# The grove in a gust (this plot's wind_grove.svg, render_docs_images.py's grove_gust.png):
# five trees in a row along the wind (+Y), the layered Storm with three gusts a loop.
GUST_PRESET = "broadleaf"
GUST_SPACING = 6.0                  # m between the trees, along the wind
GUST_GROVE = dict(seed=1, wind_model="layered", animation_clips="storm", storm_speed=8.0,
                  storm_gustiness=1.0, wind_gusts=4,
                  grove_positions="; ".join(f"0,{GUST_SPACING * i:g}" for i in range(5)))
PANEL = (60, 20, 600, 170)          # x0, y0, x1, y1 of the time plot; the spectrum below
BAND_COLOURS = ("#d9e8f5", "#e3f1dc", "#f7e6d4")


def world_angles(model, clip) -> np.ndarray:
    """(B, K) degrees: each bone's key angle about up x wind plus its ancestors', over one
    loop (the bones that turn across the wind count 0: this is the along-wind bend)."""
    along_axes = rest_space_axes(model.bones, clip.axis)
    axes = along_axes if clip.local_axes is None else clip.local_axes
    _, local = sway_axes_and_angles(clip.quaternions, axes)
    along = np.einsum("bi,bi->b", axes, along_axes) > 0.5
    world = np.degrees(np.where(along[:, None], local[:, :-1], 0.0))
    for b, parent in enumerate(model.bones.parent.tolist()):
        if parent >= 0:
            world[b] += world[parent]
    return world


def farthest_twig_tip(model) -> int:
    bones = model.bones
    has_child = np.zeros(len(bones), bool)
    has_child[bones.parent[bones.parent >= 0]] = True
    ends = np.flatnonzero(~has_child & (model.nodes.order[bones.node] > 0))
    return int(ends[np.argmax(np.linalg.norm(bones.tail[ends], axis=1))])


def _polyline(xs, ys, box, x_range, y_range, colour, width=1.2) -> str:
    x0, y0, x1, y1 = box
    px = x0 + (np.asarray(xs) - x_range[0]) / (x_range[1] - x_range[0]) * (x1 - x0)
    py = y1 - (np.asarray(ys) - y_range[0]) / (y_range[1] - y_range[0]) * (y1 - y0)
    points = " ".join(f"{a:.1f},{b:.1f}" for a, b in zip(px, py))
    return (f'<polyline fill="none" stroke="{colour}" stroke-width="{width}" '
            f'points="{points}"/>')


def _text(x, y, text, anchor="start", size=11) -> str:
    return (f'<text x="{x:.1f}" y="{y:.1f}" font-family="sans-serif" font-size="{size}" '
            f'text-anchor="{anchor}">{text}</text>')


def plot(model, clip, tip: int) -> tuple[str, list]:
    """The SVG text of one clip's plot, and the energy shares of its three bands."""
    angle = world_angles(model, clip)[tip]
    loop = clip.period
    keys = len(angle)
    t = np.arange(keys) / keys * loop
    f = np.fft.rfftfreq(keys, loop / keys)
    power = np.abs(np.fft.rfft(angle - angle.mean())) ** 2
    f_t = layered_wind.trunk_frequency(model.bones, model.nodes)
    edges = (0.5 * f_t, 1.5 * f_t, 4.5 * f_t, 12.0)
    shares = [float(power[(f > lo) & (f <= hi)].sum() / power.sum())
              for lo, hi in zip(edges[:-1], edges[1:])]
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{WIDTH}" height="{HEIGHT}">',
           f'<rect width="{WIDTH}" height="{HEIGHT}" fill="white"/>']
    # The rotation over the loop, with its mean (the lean) dashed.
    lo, hi = float(angle.min()), float(angle.max())
    pad = 0.05 * (hi - lo or 1.0)
    y_range = (min(lo - pad, 0.0), hi + pad)
    box = PANEL
    out.append(f'<rect x="{box[0]}" y="{box[1]}" width="{box[2] - box[0]}" '
               f'height="{box[3] - box[1]}" fill="none" stroke="#888"/>')
    out.append(_polyline([0, loop], [0, 0], box, (0, loop), y_range, "#aaa", 0.8))
    mean = float(angle.mean())
    out.append(_polyline([0, loop], [mean, mean], box, (0, loop), y_range, "#c33", 0.8)
               .replace("/>", ' stroke-dasharray="4 3"/>'))
    out.append(_polyline(np.r_[t, loop], np.r_[angle, angle[0]], box, (0, loop), y_range,
                         "#1f4e79"))
    out.append(_text(box[0], box[1] - 6, f"{clip.name.capitalize()}: twig tip "
                     f"{model.bones.names[tip]}, rotation about up x wind (deg) over the "
                     f"{loop:g} s loop; dashed: its mean, the lean ({mean:.1f} deg)"))
    out.append(_text(box[0] - 4, box[3], f"{y_range[0]:.1f}", "end"))
    out.append(_text(box[0] - 4, box[1] + 10, f"{y_range[1]:.1f}", "end"))
    out.append(_text(box[2], box[3] + 14, f"{loop:g} s", "end"))
    # The spectrum: log power against frequency up to 6 Hz, the bands shaded.
    sbox = (box[0], 230, box[2], 380)
    f_max = 6.0
    keep = (f > 0) & (f <= f_max)
    logp = np.log10(np.maximum(power[keep], power[keep].max() * 1e-8))
    p_range = (float(logp.min()), float(logp.max()) + 0.2)
    for (lo_f, hi_f), colour, share in zip(zip(edges[:-1], edges[1:]), BAND_COLOURS, shares):
        x0 = sbox[0] + min(lo_f, f_max) / f_max * (sbox[2] - sbox[0])
        x1 = sbox[0] + min(hi_f, f_max) / f_max * (sbox[2] - sbox[0])
        out.append(f'<rect x="{x0:.1f}" y="{sbox[1]}" width="{x1 - x0:.1f}" '
                   f'height="{sbox[3] - sbox[1]}" fill="{colour}"/>')
        out.append(_text((x0 + x1) / 2, sbox[1] + 12, f"{100 * share:.0f}%", "middle"))
    out.append(f'<rect x="{sbox[0]}" y="{sbox[1]}" width="{sbox[2] - sbox[0]}" '
               f'height="{sbox[3] - sbox[1]}" fill="none" stroke="#888"/>')
    for fx, py in zip(f[keep], logp):
        x = sbox[0] + fx / f_max * (sbox[2] - sbox[0])
        y = sbox[3] - (py - p_range[0]) / (p_range[1] - p_range[0]) * (sbox[3] - sbox[1])
        out.append(f'<line x1="{x:.1f}" y1="{sbox[3]}" x2="{x:.1f}" y2="{y:.1f}" '
                   f'stroke="#1f4e79" stroke-width="1.5"/>')
    out.append(_text(sbox[0], sbox[1] - 6, f"Its spectrum, log power per {1 / loop:.3g} Hz "
                     f"bin; trunk, branch, twig bands (f_T = {f_t:.2f} Hz), energy shares"))
    for hz in range(0, int(f_max) + 1):
        x = sbox[0] + hz / f_max * (sbox[2] - sbox[0])
        out.append(_text(x, sbox[3] + 14, f"{hz} Hz", "middle"))
    out.append("</svg>")
    return "\n".join(out) + "\n", shares


def trunk_top(model) -> int:
    trunk = np.flatnonzero(model.nodes.order[model.bones.node] == 0)
    return int(trunk[np.argmax(model.bones.tail[trunk, 2])])


def slow_part(signal: np.ndarray, loop: float, top_hz: float = 0.3) -> np.ndarray:
    """The part of a looping signal below ``top_hz``."""
    spectrum = np.fft.rfft(signal)
    spectrum[np.fft.rfftfreq(len(signal), loop / len(signal)) > top_hz] = 0.0
    return np.fft.irfft(spectrum, n=len(signal))


def gust_shares(params) -> list:
    """Per tree of the grove of ``params``: (its model, its trunk top's bend over the loop,
    the gust's share of that bend), in degrees."""
    full = build_grove(params)
    half = build_grove(params.replace(storm_gustiness=params.storm_gustiness / 2.0))
    out = []
    for (model, _), (model_half, _) in zip(full, half):
        top = trunk_top(model)
        bend = world_angles(model, model.clips[0])[top]
        out.append((model, bend, 2.0 * (bend - world_angles(model_half,
                                                            model_half.clips[0])[top])))
    return out


def plot_row(rows) -> str:
    """The SVG of the grove in a gust (``gust_shares``' rows, upwind on top)."""
    row_h = 70
    height = 40 + len(rows) * row_h + 20
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{WIDTH}" height="{height}">',
           f'<rect width="{WIDTH}" height="{height}" fill="white"/>']
    lo = min(float(min(b.min(), g.min())) for _, b, g in rows)
    hi = max(float(max(b.max(), g.max())) for _, b, g in rows)
    model = rows[0][0]
    loop = model.clips[0].period
    speed = model.params.storm_speed
    out.append(_text(60, 16, f"A gust crossing {len(rows)} trees {GUST_SPACING:g} m apart "
                     f"downwind (Storm, {speed:g} m/s): trunk-top bend (deg, thin) over"))
    out.append(_text(60, 30, f"the {loop:g} s loop; thick: the gust's share, reaching each "
                     f"tree {GUST_SPACING / speed:.2f} s after the one upwind"))
    for i, (model, bend, gust) in enumerate(rows):
        box = (60, 40 + i * row_h, 600, 40 + (i + 1) * row_h - 8)
        t = np.arange(len(bend) + 1) / len(bend) * loop
        out.append(f'<rect x="{box[0]}" y="{box[1]}" width="{box[2] - box[0]}" '
                   f'height="{box[3] - box[1]}" fill="none" stroke="#ccc"/>')
        out.append(_polyline(t, np.r_[bend, bend[0]], box, (0, loop), (lo, hi), "#9bb7d4",
                             0.8))
        out.append(_polyline(t, np.r_[gust, gust[0]], box, (0, loop), (lo, hi), "#1f4e79",
                             2.0))
        y = model.stats.get("grove_place", [0.0, 0.0])[1]
        out.append(_text(box[0] - 4, (box[1] + box[3]) / 2 + 4, f"{y:g} m", "end"))
    out.append(_text(600, height - 6, f"{loop:g} s", "end"))
    out.append("</svg>")
    return "\n".join(out) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--preset", default="oak")
    ap.add_argument("--seed", type=int, default=2)
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "images")
    args = ap.parse_args(argv)
    params = presets.load_preset(args.preset).replace(
        seed=args.seed, wind_model="layered", animation_clips="calm,breeze,storm")
    model = build_tree(params)
    tip = farthest_twig_tip(model)
    args.out.mkdir(parents=True, exist_ok=True)
    for clip in model.clips:
        if not hasattr(clip, "quaternions"):
            continue
        svg, shares = plot(model, clip, tip)
        target = args.out / f"wind_{clip.name}.svg"
        target.write_text(svg, encoding="utf-8")
        print(f"{target}: band shares " + ", ".join(f"{100 * s:.0f}%" for s in shares))
    rows = gust_shares(presets.load_preset(GUST_PRESET).replace(**GUST_GROVE))
    target = args.out / "wind_grove.svg"
    target.write_text(plot_row(rows), encoding="utf-8")
    print(f"{target}: {len(rows)} trees")
    return 0


if __name__ == "__main__":
    sys.exit(main())
