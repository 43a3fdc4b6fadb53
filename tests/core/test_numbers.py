"""Parameter values in messages: the shortest decimal that reads back to the same 32-bit float
(core/numbers.py), not the float32 noise of single-precision parameters."""

from __future__ import annotations

import struct

import pytest
from hypothesis import given, strategies as st

from treegen_addon.core import ParameterError, TreeGrowthProperties, build_tree
from treegen_addon.core.growth.virtual_tree import TreeTooLargeError
from treegen_addon.core.numbers import json_value, number_text, value_text


def f32(x: float) -> float:
    return struct.unpack("f", struct.pack("f", x))[0]


def test_numbers_print_as_typed():
    assert number_text(f32(0.08)) == "0.08" and str(f32(0.08)) == "0.07999999821186066"
    assert [number_text(x) for x in (2.0, 137.5, 0.0, 1e-07, 10, 2_000_000)] == [
        "2", "137.5", "0", "1e-07", "10", "2000000"]
    assert value_text((f32(0.2), 0.2, f32(0.26))) == "(0.2, 0.2, 0.26)"
    assert value_text(True) == "true" and value_text("a.png") == "'a.png'"
    assert number_text(1e300) == "1e+300"          # beyond float32: as Python prints it
    assert json_value(f32(0.08)) == 0.08 and json_value([f32(0.26)]) == [0.26]


@given(st.floats(width=32, allow_nan=False, allow_infinity=False))
def test_the_text_reads_back_to_the_same_float32(x):
    text = number_text(x)
    assert f32(float(text)) == x
    assert len(text.lstrip("-").replace(".", "").split("e")[0].strip("0")) <= 9


def test_the_tree_too_large_message_has_no_float32_noise():
    with pytest.raises(TreeTooLargeError) as err:
        build_tree(TreeGrowthProperties(max_nodes=10))
    message = str(err.value)
    assert "min_split_size=0.08," in message
    assert "two/three/four_split_chance=15/5/1," in message
    assert "frond_create_chance=25:" in message
    assert "9999" not in message and "0000001" not in message


def test_relation_checks_print_the_values_as_typed():
    p = TreeGrowthProperties(min_split_size=0.3, max_split_size=0.2,
                             frond_min_size=(1.1, 0.7, 0.7), frond_max_size=(1.0, 1.0, 1.0))
    with pytest.raises(ParameterError) as err:
        p.single_precision().validate()       # as a build and the UI see them
    message = str(err.value)
    assert "min_split_size (0.3) must not exceed max_split_size (0.2)" in message
    assert "frond_min_size (1.1, 0.7, 0.7) must not exceed frond_max_size (1, 1, 1)" in message
    with pytest.raises(ParameterError) as err:
        TreeGrowthProperties(wind_strength=f32(200.1)).validate()
    assert "wind_strength: 200.1 is outside" in str(err.value)
