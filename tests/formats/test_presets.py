"""Presets: the built-in species grow the shapes they claim, and preset files are read,
written and refused safely.

The shape facts are measured on the grown mesh (``model.mesh.positions``, metres, Z up) over
a few seeds, so a change in the core that turns the conifer into a ball fails here.
"""

from __future__ import annotations

import ast
import json
import os
import statistics
from pathlib import Path

import numpy as np
import pytest

from treegen_addon.formats import presets
from treegen_addon.core import BEGIN, END, FROND, TreeGrowthProperties, build_tree
from treegen_addon.core.params import ParameterError

SPECIES = ("lab_tree", "broadleaf", "conifer", "weeping", "shrub", "oak", "maple", "birch",
           "aspen", "weeping_willow", "spruce", "pine", "fir", "poplar", "palm",
           "cherry_blossom", "dead_tree", "bush")
CONIFERS = ("conifer", "spruce", "fir")
BONE_BUDGET = 400   # a preset above this many bones must set max_bones
# Triangles: the full-detail mesh (twigs and small leaves for close-ups) at most CLOSE_UP;
# its first level of detail (cluster cards again, core/geometry/lod.py) at most GAME, the budget of a
# tree in a game scene.
CLOSE_UP_TRIANGLES = 150_000
GAME_TRIANGLES = 60_000
SEEDS = (1, 2, 3)
SLICES = 20
_models: dict = {}


def grown(preset_id: str, seed: int):
    key = (preset_id, seed)
    if key not in _models:
        _models[key] = build_tree(presets.load_preset(preset_id).replace(seed=seed))
    return _models[key]


def shape(model) -> dict:
    """Silhouette numbers of a grown tree.

    width: the larger side of the horizontal bounding box; widest_at: centre of the
    horizontal slice (of 20) with the largest bounding-box side, as a fraction of height;
    top_width: largest slice width in the top third; hanging: share of the tips of
    non-trunk branches lying more than 5% of the height below their branch's start."""
    pos = model.mesh.positions.astype(np.float64)
    z0, z1 = pos[:, 2].min(), pos[:, 2].max()
    height = z1 - z0
    width = max(np.ptp(pos[:, 0]), np.ptp(pos[:, 1]))
    k = np.clip(((pos[:, 2] - z0) / height * SLICES).astype(int), 0, SLICES - 1)
    slices = np.array([max(np.ptp(pos[k == i, 0]), np.ptp(pos[k == i, 1])) if (k == i).any()
                       else 0.0 for i in range(SLICES)])
    n, b = model.nodes, model.branches
    tips = np.flatnonzero(n.type == END)
    tips = tips[b.parent_node[n.branch[tips]] >= 0]
    start_z = n.position[b.begin[n.branch[tips]], 2]
    return {
        "height": height,
        "width": width,
        "w_h": width / height,
        "widest_at": (int(np.argmax(slices)) + 0.5) / SLICES,
        "top_width": slices[int(SLICES * 2 / 3):].max(),
        "below_half": float((pos[:, 2] < z0 + height / 2).mean()),
        "hanging": float((n.position[tips, 2] < start_z - 0.05 * height).mean())
                   if len(tips) else 0.0,
        "leaves_hanging": _leaves_hanging(model, 0.05 * height),
        "roots": int((b.parent_node < 0).sum()),
        "branches": model.stats["branches"],
        "fronds": model.stats["fronds"],
        "nodes": model.stats["nodes"],
        "seconds": model.stats["core_seconds"],
    }


def _leaves_hanging(model, drop: float) -> float:
    """Share of fronds whose lowest leaf-card point lies more than ``drop`` below the start
    of the branch the frond grows on."""
    n, mesh = model.nodes, model.mesh
    uids = np.flatnonzero(n.type == FROND)
    if len(uids) == 0:
        return 0.0
    on_frond = n.type[mesh.vertex_node] == FROND
    lowest = np.full(len(n), np.inf)
    np.minimum.at(lowest, mesh.vertex_node[on_frond], mesh.positions[on_frond, 2])
    start_z = n.position[model.branches.begin[n.branch[uids]], 2]
    return float((lowest[uids] < start_z - drop).mean())


def shapes(preset_id):
    return [shape(grown(preset_id, s)) for s in SEEDS]


# --- the built-ins -----------------------------------------------------------------------------

