"""The plan of a ``generate`` run: everything checked before the first tree is built (preset,
parameters, seeds, names, formats, output folder, manifest path, existing files and their
records), so that a usage error writes nothing at all. No bpy here."""

from __future__ import annotations

import collections
import dataclasses
import os
import tempfile
from pathlib import Path

from ..formats import asset_catalogs, presets, records
from ..formats.tree_task import ASSET_OUTPUT, LEVEL_FORMATS, level_file_name
from ..core.clip_list import parse_clip_list
from ..core.params import ParameterError, TreeGrowthProperties, field_infos, field_kind
from .common import (DEFAULT_FORMATS, DEFAULT_PRESET_LABEL, FIELD_OPTIONS, FORMATS,
                     IMAGE_SUFFIX, MAX_PARAMS_BYTES, MAX_TREES, NAME_FIELDS, SWITCH_OPTIONS,
                     UsageError, fields_by_name, treegen_version, user_preset_dir)
from . import shards
from .values import parse_overrides, parse_seed_list, seed_list_text


@dataclasses.dataclass
class Tree:
    index: int
    seed: int
    name: str
    params: TreeGrowthProperties
    outputs: list            # [(format, Path)] still to write
    kept: list               # [(format, Path, records.SAME | records.NONE)] existing, kept
    conflicts: list = dataclasses.field(default_factory=list)
    # [(format, Path, differences)]: existing files made from other parameters; a tree
    # with any is not built (nothing of it is written)
    levels: dict = dataclasses.field(default_factory=dict)
    # --lod-files per-level: {Path: the level of detail that file holds}


@dataclasses.dataclass
class Plan:
    label: str
    source: str | None
    formats: list
    out: Path
    trees: list
    manifest: Path | None
    jobs: int
    force: bool
    quiet: bool
    verbose: bool
    generator: str = "TreeGen"
    # The whole run that ``trees`` are (a slice of): {"trees": count, "seeds": "1-20",
    # "name": pattern, "shard": "K/N" or None} - what shard manifests must agree on.
    run: dict = dataclasses.field(default_factory=dict)
    # --only-missing: the manifest entries of the trees it lists as done (not rebuilt,
    # listed again in this run's manifest), and that manifest's path.
    carried: list = dataclasses.field(default_factory=list)
    only_missing: Path | None = None
    cluster: str | None = None     # --cluster: a Dask scheduler's address, or local:N
    obstacles: list = dataclasses.field(default_factory=list)   # --obstacles: checked paths
    lod_files: str = "one"         # --lod-files: "one" file, or one file "per-level"
    asset_library: Path | None = None   # --asset-library: the folder of the asset files
    catalog: tuple | None = None   # and the species' catalog (UUID, path, simple name)


def load_base(args) -> tuple[TreeGrowthProperties, str, str | None]:
    """The parameters before overrides, a label for {preset}, and where they came from."""
    if args.preset is not None:
        try:
            path = presets.resolve_preset(args.preset, user_preset_dir())
            params = presets.load_preset(path)
        except presets.PresetError as err:
            raise UsageError(f"--preset: {err}") from None
        label = args.preset if presets.is_valid_id(args.preset) else path.stem
        return params, label, str(path)
    if args.params is not None:
        return load_params_file(Path(args.params)), Path(args.params).stem, args.params
    return TreeGrowthProperties(), DEFAULT_PRESET_LABEL, None


def load_params_file(path: Path) -> TreeGrowthProperties:
    """A JSON parameter file: an object of parameters, or a preset document (with a
    "params" key). Same rules as presets: unknown keys and wrong types are errors."""
    where = f"--params {str(path)!r}"
    try:
        doc, problems = presets.read_json(path, MAX_PARAMS_BYTES)
    except presets.PresetError as err:
        raise UsageError(f"--params: {err}") from None
    if problems:
        raise UsageError([f"{where}: {p}" for p in problems])
    if isinstance(doc, dict) and "params" in doc:
        try:
            return presets.load_preset(path)
        except presets.PresetError as err:
            raise UsageError(f"--params: {err}") from None
    try:
        return TreeGrowthProperties.from_dict(doc)
    except ParameterError as err:
        raise UsageError([f"{where}: {p}" for p in err.problems]) from None


