"""What every bench script shares, none of it Blender's: the repository root (put on
``sys.path`` on import, so ``treegen_addon`` is imported from this checkout whichever
script runs), the clock, the summary statistics of a stage, the workloads table, and how
a result is written to ``out/``.

Import it before ``treegen_addon``. Blender's scene and messages are in ``scene.py``.
"""

from __future__ import annotations

import json
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from treegen_addon.core.params import TreeGrowthProperties  # noqa: E402

perf = time.perf_counter


# --- workloads --------------------------------------------------------------------------------

LARGE = dict(max_iteration_count=40, two_split_chance=30.0, three_split_chance=8.0,
             four_split_chance=2.0, frond_create_chance=60.0, min_frond_create_iteration=10,
             min_split_size=0.03, root_dimensions=(0.4, 0.4, 0.3))
HUGE = dict(max_iteration_count=60, two_split_chance=40.0, three_split_chance=10.0,
            four_split_chance=3.0, frond_create_chance=80.0, min_frond_create_iteration=10,
            min_split_size=0.02, branch_resolution=12, root_dimensions=(0.6, 0.6, 0.3))
# W-large with every growth control beyond the chapter switched on: its core cost per node
# is held against W-large's (the chapter's model) in the report.
SHAPE = dict(LARGE, gravity=15.0, length_ratio_1=0.6, length_ratio_2=0.7,
             split_chance_by_order=0.8, crown_shape="conical", branch_placement="whorl",
             whorl_branches=3, dominant_trunk=True, base_flare=0.5, leaf_cards=2,
             leaf_orientation="upward", two_split_chance=45.0)
# W-shape with each of its leaf cards a twig of six small cards (core/geometry/twigs.py).
TWIGS = dict(SHAPE, twig_leaves=6)
# W-large grown in light and shade (core/growth/surroundings.py, Palubicki et al.'s shadow grid):
# its core cost per node is held against W-large's, per node grown and per node kept.
LIGHT = dict(LARGE, light=True)
WORKLOADS = {
    "W-default": dict(params={}, seeds=list(range(1, 21)), warm=True),
    # The glTF export of a W-large tree takes seconds, so it is timed on one tree: the seed
    # whose tree has the median node count.
    "W-large": dict(params=LARGE, seeds=list(range(1, 6)), warm=False, export="median"),
    "W-huge": dict(params=HUGE, seeds=[1], warm=False, export="median"),
    "W-shape": dict(params=SHAPE, seeds=list(range(1, 6)), warm=False),
    "W-twigs": dict(params=TWIGS, seeds=list(range(1, 6)), warm=False),
    "W-light": dict(params=LIGHT, seeds=list(range(1, 6)), warm=False),
}


def params_for(workload: str, seed: int) -> TreeGrowthProperties:
    return TreeGrowthProperties(seed=seed, **WORKLOADS[workload]["params"])


# --- statistics -------------------------------------------------------------------------------

def summary(values):
    v = sorted(float(x) for x in values)
    if not v:
        return None
    q = statistics.quantiles(v, n=4, method="inclusive") if len(v) > 1 else [v[0]] * 3
    return {"median": statistics.median(v), "min": v[0], "max": v[-1],
            "q1": q[0], "q3": q[2], "n": len(v)}


# --- output -----------------------------------------------------------------------------------

def write_json(path: Path, data) -> None:
    """One result file of ``out/`` (its folder made if need be), indented as every bench
    JSON is."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=1))
