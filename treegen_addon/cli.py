"""``treegen``: grow trees headless and export them (glTF, FBX, .blend).

    blender -b -c treegen generate --preset broadleaf --count 50 --format glb,fbx --out out/trees
    python -m treegen_addon generate --set max_iteration_count=14 --seeds 1-8 --jobs 2
    treegen presets
    treegen params --json

One argparse definition serves every door: ``bpy.utils.register_cli_command("treegen",
main)`` (registered with the extension, so ``blender -b -c treegen ...`` works once it is
enabled), ``python -m treegen_addon ...`` in a Python that has the ``bpy`` module, and the
``treegen`` console command that ``pip install .`` (pyproject.toml) puts into such a Python
(``__main__.console``). The
parameter-facing options (``--set``'s fields and value kinds, ``--seed``, ``--lod``,
``--max-bones``, ``--no-wind``, and the ``params`` listing) are generated from the
TreeGrowthProperties dataclass, so a new parameter needs no change here.

Exit status: 0 when every tree was written (or kept: an existing file is never replaced
without ``--force``), 1 when some trees failed or were in conflict with existing files made
from other parameters (records.py; the others are still written and the failures listed),
2 for a usage error - and then nothing at all is written, because every
input (preset, parameters, seeds, names, formats, output folder, manifest path) is checked
before the first tree is built.
"""

from __future__ import annotations

import argparse
import collections
import dataclasses
import difflib
import json
import os
import sys
import tempfile
import time
from pathlib import Path

from . import presets, records
from .core.numbers import json_params, number_text
from .core.params import (ParameterError, TreeGrowthProperties, field_infos, field_kind,
                          range_text)
from .files import atomic_write

PROG = "treegen"
DEFAULT_NAME = "{preset}_{seed}"
DEFAULT_FORMATS = ("glb",)
FORMATS = ("glb", "gltf", "fbx", "blend")     # the same as export.FORMATS (no bpy here)
DEFAULT_PRESET_LABEL = "default"
NAME_FIELDS = ("preset", "seed", "index")
MAX_TREES = 100_000
MAX_PARAMS_BYTES = presets.MAX_PRESET_BYTES
IMAGE_SUFFIX = "_image"       # parameters holding an image path ("" = generated texture)

# Parameters with an option of their own; the help text, type and range come from the
# field. Everything else is reachable with --set FIELD=VALUE.
FIELD_OPTIONS = {"seed": "--seed", "lod": "--lod", "max_bones": "--max-bones"}
# Bool parameters with a switch of their own, which sets the opposite of the default.
SWITCH_OPTIONS = {"wind_enabled": "--no-wind", "shader_wind": "--shader-wind"}

KIND_METAVAR = {"bool": "true|false", "int": "INT", "float": "NUMBER", "vector": "X,Y,Z",
                "str": "TEXT"}
KIND_TEXT = {"bool": "true or false (also yes/no, on/off, 1/0)", "int": "a whole number",
             "float": "a number", "vector": "three numbers x,y,z", "str": "text",
             "choice": "one of the parameter's choices"}
TRUE_WORDS = {"true", "yes", "on", "1"}
FALSE_WORDS = {"false", "no", "off", "0"}


class UsageError(Exception):
    """Bad input found before anything was written (exit status 2)."""

    def __init__(self, problems):
        self.problems = [problems] if isinstance(problems, str) else list(problems)
        super().__init__("; ".join(self.problems))


# --- the parser, generated where it touches parameters ---------------------------------------

def _fields() -> dict:
    return {f.name: f for f in field_infos()}


def _default_text(f) -> str:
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
    text += f"; parameter {f.name}, default {_default_text(f)}"
    return text.replace("%", "%%")  # argparse formats help with %


def _metavar(f) -> str:
    """How a --set value is written: a choice lists its choices, other kinds their shape."""
    if field_kind(f) == "choice":
        return "|".join(f.metadata["choices"])
    return KIND_METAVAR[field_kind(f)]


def _set_epilog() -> str:
    lines = ["parameters for --set FIELD=VALUE (treegen params describes them):"]
    for f in field_infos():
        lines.append(f"  {f.name}={_metavar(f)}")
    return "\n".join(lines)