def apply_overrides(base: TreeGrowthProperties, args) -> TreeGrowthProperties:
    data = base.to_dict()
    data.update(parse_overrides(args.overrides))
    for name in FIELD_OPTIONS:
        value = getattr(args, f"field_{name}")
        if value is not None and name != "seed":
            data[name] = value
    defaults = fields_by_name()
    for name in SWITCH_OPTIONS:
        if getattr(args, f"switch_{name}"):
            data[name] = not defaults[name].default
    try:
        return TreeGrowthProperties.from_dict(data)
    except ParameterError as err:
        raise UsageError(err.problems) from None


def check_image_files(params: TreeGrowthProperties) -> TreeGrowthProperties:
    """Image parameters (``*_image``: paths, "" for the generated texture) must name
    readable files - found now, not as a failure of every tree. Relative paths are made
    absolute, so worker processes and the manifest see the file that was checked."""
    changes, problems = {}, []
    for f in field_infos():
        value = getattr(params, f.name)
        if not f.name.endswith(IMAGE_SUFFIX) or field_kind(f) != "str" or not value:
            continue
        path = Path(value).expanduser()
        if not path.is_file() or not os.access(path, os.R_OK):
            problems.append(f"{f.name}: no readable image file {value!r}")
        else:
            changes[f.name] = str(path.resolve())
    if problems:
        raise UsageError(problems)
    return params.replace(**changes)


def plan_seeds(params: TreeGrowthProperties, args) -> list[int]:
    seed_field = fields_by_name()["seed"]
    lo, hi = seed_field.metadata["min"], seed_field.metadata["max"]
    if args.seeds is not None and (args.field_seed is not None or args.count is not None):
        raise UsageError("--seeds cannot be combined with --seed or --count")
    if args.seeds is not None:
        seeds = parse_seed_list(args.seeds)
        bad = sorted({s for s in seeds if not 1 <= s <= hi})
        if bad:
            raise UsageError(f"--seeds: {bad[:5]} outside [1, {hi}] (0 means 'from the "
                             "clock' and cannot be listed)")
        dupes = sorted(s for s, n in collections.Counter(seeds).items() if n > 1)
        if dupes:
            raise UsageError(f"--seeds: {dupes[:5]} listed more than once")
    else:
        base = args.field_seed if args.field_seed is not None else params.seed
        if not lo <= base <= hi:
            raise UsageError(f"--seed: {base} outside [{lo}, {hi}]")
        count = 1 if args.count is None else args.count
        if not 1 <= count <= MAX_TREES:
            raise UsageError(f"--count: {count} outside [1, {MAX_TREES}]")
        if base == 0:
            # From the clock, whether 0 came from --seed or from the parameters (--set
            # seed=0, a preset): the trees are named and recorded with the seeds used, so
            # each can be grown again. A clock seed leaves room for the whole --count.
            base = min(params.replace(seed=0).resolved_seed(), hi - count + 1)
        if base + count - 1 > hi:
            raise UsageError(f"--count: seeds {base}..{base + count - 1} go past {hi}")
        seeds = list(range(base, base + count))
    if len(seeds) > MAX_TREES:
        raise UsageError(f"{len(seeds)} trees requested; at most {MAX_TREES} per run")
    return seeds


def parse_formats(values) -> list[str]:
    formats = []
    for value in values or DEFAULT_FORMATS:
        for fmt in value.split(","):
            fmt = fmt.strip().lower().lstrip(".")
            if fmt not in FORMATS:
                raise UsageError(f"--format: {fmt!r} is not one of {', '.join(FORMATS)}")
            if fmt not in formats:
                formats.append(fmt)
    return formats