def test_the_species_are_built_in(tmp_path):
    infos = {i.id: i for i in presets.list_presets(user_dir=tmp_path)}
    assert set(SPECIES) <= set(infos)
    for info in infos.values():
        assert info.builtin and info.error is None
        assert info.path.parent == presets.builtin_dir()
        assert info.name and info.description


@pytest.mark.parametrize("preset_id", sorted(p.stem for p in presets.builtin_dir().glob("*.json")))
def test_every_builtin_loads_validates_and_builds_within_budget(preset_id):
    doc = json.loads((presets.builtin_dir() / f"{preset_id}.json").read_text("utf-8"))
    assert set(doc) == {"name", "description", "params"}
    params = presets.load_preset(preset_id)
    assert params.validate() is params
    assert TreeGrowthProperties.from_dict(doc["params"]) == params
    for seed in SEEDS:
        model = grown(preset_id, seed)
        assert model.mesh.vertex_count > 0 and model.bones.names
        assert model.stats["nodes"] < 15_000
        assert model.stats["core_seconds"] < 5.0  # ~0.2 s at most; loose for slow machines
        # Game-ready: a bone count an engine takes, or a budget that enforces one.
        assert len(model.bones) <= BONE_BUDGET or 0 < params.max_bones <= BONE_BUDGET
        assert model.mesh.triangle_count < CLOSE_UP_TRIANGLES
        distant = build_tree(params.replace(seed=seed, lod=1)).lods[0]
        assert distant.triangle_count < GAME_TRIANGLES


def test_lab_tree_is_the_seed_demo_tree():
    assert presets.load_preset("lab_tree") == TreeGrowthProperties()


def test_broadleaf_has_a_wide_crown_about_mid_height():
    for m in shapes("broadleaf"):
        assert 8.0 <= m["height"] <= 16.0
        assert m["w_h"] > 0.5, m
        assert 0.4 <= m["widest_at"] <= 0.65, m     # ovoid (the species card)
        assert m["below_half"] < 0.5, m  # the mass is up in the crown, not along the trunk
    assert grown("broadleaf", 1).nodes.dimensions[0, 0] >= 0.4  # a thick trunk (radius, m)


@pytest.mark.parametrize("preset_id", ["weeping", "weeping_willow"])
def test_weeping_leaves_hang_below_where_their_branch_starts(preset_id):
    weeping = shapes(preset_id)
    others = shapes("broadleaf") + shapes("oak") + shapes("poplar") + shapes("spruce")
    for m in weeping:
        assert m["leaves_hanging"] >= 0.5, m
    assert (min(m["leaves_hanging"] for m in weeping)
            > 1.2 * max(m["leaves_hanging"] for m in others))
    for seed in SEEDS:  # the curtains stop above the ground
        assert grown(preset_id, seed).mesh.positions[:, 2].min() > -0.05


def test_shrub_is_low_and_multi_stemmed():
    for m in shapes("shrub"):
        assert m["roots"] >= 4
        assert 0.8 <= m["height"] < 3.0
        assert m["w_h"] > 0.6
        assert m["fronds"] > 100  # dense leaves
    tallest_shrub = max(m["height"] for m in shapes("shrub"))
    assert tallest_shrub < 0.5 * min(m["height"] for m in shapes("lab_tree"))


def trunk_reaches_the_apex(model) -> bool:
    """The highest point of the wood is on the first trunk (branch 0)."""
    n = model.nodes
    wood = n.type != FROND
    return n.branch[wood][np.argmax(n.position[wood, 2])] == 0


@pytest.mark.parametrize("preset_id", CONIFERS)
def test_conifers_are_cones_led_by_their_trunk(preset_id):
    for seed in SEEDS:
        m, model = shape(grown(preset_id, seed)), grown(preset_id, seed)
        assert m["widest_at"] < 0.45, m
        assert m["top_width"] < 0.5 * m["width"], m
        assert 0.35 < m["w_h"] < 0.9, m
        assert trunk_reaches_the_apex(model)
        assert model.params.leaf_kind in ("spruce", "fir", "douglas")   # needles


def test_the_poplar_is_a_narrow_column():
    for m in shapes("poplar"):
        assert m["w_h"] < 0.3, m
        assert m["height"] > 12.0, m


@pytest.mark.parametrize("preset_id", ["oak", "cherry_blossom"])
def test_spreading_species_are_as_wide_as_tall(preset_id):
    for m in shapes(preset_id):
        assert m["w_h"] > 0.6, m
        assert m["widest_at"] > 0.2, m   # a crown on a trunk, not a heap on the ground