def build_parser() -> argparse.ArgumentParser:
    fields = _fields()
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
    gen.add_argument("--force", action="store_true",
                     help="replace existing files (default: keep those made from the same "
                          "parameters, report others as conflicts)")
    gen.add_argument("--manifest", metavar="FILE",
                     help="write a JSON record of every output: files, preset, seed, all "
                          "parameters, counts, bytes, seconds")
    gen.add_argument("--quiet", action="store_true",
                     help="no progress lines; only failures and errors")
    gen.add_argument("--verbose", action="store_true",
                     help="let Blender and the exporters print their own messages")

    pre = sub.add_parser("presets", help="list the built-in and user presets, one per line")
    pre.add_argument("--json", action="store_true", help="print JSON instead of text")

    par = sub.add_parser("params", help="describe every parameter: type, default, range, "
                                        "description")
    par.add_argument("--json", action="store_true", help="print JSON instead of text")
    return parser


# --- values ---------------------------------------------------------------------------------

def parse_value(f, text: str):
    """A --set value as the field's kind wants it (JSON-like: vectors as lists)."""
    kind = field_kind(f)
    raw = text.strip()
    try:
        if kind == "bool":
            word = raw.lower()
            if word in TRUE_WORDS:
                return True
            if word in FALSE_WORDS:
                return False
            raise ValueError
        if kind == "int":
            return int(raw, 10)
        if kind == "float":
            return float(raw)
        if kind == "vector":
            parts = [p.strip() for p in raw.split(",")]
            if len(parts) != 3:
                raise ValueError
            return [float(p) for p in parts]
        return text
    except ValueError:
        raise UsageError(f"--set {f.name}={text}: expected {KIND_TEXT[kind]}") from None


def parse_overrides(items) -> dict:
    fields = _fields()
    values, problems = {}, []
    for item in items:
        name, sep, text = item.partition("=")
        name = name.strip()
        if not sep or not name:
            problems.append(f"--set {item!r}: expected FIELD=VALUE")
            continue
        if name not in fields:
            close = difflib.get_close_matches(name, list(fields), n=3)
            hint = f" (did you mean {', '.join(close)}?)" if close else ""
            problems.append(f"--set {name}: unknown parameter{hint}; `{PROG} params` lists "
                            "them")
            continue
        try:
            values[name] = parse_value(fields[name], text)
        except UsageError as err:
            problems.extend(err.problems)
    if problems:
        raise UsageError(problems)
    return values


def parse_seed_list(text: str) -> list[int]:
    """'1,2,5-9' -> [1, 2, 5, 6, 7, 8, 9]."""
    seeds, problems = [], []
    for item in text.split(","):
        item = item.strip()
        lo, sep, hi = item.partition("-")
        try:
            if sep:
                a, b = int(lo, 10), int(hi, 10)
                if a > b:
                    problems.append(f"--seeds: range {item!r} runs backwards")
                    continue
                if b - a >= MAX_TREES:
                    problems.append(f"--seeds: range {item!r} has more than {MAX_TREES} seeds")
                    continue
                seeds.extend(range(a, b + 1))
            else:
                seeds.append(int(item, 10))
        except ValueError:
            problems.append(f"--seeds: {item!r} is not a seed or a range A-B")
    if problems:
        raise UsageError(problems)
    if not seeds:
        raise UsageError("--seeds: no seeds given")
    return seeds


# --- the plan: everything checked before the first tree -----------------------------------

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


def _user_preset_dir():
    """The installed extension's user preset folder; None (the presets module's default)
    when running from a source checkout - without importing bpy, so that usage errors
    are reported before Blender starts."""
    if presets.extension_package() is None:
        return None
    from .ui.preset_paths import user_preset_dir
    return user_preset_dir()


def load_base(args) -> tuple[TreeGrowthProperties, str, str | None]:
    """The parameters before overrides, a label for {preset}, and where they came from."""
    if args.preset is not None:
        try:
            path = presets.resolve_preset(args.preset, _user_preset_dir())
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
    fields = _fields()
    for name in SWITCH_OPTIONS:
        if getattr(args, f"switch_{name}"):
            data[name] = not fields[name].default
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
    seed_field = _fields()["seed"]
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
        if base == 0:
            base = params.resolved_seed()
        count = 1 if args.count is None else args.count
        if not 1 <= count <= MAX_TREES:
            raise UsageError(f"--count: {count} outside [1, {MAX_TREES}]")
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


