"""The species contact sheet of the manual: every built-in preset whole and up close
(``docs/images/species_closeups.png``), rendered as a user gets it: the preset added with
Add Tree at the origin of a factory scene, Cycles with the transparent bounces its crown
needs, in the manual's studio (blender/preview.py).

    .venv/bin/python tools/species_closeups.py [--out docs/images] [--samples 16]
                                               [--only oak,maple]

Each preset is one column: the whole tree from the side (above) and its upper crown up
close (below): a camera framing the crown above 60 % of the height on the side nearer to
it, from the same direction, so single leaves, needles and twigs can be judged. The columns
follow the gallery's order, in rows of six.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

import treegen_addon  # noqa: E402
from tools import render_docs_images as docs  # noqa: E402
from tools.manual import gallery  # noqa: E402
from treegen_addon.blender import preview  # noqa: E402
from treegen_addon.formats import presets  # noqa: E402

TILE = (240, 320)
AZIMUTH = -30.0
CROWN_FROM = 0.6          # the close-up frames the crown above this share of the height
COLUMNS = 6


def crown_points(points: np.ndarray, azimuth_deg: float) -> np.ndarray:
    """The upper crown's points on the half of the tree nearer the camera at
    ``azimuth_deg`` (the camera looks along +forward; nearer = smaller depth)."""
    top = points[:, 2].max()
    upper = points[points[:, 2] >= CROWN_FROM * top]
    az = np.radians(azimuth_deg)
    forward = np.array([np.sin(az), np.cos(az), 0.0])
    depth = upper @ forward
    near = upper[depth <= np.median(depth)]
    right = np.cross(forward, (0.0, 0.0, 1.0))
    across = near @ right
    # The middle of the crown's width: a close-up of leaves, not of the crown's outline.
    lo, hi = np.quantile(across, (0.25, 0.75))
    return near[(across >= lo) & (across <= hi)]


def render_columns(preset_id: str, tmp: Path, samples: int) -> np.ndarray:
    scene = docs.fresh_scene(samples)
    arm_ob, _ = docs.grow(preset_id)
    points = docs.mesh_points(arm_ob)
    docs.place_camera(scene, points, TILE, azimuth_deg=AZIMUTH, elevation_deg=docs.ELEVATION)
    whole = docs.render_to_array(scene, tmp / f"{preset_id}_whole.png")[..., :3]
    crown = crown_points(points, AZIMUTH)
    preview.frame_camera(scene, crown, TILE, azimuth_deg=AZIMUTH, elevation_deg=5.0,
                         margin=0.0, lens_mm=preview.STUDIO_LENS_MM,
                         sensor_mm=preview.STUDIO_SENSOR_MM)
    close = docs.render_to_array(scene, tmp / f"{preset_id}_close.png")[..., :3]
    return docs.joined([whole, close], axis=0, gap=2)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default=str(ROOT / "docs" / "images"))
    parser.add_argument("--samples", type=int, default=16)
    parser.add_argument("--only", default="", help="comma list of preset ids")
    args = parser.parse_args(argv)
    only = [s.strip() for s in args.only.split(",") if s.strip()]
    ids = only or [i.id for i in gallery.ordered(
        [i for i in presets.list_presets(user_dir=tempfile.gettempdir() + "/treegen-none")
         if i.builtin])]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    treegen_addon.register()
    started = time.perf_counter()
    try:
        with tempfile.TemporaryDirectory(prefix="treegen-closeups-") as tmp:
            columns = []
            for preset_id in ids:
                t = time.perf_counter()
                columns.append(render_columns(preset_id, Path(tmp), args.samples))
                print(f"{preset_id}: {time.perf_counter() - t:.1f} s", flush=True)
    finally:
        treegen_addon.unregister()
    blank = np.full_like(columns[0], docs.GAP_SHADE)
    while len(columns) % COLUMNS:
        columns.append(blank)
    rows = [docs.joined(columns[i:i + COLUMNS], axis=1, gap=4)
            for i in range(0, len(columns), COLUMNS)]
    name = "species_closeups.png" if not only else "species_closeups_" + "_".join(only) + ".png"
    docs.write_png(out / name, docs.joined(rows, axis=0, gap=6))
    print(f"{out / name} ({time.perf_counter() - started:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