def test_maple_is_a_low_autumn_dome():
    for m in shapes("maple"):
        assert 0.8 < m["w_h"] < 1.4, m      # a Japanese maple's dome (the species card)
        assert m["height"] < 10.0, m
    assert grown("maple", 1).params.leaf_tint == "autumn"


def test_birch_is_slender_white_and_led_by_its_trunk():
    for seed in SEEDS:
        model = grown("birch", seed)
        assert trunk_reaches_the_apex(model)
        assert shape(model)["w_h"] < 0.5
        assert model.nodes.dimensions[0, 0] <= 0.25
        assert model.params.bark_kind == "birch"


def test_pine_carries_whorls_of_branches_in_a_rounded_crown_above_a_long_bare_bole():
    for seed in SEEDS:
        model = grown("pine", seed)
        n = model.nodes
        z = n.position[:, 2]
        assert z[n.type == FROND].min() > 0.33 * z.max()          # a long bare bole
        limbs = np.flatnonzero((n.type == BEGIN) & (n.order == 1))
        _, per_node = np.unique(n.parent[limbs], return_counts=True)
        assert (per_node >= 3).sum() >= 5                         # whorls up the crown
        m = shape(model)
        # A mature pine's crown: rounded, as wide high up as lower down, not a cone.
        assert m["top_width"] > 0.7 * m["width"] and m["widest_at"] > 0.5
        assert model.params.bark_kind == "scots" and model.params.leaf_kind == "tufts"


def test_palm_is_one_trunk_crowned_with_fronds():
    for seed in SEEDS:
        model = grown("palm", seed)
        n = model.nodes
        assert model.stats["branches"] == 1
        z = n.position[:, 2]
        assert (z[n.type == FROND] > 0.7 * z.max()).all()
        assert model.mesh.material_index.sum() > 40 * 8   # several cards per frond


def test_dead_tree_has_no_leaves():
    for seed in SEEDS:
        model = grown("dead_tree", seed)
        assert model.stats["fronds"] == 0 and (model.mesh.material_index == 0).all()
        assert model.stats["branches"] > 12


def test_bush_is_a_low_dome_of_many_stems():
    for m in shapes("bush"):
        assert m["roots"] >= 8
        assert m["height"] < 2.5
        assert m["w_h"] > 0.8, m


def test_species_differ_in_size():
    height = {p: statistics.median(m["height"] for m in shapes(p)) for p in SPECIES}
    assert height["shrub"] < height["lab_tree"] < height["weeping"] < height["conifer"]
    assert height["lab_tree"] < height["broadleaf"]


# --- malformed files ---------------------------------------------------------------------------

def write(folder, name, text):
    path = folder / name
    path.write_text(text, encoding="utf-8")
    return path


def problems_of(call):
    with pytest.raises(presets.PresetError) as info:
        call()
    assert isinstance(info.value, ParameterError) and isinstance(info.value, ValueError)
    return info.value


def test_bad_json_names_the_file(tmp_path):
    path = write(tmp_path, "broken.json", '{"params": {"seed": 3,}}')
    err = problems_of(lambda: presets.load_preset(path))
    assert str(path) in str(err) and err.path == path
    assert "invalid JSON" in str(err) and "line 1" in str(err)


@pytest.mark.parametrize("text, expected", [
    ("[1, 2]", "must be a JSON object"),
    ('"params"', "must be a JSON object"),
    ('{"name": "x"}', "params: missing"),
    ('{"params": [1]}', "params: expected an object"),
    ('{"params": {}, "params2": {}}', "params2: unknown top-level key"),
    ('{"params": {"seed": NaN}}', "NaN"),
    ('{"params": {"seed": 1, "seed": 2}}', "seed: duplicate key"),
])
def test_a_malformed_document_is_refused(tmp_path, text, expected):
    path = write(tmp_path, "bad.json", text)
    err = problems_of(lambda: presets.load_preset(path))
    assert expected in str(err) and str(path) in str(err)


def test_every_problem_of_a_file_is_listed(tmp_path):
    path = write(tmp_path, "many.json", json.dumps({
        "name": 7,
        "description": "several mistakes at once",
        "params": {
            "leaf_count": 12,                       # unknown key
            "max_iteration_count": "21",            # wrong type
            "include_fronds": 1,                    # wrong type (no int -> bool)
            "growth_dir": [0, 1],                   # wrong shape
            "two_split_chance": 150.0,              # out of range
            "branch_resolution": 2,                 # out of range
            "min_split_iteration": 9, "max_split_iteration": 3,   # inconsistent
        },
    }))
    err = problems_of(lambda: presets.load_preset(path))
    text = str(err)
    assert text.startswith(f"preset file {str(path)!r}")
    for needle in ("name: expected a string", "leaf_count: unknown parameter",
                   "max_iteration_count: expected int", "include_fronds: expected bool",
                   "growth_dir: expected a list of 3 numbers", "two_split_chance: 150 is",
                   "branch_resolution: 2", "min_split_iteration (9) must not exceed"):
        assert needle in text
    assert len(err.problems) == 8