def tree_name(pattern: str, label: str, seed: int, index: int) -> str:
    try:
        name = pattern.format(preset=label, seed=seed, index=index)
    except KeyError as err:
        raise UsageError(f"--name {pattern!r}: unknown field {{{err.args[0]}}}; use "
                         + ", ".join("{" + n + "}" for n in NAME_FIELDS)) from None
    except (ValueError, IndexError, TypeError) as err:
        raise UsageError(f"--name {pattern!r}: {err}") from None
    if (not name or name in (".", "..") or name.startswith(".") or "/" in name
            or "\\" in name or "\0" in name or os.sep in name):
        raise UsageError(f"--name {pattern!r} gives {name!r}: a file name must not be empty, "
                         "start with '.' or contain a path separator")
    return name


def _nearest_existing(path: Path) -> Path:
    for candidate in [path, *path.parents]:
        if candidate.exists():
            return candidate
    return Path(path.anchor or ".")


def _probe_writable(folder: Path, what: str) -> None:
    """Check that files can be created in ``folder`` (by creating and removing one: as
    root, permission bits say nothing)."""
    if not folder.is_dir():
        raise UsageError(f"{what}: {str(folder)!r} is not a folder")
    try:
        fd, probe = tempfile.mkstemp(prefix=".treegen-probe-", dir=folder)
    except OSError as err:
        raise UsageError(f"{what}: cannot write in {str(folder)!r}: "
                         f"{err.strerror or err}") from None
    os.close(fd)
    os.unlink(probe)


def check_out_dir(out: Path, what: str = "--out") -> None:
    """Raise UsageError unless ``out`` is (or can be made as) a writable folder; nothing is
    created here (the folder is made just before the first tree)."""
    if out.exists():
        if not out.is_dir():
            raise UsageError(f"{what}: {str(out)!r} exists and is not a folder")
        _probe_writable(out, what)
        return
    ancestor = _nearest_existing(out.parent if out.parent != out else out)
    if not ancestor.is_dir():
        raise UsageError(f"{what}: cannot create {str(out)!r}: {str(ancestor)!r} is not a "
                         "folder")
    _probe_writable(ancestor, what)


def check_asset_library(folder: Path, label: str) -> tuple:
    """--asset-library: a writable folder (or one that can be made) whose catalog file, if
    it has one, TreeGen can merge into; the species' catalog (UUID, path, simple name)."""
    check_out_dir(folder, "--asset-library")
    try:
        asset_catalogs.read(folder / asset_catalogs.FILE_NAME)
    except asset_catalogs.CatalogError as err:
        raise UsageError(f"--asset-library: {err}; fix or move the file (TreeGen merges "
                         "its catalogs into it and will not overwrite it)") from None
    return asset_catalogs.species_catalog(label)


def asset_paths(folder: Path, name: str, params: TreeGrowthProperties) -> list:
    """[("asset", path)] of one task: the .blend file(s) in the asset library, named as the
    other outputs (a grove written per tree: one per tree)."""
    return [(fmt, path.with_suffix(".blend"))
            for fmt, path in output_paths(folder, name, [ASSET_OUTPUT], params)]


def check_manifest_path(manifest: Path) -> None:
    """The manifest's folder must exist or be creatable (it is made at the end)."""
    if manifest.is_dir():
        raise UsageError(f"--manifest: {str(manifest)!r} is a folder")
    ancestor = _nearest_existing(manifest.parent)
    if not ancestor.is_dir():
        raise UsageError(f"--manifest: cannot create {str(manifest)!r}: {str(ancestor)!r} "
                         "is not a folder")
    _probe_writable(ancestor, "--manifest")