def check_out_dir(out: Path) -> None:
    """Raise UsageError unless ``out`` is (or can be made as) a writable folder; nothing is
    created here (the folder is made just before the first tree)."""
    if out.exists():
        if not out.is_dir():
            raise UsageError(f"--out: {str(out)!r} exists and is not a folder")
        _probe_writable(out, "--out")
        return
    ancestor = _nearest_existing(out.parent if out.parent != out else out)
    if not ancestor.is_dir():
        raise UsageError(f"--out: cannot create {str(out)!r}: {str(ancestor)!r} is not a "
                         "folder")
    _probe_writable(ancestor, "--out")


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
    base, label, source = load_base(args)
    params = check_image_files(apply_overrides(base, args))
    seeds = plan_seeds(params, args)
    formats = parse_formats(args.formats)
    out = Path(args.out).expanduser()
    check_out_dir(out)
    manifest = Path(args.manifest).expanduser() if args.manifest else None
    if manifest is not None:
        check_manifest_path(manifest)
    trees, seen = [], {}
    for index, seed in enumerate(seeds, start=1):
        name = tree_name(args.name, label, seed, index)
        if name in seen:
            raise UsageError(f"--name {args.name!r}: trees {seen[name]} and {index} would "
                             f"both be called {name!r} (add {{seed}} or {{index}})")
        seen[name] = index
        tree_params = params.replace(seed=seed)
        outputs, kept, conflicts = [], [], []
        for fmt in formats:
            path = out / f"{name}.{fmt}"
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
        trees.append(Tree(index, seed, name, tree_params, outputs, kept, conflicts))
    if manifest is not None and any(manifest.resolve() == p.resolve()
                                    for t in trees for p in _paths(t)):
        raise UsageError(f"--manifest {str(manifest)!r} is also an output file")
    return Plan(label=label, source=source, formats=formats, out=out,
                trees=trees, manifest=manifest, jobs=args.jobs, force=args.force,
                quiet=args.quiet, verbose=args.verbose,
                generator=f"TreeGen {_treegen_version() or ''}".strip())


def _paths(tree: Tree) -> list:
    return [entry[1] for entry in tree.outputs + tree.kept + tree.conflicts]


# --- running --------------------------------------------------------------------------------

def _require_bpy():
    try:
        import bpy  # noqa: F401
    except ImportError:
        raise UsageError("generate needs Blender: run `blender -b -c treegen generate ...` "
                         "with the extension enabled, or use a Python with the bpy module "
                         "(pip install bpy)") from None


def _can_spawn_bpy_workers() -> bool:
    """Worker processes need a Python that imports bpy. With the bpy module that is
    sys.executable; inside the Blender program (binary_path set) sys.executable is its
    bundled Python, which has no bpy, and multiprocessing cannot start Blender itself."""
    import bpy
    return not bpy.app.binary_path


def _task(tree: Tree, plan: Plan) -> dict:
    return {"index": tree.index, "name": tree.name, "preset": plan.label, "seed": tree.seed,
            "params": tree.params.to_dict(), "force": plan.force, "verbose": plan.verbose,
            "outputs": [(fmt, str(path)) for fmt, path in tree.outputs],
            "record": records.make_record(tree.params, plan.generator)}


def _kept_entry(fmt, path: Path, verdict: str) -> dict:
    return {"format": fmt, "path": str(path), "status": "skipped", "reason": "exists",
            "record": verdict, "bytes": path.stat().st_size}


def _conflict_entry(fmt, path: Path, diffs: list) -> dict:
    return {"format": fmt, "path": str(path), "status": "conflict",
            "reason": "made from other parameters", "bytes": path.stat().st_size,
            "differences": {name: {"file": old, "now": new} for name, old, new in diffs},
            "message": records.differences_text(diffs)}