def test_an_out_of_range_value_alone(tmp_path):
    write(tmp_path, "tall.json", '{"params": {"max_iteration_count": 1000}}')
    err = problems_of(lambda: presets.load_preset("tall", user_dir=tmp_path))
    assert err.problems == ["params.max_iteration_count: 1000 is outside the allowed range "
                            "[1, 400]"]
    assert "tall.json" in str(err)


def test_a_file_over_the_size_limit_is_refused_unread(tmp_path):
    path = tmp_path / "huge.json"
    body = '{"params": {}}'
    path.write_text(body + " " * (presets.MAX_PRESET_BYTES + 1 - len(body)))
    assert path.stat().st_size == presets.MAX_PRESET_BYTES + 1
    err = problems_of(lambda: presets.load_preset(path))
    assert "limited to" in str(err) and str(path) in str(err)
    path.write_text(body + " " * (presets.MAX_PRESET_BYTES - len(body)))  # exactly at the limit
    assert presets.load_preset(path) == TreeGrowthProperties()


def test_unknown_id_lists_what_exists(tmp_path):
    presets.save_preset("mine", TreeGrowthProperties(seed=4), user_dir=tmp_path)
    err = problems_of(lambda: presets.load_preset("baobab", user_dir=tmp_path))
    assert "unknown preset 'baobab'" in str(err)
    for preset_id in SPECIES + ("mine",):
        assert preset_id in str(err)


def test_a_broken_user_file_is_listed_with_its_error(tmp_path):
    write(tmp_path, "broken.json", "{")
    info = {i.id: i for i in presets.list_presets(tmp_path)}["broken"]
    assert not info.builtin and info.error and "invalid JSON" in info.error


def test_check_params_lists_a_preset_that_would_not_load_with_the_load_error(tmp_path):
    write(tmp_path, "leafy.json", '{"params": {"leaf_colour": 3, "seed": "x"}}')
    plain = {i.id: i for i in presets.list_presets(tmp_path)}["leafy"]
    assert plain.error is None                 # the shape is fine: the quick listing
    checked = {i.id: i for i in presets.list_presets(tmp_path, check_params=True)}
    err = problems_of(lambda: presets.load_preset("leafy", user_dir=tmp_path))
    assert checked["leafy"].error == str(err)
    assert "params.leaf_colour: unknown parameter" in str(err) and "params.seed" in str(err)
    assert (checked["leafy"].name, checked["leafy"].builtin) == ("Leafy", False)
    assert [i.id for i in checked.values() if i.error] == ["leafy"]   # built-ins load


def test_ignored_user_files_names_misnamed_and_shadowing_files(tmp_path):
    assert presets.ignored_user_files(tmp_path / "none") == []
    write(tmp_path, "Oak Tree.json", '{"params": {}}')
    write(tmp_path, "conifer.json", '{"params": {}}')
    write(tmp_path, "fine.json", '{"params": {}}')
    write(tmp_path, "readme.txt", "x")
    ignored = presets.ignored_user_files(tmp_path)
    assert [p.name for p, _ in ignored] == ["Oak Tree.json", "conifer.json"]
    assert ignored[0][1].startswith(f"preset file {str(tmp_path / 'Oak Tree.json')!r}: "
                                    "invalid preset id 'Oak Tree'")
    assert "'conifer' is the id of a built-in preset" in ignored[1][1]
    assert "fine" in {i.id for i in presets.list_presets(tmp_path)}


# --- saving, loading, deleting -----------------------------------------------------------------

