"""Property tests: random valid parameters build sound trees; random invalid values are
refused with a ParameterError naming the field."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from treegen_addon.core import BEGIN, END, FROND, SEGMENT, ParameterError, TreeGrowthProperties
from treegen_addon.core import build_tree
from treegen_addon.core.growth.virtual_tree import TreeTooLargeError
from treegen_addon.core.params import field_infos, field_kind

SETTINGS = dict(deadline=None, max_examples=40, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow])


def _vec(lo=-3.0, hi=3.0):
    return st.tuples(*[st.floats(lo, hi, allow_nan=False)] * 3).filter(
        lambda v: math.sqrt(sum(c * c for c in v)) > 1e-3)


def _ordered(lo, hi, ints=False):
    s = st.integers(lo, hi) if ints else st.floats(lo, hi, allow_nan=False)
    return st.tuples(s, s).map(sorted)


@st.composite
def valid_params(draw):
    split_it = draw(_ordered(0, 14, ints=True))
    split_size = draw(_ordered(0.0, 0.5) | st.just((0.0, 1.0)))
    seg_cone = draw(_ordered(0.0, 180.0))
    split_cone = draw(_ordered(0.0, 180.0))
    fmin = draw(st.tuples(*[st.floats(0.0, 1.0)] * 3))
    fmax = tuple(a + draw(st.floats(0.0, 1.0)) for a in fmin)
    wind = draw(_vec().filter(lambda v: math.hypot(v[0], v[1]) > 1e-2))
    return TreeGrowthProperties(
        seed=draw(st.integers(1, 2**31 - 1)),
        max_iteration_count=draw(st.integers(1, 12) | st.integers(8, 12)),
        initial_branch_count=draw(st.integers(1, 3)),
        root_dimensions=draw(st.tuples(st.floats(0.01, 1.0), st.floats(0.01, 1.0),
                                       st.floats(0.01, 1.0))),
        initial_direction=draw(_vec()),
        min_split_iteration=split_it[0], max_split_iteration=split_it[1],
        min_split_size=split_size[0], max_split_size=split_size[1],
        two_split_chance=draw(st.floats(0.0, 30.0) | st.sampled_from([15.0, 30.0])),
        three_split_chance=draw(st.floats(0.0, 10.0)),
        four_split_chance=draw(st.floats(0.0, 5.0)),
        split_end_chance=draw(st.floats(0.0, 100.0)),
        split_deviation_min_cone=split_cone[0], split_deviation_max_cone=split_cone[1],
        split_deviation_rotate=draw(st.floats(0.0, 360.0)),
        segment_deviation_chance=draw(st.floats(0.0, 100.0)),
        segment_deviation_min_cone=seg_cone[0], segment_deviation_max_cone=seg_cone[1],
        segment_deviation_rotate=draw(st.floats(0.0, 360.0)),
        segdev_parent_weight=draw(st.floats(0.0, 5.0)),
        segdev_growth_dir_weight=draw(st.floats(0.0, 5.0)),
        growth_dir=draw(_vec()),
        length_falloff_scale=draw(st.floats(0.0, 1.0)),
        branch_resolution=draw(st.integers(4, 12)),
        bone_resolution=draw(st.integers(1, 6)),
        texture_scale_u=draw(st.floats(0.0, 10.0)),
        texture_scale_v=draw(st.floats(0.0, 10.0)),
        include_fronds=draw(st.booleans()),
        min_frond_create_iteration=draw(st.integers(0, 12)),
        frond_create_chance=draw(st.floats(0.0, 100.0)),
        frond_min_size=fmin, frond_max_size=fmax,
        wind_enabled=draw(st.booleans()),
        wind_direction=wind,
        wind_strength=draw(st.floats(0.0, 180.0)),
        wind_period=draw(st.floats(0.01, 100.0)),
        wind_keys=draw(st.integers(3, 40)),
        max_nodes=20_000,
    )


@settings(**SETTINGS)
@given(valid_params())
def test_random_valid_parameters_build_sound_trees(p):
    p.validate()
    try:
        m = build_tree(p)
    except TreeTooLargeError as err:
        assert "max_nodes" in str(err)
        return
    n, me, b = m.nodes, m.mesh, m.bones
    for arr in (n.position, n.direction, n.right, n.dimensions, me.positions, me.corner_uv,
                b.head, b.tail, b.matrix):
        assert np.all(np.isfinite(arr))
    np.testing.assert_allclose(np.linalg.norm(n.direction, axis=1), 1.0, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(n.right, axis=1), 1.0, atol=1e-9)
    np.testing.assert_allclose(np.sum(n.direction * n.right, axis=1), 0.0, atol=1e-9)
    assert np.all(n.dimensions >= 0)
    assert np.all(np.isin(n.type, [BEGIN, SEGMENT, END, FROND]))
    assert n.iteration[n.type != FROND].max() <= p.max_iteration_count
    assert np.count_nonzero(n.type == END) == np.count_nonzero(n.type == BEGIN)
    assert np.all(n.parent < np.arange(len(n)))
    if not p.include_fronds:
        assert not np.any(n.type == FROND)
    # mesh indices
    t = me.triangles
    assert len(t) == m.stats["triangles"] and t.min() >= 0 and t.max() < me.vertex_count
    assert np.all((t[:, 0] != t[:, 1]) & (t[:, 1] != t[:, 2]) & (t[:, 0] != t[:, 2]))
    assert np.all((me.vertex_node >= 0) & (me.vertex_node < len(n)))
    assert np.all((me.vertex_bone >= 0) & (me.vertex_bone < len(b)))
    assert np.array_equal(b.branch[me.vertex_bone], n.branch[me.vertex_node])
    assert np.all(np.isin(me.material_index, [0, 1]))
    ranges = me.branch_vertex_range
    assert ranges[:, 1].sum() == me.vertex_count and me.branch_face_range[:, 1].sum() == len(t)
    # bones
    assert np.all(b.parent < np.arange(len(b)))
    r = b.matrix[:, :3, :3]
    np.testing.assert_allclose(np.einsum("bji,bjk->bik", r, r),
                               np.broadcast_to(np.eye(3), r.shape), atol=1e-8)
    assert np.all(np.linalg.norm(b.tail - b.head, axis=1) > 0)
    # wind
    if p.wind_enabled:
        q = m.wind.quaternions
        assert q.shape == (len(b), p.wind_keys, 4) and np.all(np.isfinite(q))
        np.testing.assert_allclose(np.linalg.norm(q, axis=-1), 1.0, atol=1e-9)
        assert np.array_equal(q[:, 0], q[:, -1])
    else:
        assert m.wind is None


# --- invalid values ---------------------------------------------------------------------------

_NUMERIC = [f for f in field_infos() if field_kind(f) in ("int", "float", "vector")]
_BOOLS = [f for f in field_infos() if field_kind(f) == "bool"]
_STRS = [f for f in field_infos() if field_kind(f) == "str"]


@st.composite
def invalid_change(draw):
    """(field name, invalid value) for a single field."""
    f = draw(st.sampled_from(_NUMERIC + _BOOLS + _STRS))
    kind = field_kind(f)
    if kind == "bool":
        return f.name, draw(st.one_of(st.integers(), st.text(max_size=3), st.none()))
    if kind == "str":
        return f.name, draw(st.one_of(st.integers(), st.floats(), st.none()))
    lo, hi = f.metadata["min"], f.metadata["max"]
    if kind == "int":
        bad = st.one_of(st.integers(max_value=lo - 1), st.integers(min_value=hi + 1),
                        st.floats(allow_nan=True), st.text(max_size=2), st.booleans())
        value = draw(bad)
        assume(not (isinstance(value, float) and value.is_integer() and lo <= value <= hi))
        if isinstance(value, float) and math.isfinite(value) and value.is_integer():
            value = value + 0.5 if lo <= value <= hi else value
        return f.name, value
    scalar_bad = st.one_of(
        st.floats(max_value=lo, exclude_max=True, allow_nan=False),
        st.floats(min_value=hi, exclude_min=True, allow_nan=False),
        st.just(math.nan), st.just(math.inf), st.just(-math.inf))
    if kind == "float":
        return f.name, draw(st.one_of(scalar_bad, st.text(max_size=2), st.none(),
                                      st.booleans()))
    i = draw(st.integers(0, 2))
    v = list(f.default)
    v[i] = draw(scalar_bad)
    return f.name, draw(st.one_of(st.just(tuple(v)), st.just(tuple(v[:2])),
                                  st.just("xyz"), st.none()))


@settings(**dict(SETTINGS, max_examples=120))
@given(invalid_change())
def test_random_invalid_values_are_refused_naming_the_field(change):
    name, value = change
    p = dataclasses.replace(TreeGrowthProperties(), **{name: value})
    try:
        p.validate()
    except ParameterError as err:
        assert any(m.startswith(name) for m in err.problems), (name, value, err.problems)
    else:
        raise AssertionError(f"{name}={value!r} was accepted")
    # and from a JSON-like dict as well (tuples arrive as lists there)
    data = {name: list(value) if isinstance(value, tuple) else value}
    try:
        TreeGrowthProperties.from_dict(data)
    except ParameterError as err:
        assert any(m.startswith(name) for m in err.problems), (name, value, err.problems)
    else:
        raise AssertionError(f"from_dict accepted {name}={value!r}")
