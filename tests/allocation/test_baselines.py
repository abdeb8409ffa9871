"""Greedy baseline and utility builders."""

import numpy as np
import pytest

from swarmot.allocation.greedy import greedy_routes
from swarmot.allocation.utilities import (
    delta_from_importance,
    distance_matrix,
    gamma_from_distance,
    importance,
    tie_breaker,
)


def test_greedy_first_drone_takes_its_closest_quota():
    starts = [(0, 0), (0, 0), (0, 0)]
    waypoints = [(d, 0) for d in (50, 10, 40, 20, 30, 60, 70)]
    routes = greedy_routes(starts, waypoints)
    assert routes == [[1, 3, 4], [2, 0], [5, 6]]  # quotas 3, 2, 2; nearest first
    assert sorted(j for r in routes for j in r) == list(range(7))


def test_greedy_equal_distances_go_to_lower_index():
    assert greedy_routes([(0, 0)], [(1, 0), (0, 1), (-1, 0)]) == [[0, 1, 2]]


def test_gamma_falls_with_distance_and_delta_rises_near_detection():
    wps = np.array([(0, 0), (10, 0), (100, 0)], dtype=float)
    g = gamma_from_distance([(0, 0)], wps, distance_scale=200)
    assert g[0, 0] > g[0, 1] > g[0, 2]
    np.testing.assert_allclose(distance_matrix([(0, 0)], wps)[0], [0, 10, 100])
    imp = importance(wps, [1, 1, 1], {0: 1.0}, radius=30)
    assert imp[1] > imp[2] > 1 - 1e-12 and imp[1] > 1.5
    assert importance(wps, [1, 1, 1], {0: None, 1: 0.0}).tolist() == [1, 1, 1]
    d = delta_from_importance(2, imp)
    assert d.shape == (2, 3) and np.all(d[0] == d[1])
    with pytest.raises(ValueError, match="distance_scale must be positive"):
        gamma_from_distance([(0, 0)], wps, distance_scale=0)


def test_tie_breaker_depends_on_ids_not_order():
    a = tie_breaker([1, 2], [5, 6, 7])
    b = tie_breaker([2, 1], [7, 6, 5])
    assert np.array_equal(a, b[::-1, ::-1])
    assert np.all((a >= 0) & (a < 1)) and len(np.unique(a)) == 6