class Progress:
    """One stderr line per tree: ``[3/50] broadleaf_3.glb  0.41 s  ETA 19 s``."""

    def __init__(self, total: int, to_build: int, jobs: int, quiet: bool):
        self.total, self.to_build, self.jobs, self.quiet = total, to_build, jobs, quiet
        self.done = self.built = 0
        self.started = time.perf_counter()

    def _eta(self) -> str:
        remaining = self.to_build - self.built
        if remaining <= 0 or self.built == 0:
            return ""
        per_tree = (time.perf_counter() - self.started) / self.built
        return f"  ETA {per_tree * remaining:.0f} s"

    def report(self, result: dict, built: bool) -> None:
        self.done += 1
        self.built += built
        files = " ".join(Path(f["path"]).name for f in result["files"]) or result["name"]
        if result["status"] == "failed":
            line = f"{files}  FAILED  {result.get('error', '')}"
        elif result["status"] == "conflict":
            line = f"{files}  CONFLICT  {_conflict_text(result)}"
        elif result["status"] == "skipped":
            same = all(f.get("record") == records.SAME for f in result["files"])
            line = f"{files}  skipped (" + (
                "exists, made from the same parameters)" if same
                else "exists; --force replaces it)")
        else:
            kept = [Path(f["path"]).name for f in result["files"] if f["status"] == "skipped"]
            written = " ".join(Path(f["path"]).name for f in result["files"]
                               if f["status"] == "written")
            line = f"{written}  {result['seconds']:.2f} s{self._eta()}"
            if kept:
                line += f"  (kept {' '.join(kept)})"
        if not self.quiet or result["status"] in ("failed", "conflict"):
            print(f"[{self.done}/{self.total}] {line}", file=sys.stderr, flush=True)


def _conflict_text(result: dict) -> str:
    """Why a tree is in conflict: how its existing files' parameters differ (files named
    when they differ in different ways)."""
    groups = {}
    for f in result["files"]:
        if f["status"] == "conflict":
            groups.setdefault(f["message"], []).append(Path(f["path"]).name)
    if len(groups) == 1:
        (message,) = groups
        text = f"made from other parameters ({message})"
    else:
        text = "; ".join(f"{' '.join(names)} made from other parameters ({message})"
                         for message, names in groups.items())
    return text + "; nothing written (--force replaces the files)"


def run_plan(plan: Plan) -> tuple[list, bool]:
    """Build and write every tree; (results by index, interrupted)."""
    from . import export
    plan.out.mkdir(parents=True, exist_ok=True)
    to_build = [t for t in plan.trees if t.outputs]
    progress = Progress(len(plan.trees), len(to_build), plan.jobs, plan.quiet)
    results = {}
    for tree in plan.trees:
        if not tree.outputs:
            results[tree.index] = {
                "index": tree.index, "name": tree.name, "preset": plan.label,
                "seed": tree.seed, "params": tree.params.to_dict(),
                "status": "conflict" if tree.conflicts else "skipped",
                "files": [_kept_entry(*k) for k in tree.kept]
                + [_conflict_entry(*c) for c in tree.conflicts]}
            progress.report(results[tree.index], built=False)

    def finish(tree, result):
        result["files"] = [_kept_entry(*k) for k in tree.kept] + result["files"]
        results[tree.index] = result
        progress.report(result, built=True)

    jobs = min(plan.jobs, len(to_build))
    if jobs > 1 and not _can_spawn_bpy_workers():
        print(f"{PROG}: --jobs {plan.jobs}: worker processes need a Python with the bpy "
              "module; inside Blender the trees are built one at a time", file=sys.stderr)
        jobs = 1
    interrupted = False
    ctrl_c = _CtrlC()
    try:
        if jobs <= 1:
            for tree in to_build:
                finish(tree, export.run_task(_task(tree, plan)))
                if ctrl_c.is_set():
                    raise KeyboardInterrupt
        else:
            _run_pool(to_build, plan, jobs, finish, ctrl_c)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        ctrl_c.restore()
    return [results[k] for k in sorted(results)], interrupted