def make_plan(args) -> Plan:
    if args.jobs < 1:
        raise UsageError(f"--jobs: {args.jobs} must be at least 1")
    if args.cluster is not None:
        if args.jobs != 1:
            raise UsageError("--cluster and --jobs exclude each other: the cluster's "
                             "workers build the trees")
        from . import cluster_address
        cluster_address.check(args.cluster)
    base, label, source = load_base(args)
    params = check_image_files(apply_overrides(base, args))
    obstacles = check_obstacle_files(getattr(args, "obstacles", None))
    seeds = plan_seeds(params, args)
    formats = parse_formats(args.formats)
    lod_files = getattr(args, "lod_files", "one")
    check_lod_files(lod_files, params, formats)
    check_usd_clips(params, formats)
    out = Path(args.out).expanduser()
    check_out_dir(out)
    library = getattr(args, "asset_library", None)
    library = Path(library).expanduser() if library is not None else None
    catalog = check_asset_library(library, label) if library is not None else None
    manifest = Path(args.manifest).expanduser() if args.manifest else None
    if manifest is not None:
        check_manifest_path(manifest)
    shard = shards.parse_shard(args.shard) if args.shard is not None else None
    named, seen = [], {}
    for index, seed in enumerate(seeds, start=1):
        name = tree_name(args.name, label, seed, index)
        if name in seen:
            raise UsageError(f"--name {args.name!r}: trees {seen[name]} and {index} would "
                             f"both be called {name!r} (add {{seed}} or {{index}})")
        seen[name] = index
        named.append((index, seed, name))
    run = {"trees": len(seeds), "seeds": seed_list_text(seeds), "name": args.name,
           "shard": shards.shard_text(shard)}
    # Every check above covers the whole run (so that every shard refuses the same
    # mistakes); the files of the other shards' trees are not looked at.
    named = [entry for entry in named if shards.in_shard(entry[0], shard)]
    carried, only_missing = [], None
    if args.only_missing is not None:
        only_missing = Path(args.only_missing).expanduser()
        done = shards.done_trees(only_missing, label=label, out=out, formats=formats,
                                 run=run, params=params, named=named)
        carried = [done[index] for index, _seed, _name in named if index in done]
        named = [entry for entry in named if entry[0] not in done]
    trees = []
    for index, seed, name in named:
        tree_params = params.replace(seed=seed)
        outputs, kept, conflicts = [], [], []
        levels = level_paths(out, name, formats, tree_params) if lod_files != "one" else {}
        paths = output_paths(out, name, formats, tree_params, levels)
        if library is not None:    # last: the asset writer gathers the scene into a collection
            paths += asset_paths(library, name, tree_params)
        for fmt, path in paths:
            if path.exists() and path.is_dir():
                raise UsageError(f"{str(path)!r} is a folder")
            if not path.exists() or args.force:
                outputs.append((fmt, path))
                continue
            # An existing file is kept when it was made from these parameters (or has no
            # record of what it was made from); made from others, it is a conflict.
            verdict, diffs = records.check(path, fmt, tree_params)
            if verdict == records.OTHER:
                conflicts.append((fmt, path, diffs))
            else:
                kept.append((fmt, path, verdict))
        if conflicts:
            outputs = []    # never a mix of files from two parameter sets under one name
        trees.append(Tree(index, seed, name, tree_params, outputs, kept, conflicts,
                          {path: level for (_fmt, level), path in levels.items()}))
    if manifest is not None and any(manifest.resolve() == p.resolve()
                                    for t in trees for p in _paths(t)):
        raise UsageError(f"--manifest {str(manifest)!r} is also an output file")
    if library is not None:
        check_asset_files_apart(trees)
    return Plan(label=label, source=source, formats=formats, out=out,
                trees=trees, manifest=manifest, jobs=args.jobs, force=args.force,
                quiet=args.quiet, verbose=args.verbose,
                generator=f"TreeGen {treegen_version() or ''}".strip(), run=run,
                carried=carried, only_missing=only_missing, cluster=args.cluster,
                obstacles=obstacles, lod_files=lod_files, asset_library=library,
                catalog=catalog)


def level_count(params: TreeGrowthProperties) -> int:
    """How many levels of detail a tree of ``params`` has: LOD0 to LOD<lod>, then the
    impostor (core/geometry/lod.py makes every level asked for)."""
    return 1 + params.lod + bool(params.impostor)


