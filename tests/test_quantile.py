"""simstairs.geometry.quantile and .vec give numpy's percentile, median and cross to the last
bit."""

from __future__ import annotations

import numpy as np
import pytest

from simstairs.geometry.quantile import median, percentile, percentile_columns


def test_same_bits_as_numpy_on_random_arrays():
    rng = np.random.default_rng(0)
    for t in range(3000):
        n = int(rng.integers(1, 400))
        x = rng.normal(size=n) * rng.uniform(0.01, 10) + rng.uniform(-5, 5)
        if t % 3 == 0:
            x = np.round(x, 2)  # ties
        qs = [float(rng.uniform(0, 100)), 0.0, 2.0, 5.0, 50.0, 95.0, 98.0, 100.0]
        np.testing.assert_array_equal(percentile(x, qs), np.percentile(x, qs))
        assert percentile(x, qs[0]) == np.percentile(x, qs[0])
        assert median(x) == np.median(x)


def test_columns_same_bits_as_numpy_axis_0():
    rng = np.random.default_rng(1)
    for t in range(500):
        x = rng.normal(size=(int(rng.integers(1, 600)), int(rng.integers(1, 40))))
        if t % 3 == 0:
            x = np.round(x, 1)
        q = [5.0, 95.0, float(rng.uniform(0, 100)), 0.0, 100.0]
        np.testing.assert_array_equal(percentile_columns(x, q), np.percentile(x, q, axis=0))


def test_types_and_empty_input():
    x = np.arange(10, dtype=np.float32)
    assert isinstance(percentile(x, 50.0), float) and percentile(x, 50.0) == 4.5
    assert percentile(x, [25.0, 75.0]).shape == (2,)
    assert median([3.0, 1.0, 2.0]) == 2.0
    with pytest.raises(ValueError, match="empty"):
        percentile(np.empty(0), 50.0)
    with pytest.raises(ValueError, match="empty"):
        median(np.empty(0))
    with pytest.raises(ValueError, match="empty"):
        percentile_columns(np.empty((0, 3)), [5.0])


def test_cross3_same_bits_as_numpy():
    from simstairs.geometry.vec import cross3

    rng = np.random.default_rng(2)
    for _ in range(2000):
        a, b = rng.normal(size=3) * 10.0, rng.normal(size=3)
        np.testing.assert_array_equal(cross3(a, b), np.cross(a, b))
    assert cross3([1.0, 0.0, 0.0], np.array([0.0, 1.0, 0.0])).tolist() == [0.0, 0.0, 1.0]
