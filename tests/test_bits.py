"""The order keys of doubles and the reductions over them (planner/bits.py), against numpy."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from numba import njit

from planner.bits import bits_float, float_bits, greatest_below, least, order_key


@njit(cache=True)
def _least(x: np.ndarray, r: int, count: int) -> float:
    return least(x, r, count)


@njit(cache=True)
def _greatest_below(x: np.ndarray, r: int, count: int, bound: float) -> float:
    return greatest_below(x, r, count, bound)


@njit(cache=True)
def _keys(values: np.ndarray) -> np.ndarray:
    out = np.empty(values.shape[0], np.int64)
    for i in range(values.shape[0]):
        out[i] = order_key(float_bits(values[i]))
    return out


@njit(cache=True)
def _round_trip(values: np.ndarray) -> np.ndarray:
    out = np.empty_like(values)
    for i in range(values.shape[0]):
        out[i] = bits_float(order_key(order_key(float_bits(values[i]))))
    return out


_finite = st.floats(allow_nan=False, allow_infinity=False, width=64)


@settings(max_examples=60, deadline=None)
@given(st.lists(_finite, min_size=1, max_size=70), st.integers(0, 2), st.data())
def test_least_and_greatest_below_are_numpys_over_the_rows_prefix(values: list[float], row: int,
                                                                 data: st.DataObject) -> None:
    x = np.zeros((3, len(values) + 5))  # the columns past count hold other values, never read
    x[row, : len(values)] = values
    x[row, len(values):] = -1e300
    count = data.draw(st.integers(0, len(values)))
    head = x[row, :count]
    assert _least(x, row, count) == (head.min() if count else np.inf)
    bound = data.draw(st.sampled_from([np.inf, *values]))
    below = head[head < bound]
    assert _greatest_below(x, row, count, bound) == (below.max() if below.size else -np.inf)


def test_keys_order_as_the_doubles_and_come_back_to_their_bits() -> None:
    values = np.array([-np.inf, -1e300, -2.5, -5e-324, -0.0, 0.0, 5e-324, 1.0, 3e300, np.inf])
    keys = _keys(values)
    assert np.all(np.diff(keys) > 0)  # -0.0 keys just below +0.0
    assert np.array_equal(_round_trip(values).view(np.int64), values.view(np.int64))
    assert _least(values[None, :], 0, 0) == np.inf and _greatest_below(values[None, :], 0, 0, np.inf) == -np.inf
    assert _greatest_below(values[None, :], 0, values.size, -np.inf) == -np.inf  # nothing below -inf
    assert _greatest_below(values[None, :], 0, values.size, 1.0) == 5e-324