def test_save_load_delete_round_trip(tmp_path):
    folder = tmp_path / "not" / "yet" / "there"
    params = presets.load_preset("weeping").replace(seed=99, wind_strength=12.5)
    path = presets.save_preset("my_willow", params, "for the pond", user_dir=folder)
    assert path == folder / "my_willow.json" and path.is_file()
    assert sorted(os.listdir(folder)) == ["my_willow.json"]  # no temp file left behind
    assert presets.load_preset("my_willow", user_dir=folder) == params
    assert presets.load_preset(path) == params
    info = {i.id: i for i in presets.list_presets(folder)}["my_willow"]
    assert (info.builtin, info.description, info.name, info.path) == (
        False, "for the pond", "My Willow", path)

    with pytest.raises(presets.PresetError, match="already exists"):
        presets.save_preset("my_willow", TreeGrowthProperties(), user_dir=folder)
    assert presets.load_preset("my_willow", user_dir=folder) == params
    presets.save_preset("my_willow", TreeGrowthProperties(), user_dir=folder, overwrite=True)
    assert presets.load_preset("my_willow", user_dir=folder) == TreeGrowthProperties()

    assert presets.delete_preset("my_willow", user_dir=folder) == path
    assert not path.exists()
    assert "my_willow" not in {i.id for i in presets.list_presets(folder)}
    with pytest.raises(presets.PresetError, match="no user preset"):
        presets.delete_preset("my_willow", user_dir=folder)


def test_builtins_cannot_be_overwritten_shadowed_or_deleted(tmp_path):
    before = presets.load_preset("conifer")
    with pytest.raises(presets.PresetError, match="built-in"):
        presets.save_preset("conifer", TreeGrowthProperties(), user_dir=tmp_path, overwrite=True)
    with pytest.raises(presets.PresetError, match="built-in"):
        presets.delete_preset("conifer", user_dir=tmp_path)
    assert (presets.builtin_dir() / "conifer.json").is_file()
    # A user file carrying a built-in id (copied by hand) neither shadows nor shows up twice.
    write(tmp_path, "conifer.json", '{"params": {"max_iteration_count": 3}}')
    assert presets.load_preset("conifer", user_dir=tmp_path) == before
    ids = [i.id for i in presets.list_presets(tmp_path)]
    assert ids.count("conifer") == 1
    assert (tmp_path / "conifer.json").is_file()  # the user's own file is left alone


@pytest.mark.parametrize("bad_id", ["", "Oak", "my tree", "a-b", "x" * 65, "../evil", "é",
                                    "a.json", None, 3])
def test_invalid_ids_are_refused(tmp_path, bad_id):
    with pytest.raises(presets.PresetError):
        presets.save_preset(bad_id, TreeGrowthProperties(), user_dir=tmp_path)
    with pytest.raises(presets.PresetError):
        presets.delete_preset(bad_id, user_dir=tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_valid_ids(tmp_path):
    for good in ("a", "oak_2", "x" * 64, "0"):
        assert presets.is_valid_id(good)
        presets.save_preset(good, TreeGrowthProperties(), user_dir=tmp_path)
    assert {i.id for i in presets.list_presets(tmp_path) if not i.builtin} == {
        "a", "oak_2", "x" * 64, "0"}


def test_invalid_params_are_not_saved(tmp_path):
    bad = TreeGrowthProperties().replace(two_split_chance=101.0, min_split_size=50.0,
                                         max_split_size=1.0)
    with pytest.raises(presets.PresetError) as info:
        presets.save_preset("bad", bad, user_dir=tmp_path)
    assert len(info.value.problems) == 2
    assert list(tmp_path.iterdir()) == []


def test_user_dir_resolution(tmp_path, monkeypatch):
    monkeypatch.setenv(presets.PRESET_DIR_ENV, str(tmp_path / "env"))
    assert presets.user_dir() == tmp_path / "env"
    assert presets.user_dir(tmp_path / "given") == tmp_path / "given"
    assert not (tmp_path / "given").exists()
    assert presets.user_dir(tmp_path / "made", create=True).is_dir()
    presets.save_preset("via_env", TreeGrowthProperties())
    assert (tmp_path / "env" / "via_env.json").is_file()
    monkeypatch.delenv(presets.PRESET_DIR_ENV)
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert presets.user_dir() == tmp_path / "home" / ".config" / "treegen" / "presets"


def test_presets_module_never_imports_bpy_nor_evaluates():
    tree = ast.parse(Path(presets.__file__).read_text("utf-8"))
    imported = {a.name.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.Import)
                for a in n.names}
    imported |= {(n.module or "").split(".")[0] for n in ast.walk(tree)
                 if isinstance(n, ast.ImportFrom)}
    called = {n.func.id for n in ast.walk(tree)
              if isinstance(n, ast.Call) and isinstance(n.func, ast.Name)}
    assert "bpy" not in imported
    assert not called & {"eval", "exec", "compile", "__import__"}
