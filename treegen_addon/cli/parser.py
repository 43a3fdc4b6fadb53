"""The argparse definition of every command, generated where it touches parameters: the
options that set a parameter, their help text, types and ranges come from the
TreeGrowthProperties dataclass, so a new parameter needs no change here."""

from __future__ import annotations

import argparse

from ..core.numbers import number_text
from ..core.params import field_infos, field_kind, range_text
from ..formats.tree_task import LOD_FILES
from .common import (DEFAULT_FORMATS, DEFAULT_NAME, FIELD_OPTIONS, FORMATS, KIND_METAVAR,
                     SWITCH_OPTIONS, PROG, fields_by_name)


def default_text(f) -> str:
    value = f.default
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, tuple):
        return ",".join(number_text(c) for c in value)
    if isinstance(value, (int, float)):
        return number_text(value)
    return repr(value)


def _field_help(f) -> str:
    """argparse help from a field's metadata (doc, unit, range, default)."""
    text = f.metadata["doc"]
    rng = range_text(f)
    if rng:
        text += f"; range {rng}"
    text += f"; parameter {f.name}, default {default_text(f)}"
    return text.replace("%", "%%")  # argparse formats help with %


def metavar(f) -> str:
    """How a --set value is written: a choice lists its choices, other kinds their shape."""
    if field_kind(f) == "choice":
        return "|".join(f.metadata["choices"])
    return KIND_METAVAR[field_kind(f)]


def _set_epilog() -> str:
    lines = ["parameters for --set FIELD=VALUE (treegen params describes them):"]
    for f in field_infos():
        lines.append(f"  {f.name}={metavar(f)}")
    return "\n".join(lines)


