"""`lane_rows`: the rows of a lane array as a C-contiguous 2-D view of the same memory."""
from __future__ import annotations

import numpy as np
import pytest
from numba import njit
from numba.core.errors import TypingError

from auv_control.runtime.lanes import lane_rows


@njit
def _rows(a, n, L):
    return lane_rows(a, n, L)


@njit
def _write(a, n, L, c, j, v):
    lane_rows(a, n, L)[c, j] = v


def test_row_c_lane_j_is_element_c_L_plus_j():
    a = np.arange(6 * 4, dtype=float)
    R = _rows(a, 6, 4)
    assert R.shape == (6, 4) and R.flags['C_CONTIGUOUS']
    np.testing.assert_array_equal(R, a.reshape(6, 4))
    assert R.base is not None  # a view of a's memory, not a copy


def test_writes_reach_the_lane_array():
    a = np.zeros(13 * 16)
    _write(a, 13, 16, 7, 3, 2.5)
    assert a[7 * 16 + 3] == 2.5 and np.count_nonzero(a) == 1


def test_a_longer_array_gives_its_first_n_L_elements():
    a = np.arange(60, dtype=float)
    np.testing.assert_array_equal(_rows(a, 13, 4), a[:52].reshape(13, 4))


def test_too_short_an_array_is_refused():
    with pytest.raises(ValueError, match='fewer than n L'):
        _rows(np.zeros(51), 13, 4)


def test_a_strided_array_does_not_compile():
    with pytest.raises(TypingError):
        _rows(np.zeros(52)[::2], 13, 2)
