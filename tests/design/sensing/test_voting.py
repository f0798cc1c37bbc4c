"""The median of redundant readings against numpy's own."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from aff.design.sensing.voting import median_of_rows


@given(arrays(float, st.tuples(st.integers(1, 6), st.integers(1, 3)),
              elements=st.floats(-1e6, 1e6, allow_nan=False)))
def test_the_median_of_rows_is_numpys_to_the_bit(rows):
    assert np.array_equal(median_of_rows(rows), np.median(rows, axis=0))


@pytest.mark.parametrize("rows, expected", [([[3.0]], [3.0]), ([[1.0], [4.0]], [2.5]),
                                            ([[9.0, 0.0], [1.0, 5.0], [2.0, -1.0]], [2.0, 0.0])])
def test_the_median_is_the_middle_reading_or_the_mean_of_the_two_middle_ones(rows, expected):
    assert median_of_rows(rows).tolist() == expected