class _CtrlC:
    """Ctrl-C during a batch: the first one lets the trees in progress finish (so every
    file on disk is complete and in the manifest) and stops the batch after them; a second
    one stops at once, as a KeyboardInterrupt."""

    def __init__(self):
        import signal
        self._signal = signal
        self._seen = False
        try:
            self._previous = signal.signal(signal.SIGINT, self._handle)
        except ValueError:   # not the main thread: leave Python's default in place
            self._previous = None

    def _handle(self, signum, frame):
        if self._seen:
            raise KeyboardInterrupt
        self._seen = True
        print(f"{PROG}: interrupted: finishing the trees in progress (Ctrl-C again to stop "
              "at once)", file=sys.stderr, flush=True)

    def is_set(self) -> bool:
        return self._seen

    def restore(self):
        if self._previous is not None:
            self._signal.signal(self._signal.SIGINT, self._previous)


def _run_pool(trees, plan: Plan, jobs: int, finish, ctrl_c) -> None:
    import concurrent.futures as cf
    import multiprocessing

    from . import worker
    context = multiprocessing.get_context("spawn")
    with cf.ProcessPoolExecutor(max_workers=jobs, mp_context=context,
                                initializer=worker.init) as pool:
        futures = {pool.submit(worker.run, _task(tree, plan)): tree for tree in trees}
        try:
            for future in cf.as_completed(futures):
                if future.cancelled():
                    continue
                tree = futures[future]
                try:
                    result = future.result()
                except Exception as err:  # a worker died (crash, out of memory)
                    result = {"index": tree.index, "name": tree.name, "preset": plan.label,
                              "seed": tree.seed, "params": tree.params.to_dict(),
                              "files": [], "status": "failed",
                              "error": f"worker process failed: {type(err).__name__}: {err}"}
                finish(tree, result)
                if ctrl_c.is_set():
                    for pending in futures:   # trees not started yet; running ones finish
                        pending.cancel()
            if ctrl_c.is_set():
                raise KeyboardInterrupt
        except KeyboardInterrupt:
            for future in futures:
                future.cancel()
            raise


def _treegen_version() -> str | None:
    """The extension's version (blender_manifest.toml beside the package), or the installed
    distribution's (pip install: pyproject.toml, the same number)."""
    try:
        import tomllib
        manifest = Path(__file__).resolve().parents[1] / "blender_manifest.toml"
        with open(manifest, "rb") as fh:
            return tomllib.load(fh).get("version")
    except (OSError, ValueError, ImportError):
        pass
    try:
        from importlib import metadata
        return metadata.version("treegen")
    except (ImportError, ValueError, metadata.PackageNotFoundError):
        return None


def write_manifest(plan: Plan, results: list, seconds: float, interrupted: bool,
                   argv: list) -> None:
    import bpy
    out_abs = plan.out.resolve()

    def rel(path: str) -> str:
        p = Path(path).resolve()
        return str(p.relative_to(out_abs)) if out_abs in p.parents else str(p)

    trees = []
    for r in results:
        entry = {k: r[k] for k in ("index", "name", "preset", "seed", "status") if k in r}
        entry["files"] = [dict(f, path=rel(f["path"])) for f in r["files"]]
        for key in ("error", "log_tail"):
            if key in r:
                entry[key] = r[key]
        entry["params"] = json_params(r["params"])
        if "counts" in r:
            entry["counts"] = r["counts"]
        entry["bytes"] = sum(f.get("bytes", 0) for f in r["files"])
        if "seconds" in r:
            entry["seconds"] = r["seconds"]
        trees.append(entry)
    doc = {
        "generator": f"TreeGen {_treegen_version() or ''}".strip(),
        "blender": bpy.app.version_string,
        "command": [PROG, *argv],
        "preset": plan.label,
        "source": plan.source,
        "out": str(out_abs),
        "formats": plan.formats,
        "summary": _summary(results, seconds, interrupted),
        "trees": trees,
    }
    _atomic_write_text(plan.manifest, json.dumps(doc, indent=2, allow_nan=False) + "\n")


def _summary(results, seconds, interrupted) -> dict:
    count = {s: sum(r["status"] == s for r in results) for s in ("written", "skipped", "failed")}
    count["conflicts"] = sum(r["status"] == "conflict" for r in results)
    return {"trees": len(results), **count, "seconds": round(seconds, 3),
            "interrupted": interrupted}


def _atomic_write_text(path: Path, text: str) -> None:
    atomic_write(path, text.encode("utf-8"))


