"""TreeGen benchmark: how fast a tree is grown, built, animated and exported, against
Blender's own floor for data of the same size, measured in the same run.

Run with a bpy venv's python from the repository root (``make bench``, ``make bench-huge``)::

    python bench/bench.py                  # W-default (seeds 1-20), W-large, W-shape, W-twigs, W-light (1-5)
    python bench/bench.py --huge           # W-huge only (seed 1); merges into out/bench.json
    python bench/bench.py --quick          # W-default, 2 seeds (the smoke test)
    python bench/bench.py --profile W-large  # cProfile of one operator call and its glb export

This module only composes the others. Per sample (one seed = one sample, samples.py) it
measures, each module documenting its stages:

* core_stages.py: ``core_grow``, ``core_skeleton``, ``core_mesh``, ``core_wind``,
  ``core_total`` (and ``core_light``), ``core_colliders``;
* floor_stages.py: Blender's floor for the same counts, ``floor_*``;
* operator_stages.py: the operator ``bpy.ops.object.treegen_add(...)``, ``op_total`` and
  the ``op_*`` stages timed inside it, ``op_warm_total``;
* wind_frame.py: ``wind_frame`` (``wind_frame_set`` + ``wind_frame_read``);
* export_stages.py: ``export_glb``, ``export_usd``.

The workloads are in common.py; report.py turns the samples into ``out/bench.json`` (its
keys are documented there) and the tables, with the targets.

After the workloads it prints the leaf cards' overdraw per leaf kind, full quad and cut-out
(bench/cards.py, written to ``out/bench-cards.json``: shares of card area, not timed), and
on the full run every built-in preset's Add Tree and Regenerate with the phase split
(bench/presets.py, ``out/bench-presets.json``), then, after the batch throughput, what each
animation clip costs on W-large (bench/clips.py, ``out/bench-clips.json``).
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from common import LARGE, ROOT, WORKLOADS, perf
from scene import exit_process, register_addon

import report
from profiling import profile
from samples import run_workload

FULL_RUN = ["W-default", "W-large", "W-shape", "W-twigs", "W-light"]


def parse_args(argv=None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="W-default, seeds 1-2 (smoke test)")
    ap.add_argument("--huge", action="store_true", help="W-huge only")
    ap.add_argument("--workloads", help="comma-separated workload names")
    ap.add_argument("--seeds", type=int, help="use only the first N seeds of each workload")
    ap.add_argument("--no-export", action="store_true", help="skip the .glb export")
    ap.add_argument("--core-only", action="store_true", help="only the core stages")
    ap.add_argument("--profile", metavar="WORKLOAD", help="cProfile one operator call")
    ap.add_argument("--out", default=str(ROOT / "out"), help="output directory (bench.json)")
    ap.add_argument("--presets", action=argparse.BooleanOptionalAction, default=None,
                    help="also Add Tree and Regenerate of every built-in preset, with the "
                         "phase split (bench/presets.py; default: on for the full run)")
    ap.add_argument("--batch", action=argparse.BooleanOptionalAction, default=None,
                    help="also trees/s of generate --jobs 2 and --cluster local:2 on "
                         "W-default (bench/throughput.py; default: on for the full run)")
    return ap.parse_args(argv)


def workload_names(args) -> list:
    if args.workloads:
        return args.workloads.split(",")
    if args.huge:
        return ["W-huge"]
    if args.quick:
        return ["W-default"]
    return FULL_RUN


def is_full_run(args) -> bool:
    """No option narrowing the run: the batch throughput and the clips run by default."""
    return not (args.quick or args.huge or args.workloads or args.seeds or args.core_only)


def log(msg):
    print(msg, flush=True)


def run_workloads(args) -> list:
    limit = 2 if args.quick and not args.seeds else args.seeds
    entries = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in workload_names(args):
            seeds = WORKLOADS[name]["seeds"][:limit] if limit else WORKLOADS[name]["seeds"]
            log(f"{name}: seeds {seeds[0]}-{seeds[-1]}")
            entries.append(run_workload(name, seeds, tmp, export=not args.no_export,
                                        core_only=args.core_only, log=log))
    return entries


def print_reports(entries: list, bench_json: Path) -> None:
    """The tables of this run's workloads, then W-shape and W-light against W-large (from
    this run or an earlier one in bench.json); the entries they add are merged in too."""
    merged = report.merge_json(bench_json, entries)
    large = next((e for e in merged if e["workload"] == "W-large"), None)
    print()
    for entry in entries:
        scale = None
        if entry["workload"] == "W-huge" and large is not None:
            scale = report.scaling(entry, large)
            entry["scaling_vs"] = {"W-large": scale}
            report.merge_json(bench_json, entries)
        print(report.table(entry, scale))
        print()
    shape = next((e for e in merged if e["workload"] == "W-shape"), None)
    if shape is not None and large is not None:
        print(report.shape_report(shape, large))
    lit = next((e for e in merged if e["workload"] == "W-light"), None)
    if lit is not None and large is not None:
        print(report.light_report(lit, large))
        report.merge_json(bench_json, [lit])   # with its "light" entry


def main(argv=None) -> int:
    args = parse_args(argv)
    out_dir = Path(args.out)
    out_dir.mkdir(parents=True, exist_ok=True)
    register_addon()

    if args.profile:
        print(profile(args.profile, WORKLOADS[args.profile]["seeds"][0], out_dir))
        return 0

    started = perf()
    print_reports(run_workloads(args), out_dir / "bench.json")
    # Imported after the samples: a product module that only these load must not be
    # loaded early and spare the first timed operator call its import.
    import cards
    print(cards.table(cards.measure(out_dir)))
    print()
    if args.presets or (args.presets is None and is_full_run(args)):
        import presets
        print(presets.table(presets.measure(out_dir, log=log)))
        print()
    if args.batch or (args.batch is None and is_full_run(args)):
        import clips
        import throughput
        print(throughput.table(throughput.measure(out_dir, log)))
        print()
        print(clips.table(clips.measure(LARGE, 1, out_dir)))
        print()
    print(f"wrote {out_dir / 'bench.json'} in {perf() - started:.0f} s")
    return 0


if __name__ == "__main__":
    exit_process(main())