def build_parser() -> argparse.ArgumentParser:
    fields = fields_by_name()
    parser = argparse.ArgumentParser(
        prog=PROG, description="Grow procedural rigged trees headless and export them.",
        epilog="Run as `blender -b -c treegen ...` with the extension enabled, or as "
               "`treegen ...` (pip install) or `python -m treegen_addon ...` in a Python "
               "with the bpy module.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    gen = sub.add_parser(
        "generate", help="grow trees and write them as glb/gltf/fbx/blend files",
        description="Grow one or more trees and export each one. Existing files made from "
                    "the same parameters are kept (reported as skipped), files made from "
                    "other parameters are conflicts (exit status 1); --force replaces both.",
        epilog=_set_epilog(), formatter_class=argparse.RawDescriptionHelpFormatter)
    source = gen.add_mutually_exclusive_group()
    source.add_argument("--preset", metavar="NAME",
                        help="a built-in or user preset id (treegen presets lists them), or "
                             "the path of a preset file")
    source.add_argument("--params", metavar="FILE",
                        help="a JSON file of parameters (an object of FIELD: value, or a "
                             "preset document); unknown keys and wrong types are errors")
    gen.add_argument("--set", metavar="FIELD=VALUE", action="append", default=[],
                     dest="overrides",
                     help="override one parameter (repeatable); VALUE is read by the "
                          "field's kind: true/false, an integer, a number, x,y,z or text")
    for name, flag in FIELD_OPTIONS.items():
        f = fields[name]
        extra = (" With --count or alone: the (first) seed of the run."
                 if name == "seed" else "")
        gen.add_argument(flag, metavar="N", type=int, default=None, dest=f"field_{name}",
                         help=_field_help(f) + "." + extra)
    gen.add_argument("--seeds", metavar="LIST",
                     help="grow one tree per seed: a comma list of seeds and ranges, "
                          "e.g. 1,2,5-9")
    gen.add_argument("--count", metavar="N", type=int,
                     help="grow N trees with the seeds BASE..BASE+N-1 (BASE: --seed, else "
                          "the parameters' seed)")
    for name, flag in SWITCH_OPTIONS.items():
        f = fields[name]
        gen.add_argument(flag, action="store_true", dest=f"switch_{name}",
                         help=f"set {name} to {'false' if f.default else 'true'} "
                              f"({f.metadata['doc']})")
    gen.add_argument("--format", metavar="FMT", action="append", default=[], dest="formats",
                     help=f"output format, repeatable or a comma list: {', '.join(FORMATS)} "
                          f"(default: {','.join(DEFAULT_FORMATS)})")
    gen.add_argument("--lod-files", choices=LOD_FILES, default="one", dest="lod_files",
                     help="with levels of detail (--lod N, impostor): 'one' file per tree "
                          "(default; in glTF the lighter levels hang on Tree_LOD0 as "
                          "MSFT_lod, so plain viewers show LOD0 alone) or one file "
                          "'per-level', NAME_LOD0.glb, NAME_LOD1.glb, ... (glb, gltf and "
                          "fbx; the other formats keep one file)")
    gen.add_argument("--asset-library", metavar="DIR", default=None, dest="asset_library",
                     help="also write each tree into the Blender asset library DIR "
                          "(created if missing): NAME.blend with the tree's collection "
                          "marked as an asset (tags, a rendered preview) in the catalog "
                          "TreeGen/<preset>, merged into DIR/blender_assets.cats.txt")
    gen.add_argument("--obstacles", metavar="FILES", default=None,
                     help="comma-separated mesh files (.obj, .stl, .glb, .gltf) the trees "
                          "grow around, placed as the files say with the tree at the origin")
    gen.add_argument("--out", metavar="DIR", default=".",
                     help="output folder, created if missing (default: the current folder)")
    gen.add_argument("--name", metavar="PATTERN", default=DEFAULT_NAME,
                     help="file name without extension; {preset}, {seed} and {index} (1-based) "
                          "are replaced, with Python format specs such as {seed:04d} "
                          f"(default: {DEFAULT_NAME})")
    gen.add_argument("--jobs", metavar="N", type=int, default=1,
                     help="worker processes building trees in parallel (default 1); files are "
                          "byte-identical for every N (FBX: for the same --out, and under "
                          "blender -c only with PYTHONHASHSEED set)")
    gen.add_argument("--cluster", metavar="ADDRESS",
                     help="build the trees on a Dask distributed cluster, one tree per task: "
                          "the address of a running scheduler (tcp://host:8786; its workers "
                          "write to --out, which they must see), or local:N to start N "
                          "worker processes here; needs dask[distributed]")
    gen.add_argument("--force", action="store_true",
                     help="replace existing files (default: keep those made from the same "
                          "parameters, report others as conflicts)")
    gen.add_argument("--manifest", metavar="FILE",
                     help="write a JSON record of every output: files, preset, seed, all "
                          "parameters, counts, bytes, seconds")
    gen.add_argument("--shard", metavar="K/N",
                     help="build only the K-th of N slices of the run's trees (K from 1 to "
                          "N; tree i belongs to shard ((i-1) mod N)+1): N jobs with the same "
                          "options write exactly the files of one run; each writes its own "
                          f"manifest, and `{PROG} manifest merge` joins them")
    gen.add_argument("--only-missing", metavar="MANIFEST",
                     help="build only the trees that MANIFEST (of this same run, a shard "
                          "or merged) does not list as written or skipped; the new manifest "
                          "lists them all")
    gen.add_argument("--quiet", action="store_true",
                     help="no progress lines; only failures and errors")
    gen.add_argument("--verbose", action="store_true",
                     help="let Blender and the exporters print their own messages")

    man = sub.add_parser("manifest", help="work with the manifests of generate runs")
    man_sub = man.add_subparsers(dest="manifest_command", metavar="ACTION", required=True)
    merge = man_sub.add_parser(
        "merge", help="join the manifests of the shards of one run into one",
        description="Join the manifests that `generate --shard K/N` wrote into the manifest "
                    "of the whole run. Refuses (exit status 2, nothing written) manifests "
                    "of different runs or parameters, two manifests of one shard, and "
                    "missing shards (unless --partial); reports the trees that failed or "
                    "are missing (exit status 1), which `generate ... --only-missing OUT` "
                    "then builds.")
    merge.add_argument("out", metavar="OUT.json", help="the merged manifest to write")
    merge.add_argument("inputs", metavar="IN.json", nargs="+",
                       help="the shards' manifests, one per shard, in any order")
    merge.add_argument("--partial", action="store_true",
                       help="merge even when shards are missing (their trees are listed as "
                            "missing)")
    merge.add_argument("--quiet", action="store_true",
                       help="no summary; only problems")

    pre = sub.add_parser(
        "presets", help="list the built-in and user presets, one per line",
        description="List the built-in and user presets, one per line: id, built-in or "
                    "user, name and description, or the error that stops a preset from "
                    "loading; then the user files that are not presets by id (a file name "
                    "that is not a valid id, or a built-in's id). Exit status 1 when any "
                    "has an error.")
    pre.add_argument("--json", action="store_true", help="print JSON instead of text")

    view = sub.add_parser(
        "view", help="play an exported glb/gltf tree in a local three.js page",
        description="Serve a page on 127.0.0.1 that plays the tree with three.js: the Wind "
                    "clip or the shader wind from the vertex data, orbit camera, ground, "
                    "levels of detail. Nothing is fetched from the network: three.js is "
                    "served from --three (in a TreeGen checkout, `npm ci` installs it). "
                    "Ctrl-C stops the server.")
    view.add_argument("file", metavar="FILE", help="the .glb (or .gltf) file to show")
    view.add_argument("--port", metavar="N", type=int, default=0,
                      help="the port to listen on (default 0: a free one; the URL is "
                           "printed)")
    view.add_argument("--no-browser", action="store_true",
                      help="only print the URL; do not open a web browser")
    view.add_argument("--three", metavar="DIR",
                      help="the folder of the npm package three (default: "
                           "$TREEGEN_THREE, else node_modules/three of the TreeGen "
                           "checkout, or of the current folder or one above it)")
    view.add_argument("--check", metavar="DIR",
                      help="run the page's self-checks: when the page (opened at the URL) "
                           "reports, write DIR/report.json and a PNG per case, then exit "
                           "(status 1 when a check failed); for tests")
    view.add_argument("--timeout", metavar="SECONDS", type=float, default=120.0,
                      help="with --check: how long to wait for the report (default 120)")
    view.add_argument("--verbose", action="store_true", help="log every request")

    par = sub.add_parser("params", help="describe every parameter: type, default, range, "
                                        "description")
    par.add_argument("--json", action="store_true", help="print JSON instead of text")
    return parser