def cmd_generate(args, argv) -> int:
    plan = make_plan(args)
    _require_bpy()
    started = time.perf_counter()
    results, interrupted = run_plan(plan)
    seconds = time.perf_counter() - started
    if plan.manifest is not None:
        write_manifest(plan, results, seconds, interrupted, argv)
    summary = _summary(results, seconds, interrupted)
    failed = [r for r in results if r["status"] == "failed"]
    conflicts = [r for r in results if r["status"] == "conflict"]
    if not plan.quiet or failed or conflicts or interrupted:
        print(f"{PROG}: {summary['trees']} of {len(plan.trees)} trees in {seconds:.1f} s: "
              f"{summary['written']} written, {summary['skipped']} skipped, "
              f"{summary['failed']} failed"
              + (f", {len(conflicts)} in conflict" if conflicts else "")
              + ("; interrupted" if interrupted else ""), file=sys.stderr)
    for r in failed:
        print(f"{PROG}: failed: {r['name']} (seed {r['seed']}): {r.get('error', '')}",
              file=sys.stderr)
        if r.get("log_tail"):
            print("  " + r["log_tail"].replace("\n", "\n  "), file=sys.stderr)
    for r in conflicts:
        print(f"{PROG}: conflict: {r['name']} (seed {r['seed']}): {_conflict_text(r)}, or "
              "choose another --out or --name", file=sys.stderr)
    if interrupted:
        return 130
    return 1 if failed or conflicts else 0


# --- listings -------------------------------------------------------------------------------

def cmd_presets(args) -> int:
    infos = presets.list_presets(_user_preset_dir())
    if args.json:
        print(json.dumps([{"id": i.id, "name": i.name, "description": i.description,
                           "builtin": i.builtin, "path": str(i.path), "error": i.error}
                          for i in infos], indent=2))
        return 0
    width = max([len(i.id) for i in infos] + [2])
    for i in infos:
        kind = "built-in" if i.builtin else "user"
        text = f"error: {i.error}" if i.error else (
            i.name + (f" - {i.description}" if i.description else ""))
        print(f"{i.id:<{width}}  {kind:<8}  {text}")
    return 0


def parameter_table() -> list[dict]:
    """Every parameter as the `params` command prints it (from the dataclass)."""
    rows = []
    for f in field_infos():
        default = f.default
        rows.append({
            "name": f.name, "type": field_kind(f),
            "default": list(default) if isinstance(default, tuple) else default,
            "min": f.metadata.get("min"), "max": f.metadata.get("max"),
            "choices": list(f.metadata["choices"] or ()),
            "unit": f.metadata.get("unit") or "", "section": f.metadata.get("section"),
            "description": f.metadata.get("doc"), "seed_name": f.metadata.get("seed_name"),
            "option": FIELD_OPTIONS.get(f.name) or SWITCH_OPTIONS.get(f.name)
            or f"--set {f.name}={_metavar(f)}",
        })
    return rows


def cmd_params(args) -> int:
    rows = parameter_table()
    if args.json:
        print(json.dumps({"parameters": rows}, indent=2, allow_nan=False))
        return 0
    section = None
    for row, f in zip(rows, field_infos()):
        if row["section"] != section:
            section = row["section"]
            print(f"\n{section}" if row is not rows[0] else section)
        rng = range_text(f)
        print(f"  {row['name']}  {row['type']}  default {_default_text(f)}"
              + (f"  range {rng}" if rng else ""))
        print(f"      {row['description']}")
    return 0


# --- entry ----------------------------------------------------------------------------------

def main(argv=None) -> int:
    """The command: ``main(["generate", "--preset", "broadleaf", ...])`` -> exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exit_:  # argparse: --help (0) or a usage error (2)
        return exit_.code if isinstance(exit_.code, int) else 2
    try:
        if args.command == "generate":
            return cmd_generate(args, argv)
        if args.command == "presets":
            return cmd_presets(args)
        return cmd_params(args)
    except UsageError as err:
        for problem in err.problems:
            print(f"{PROG} {args.command}: error: {problem}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # `treegen params | head`
        return 0


__all__ = ["main", "build_parser", "parse_value", "parse_overrides", "parse_seed_list",
           "parameter_table", "UsageError"]