def check_lod_files(lod_files: str, params: TreeGrowthProperties, formats: list) -> None:
    """--lod-files per-level needs trees with levels, a format that can hold one level,
    and no grove written one file per tree (whose files are already one per tree)."""
    from ..core.grove import is_grove
    if lod_files == "one":
        return
    if level_count(params) < 2:
        raise UsageError("--lod-files per-level: the trees have one level of detail; add "
                         "some with --lod N or --set impostor=true")
    if not any(fmt in LEVEL_FORMATS for fmt in formats):
        raise UsageError(f"--lod-files per-level: none of the formats "
                         f"({', '.join(formats)}) is written per level; use "
                         f"{', '.join(LEVEL_FORMATS)}")
    if is_grove(params) and params.grove_files == "per_tree":
        raise UsageError("--lod-files per-level cannot be combined with grove_files "
                         "per_tree; write the grove as one file (grove_files=one)")


def check_usd_clips(params: TreeGrowthProperties, formats: list) -> None:
    """A USD file holds several clips only where Blender bundles its USD module (4.5 and
    later, blender/export/usd_clips.py): on other lines that is refused here, before any
    tree is built, rather than after the first tree of a batch."""
    usd = [fmt for fmt in formats if fmt.startswith("usd")]
    if not usd or len(parse_clip_list(params.animation_clips)) < 2:
        return
    from ..blender.export import usd_clips
    try:
        usd_clips.usd_module()
    except usd_clips.UsdClipsUnsupported as err:
        raise UsageError(f"--format {usd[0]} with animation_clips={params.animation_clips}: "
                         f"{err}") from None


def level_paths(out: Path, name: str, formats: list, params: TreeGrowthProperties) -> dict:
    """{(format, level): path} of the files ``--lod-files per-level`` writes:
    ``<name>_LOD<level>.<fmt>`` for every level and every format of LEVEL_FORMATS."""
    return {(fmt, level): out / level_file_name(name, level, fmt)
            for fmt in formats if fmt in LEVEL_FORMATS
            for level in range(level_count(params))}


def output_paths(out: Path, name: str, formats: list, params: TreeGrowthProperties,
                 levels: dict | None = None) -> list:
    """[(format, path)] of one task: ``<name>.<fmt>``, or for a grove exported one file per
    tree ``<name>_<i>.<fmt>``, i from 1; a format in ``levels`` (level_paths) its files
    per level instead."""
    from ..core.grove import grove_places, is_grove
    if levels:
        return [(fmt, levels[fmt, level]) if (fmt, level) in levels else (fmt, path)
                for fmt, path in output_paths(out, name, formats, params)
                for level in (range(level_count(params)) if (fmt, 0) in levels else [0])]
    if is_grove(params) and params.grove_files == "per_tree":
        count = len(grove_places(params))
        return [(fmt, out / f"{name}_{i}.{fmt}") for fmt in formats
                for i in range(1, count + 1)]
    return [(fmt, out / f"{name}.{fmt}") for fmt in formats]


def check_obstacle_files(text: str | None) -> list:
    """--obstacles: every file read now (a bad one is a usage error before anything is
    built); the absolute paths the workers read again."""
    if text is None:
        return []
    from ..formats.obstacle_files import ObstacleFileError, read_obstacles
    paths = [Path(p.strip()).expanduser() for p in text.split(",") if p.strip()]
    if not paths:
        raise UsageError("--obstacles: name at least one mesh file")
    try:
        read_obstacles(paths)
    except ObstacleFileError as err:
        raise UsageError(str(err)) from None
    return [str(p.resolve()) for p in paths]


def check_asset_files_apart(trees: list) -> None:
    """An asset file must not be another output (--format blend into the same folder)."""
    for tree in trees:
        entries = tree.outputs + tree.kept + tree.conflicts
        assets = {e[1].resolve() for e in entries if e[0] == ASSET_OUTPUT}
        for entry in entries:
            if entry[0] != ASSET_OUTPUT and entry[1].resolve() in assets:
                raise UsageError(f"--asset-library: {str(entry[1])!r} would be both the "
                                 f"{entry[0]} file and the asset file; choose another "
                                 "--out or --asset-library")


def _paths(tree: Tree) -> list:
    return [entry[1] for entry in tree.outputs + tree.kept + tree.conflicts]

