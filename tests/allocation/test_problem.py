"""Every bad input gets its own ValueError message, never a numpy traceback."""

import numpy as np
import pytest

from swarmot.allocation import make_problem, solve


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (dict(gamma=[[1.0, np.nan]]), "gamma has 1 non-finite value"),
        (dict(gamma=[[1.0, 2.0]], delta=[[np.inf, 0.0]]), "delta has 1 non-finite value"),
        (dict(gamma=[[1.0, 2.0]], delta=[[1.0, 2.0, 3.0]]), "same shape: gamma is 1x2, delta is 1x3"),
        (dict(gamma=np.zeros((0, 3))), "empty network"),
        (dict(gamma=np.zeros((2, 0))), "empty network"),
        (dict(gamma=[1.0, 2.0]), "2-D matrix"),
        (dict(gamma=[["a", "b"]]), "matrix of numbers"),
        (dict(gamma=np.ones((3, 2)), row_bounds=[1, 1]), "more drones than waypoints"),
        (dict(gamma=np.ones((2, 2)), edges=[[0, 0], [0, 0]]), "edge mask allows no drone"),
        (dict(gamma=np.ones((2, 2)), edges=[[1, 1]]), "edges must be 2x2"),
        (dict(gamma=np.ones((2, 3)), edges=[[1, 0, 0], [1, 0, 0]]), "no plan satisfies"),
        (dict(gamma=np.ones((1, 2)), edges=[[0, 1]], col_bounds=[[1, 1], [0, 1]]), "waypoint 0 needs at least 1"),
        (dict(gamma=np.ones((2, 2)), row_bounds=[2, 1]), "lower <= upper"),
        (dict(gamma=np.ones((2, 2)), row_bounds=[-1, 1]), "lower <= upper"),
        (dict(gamma=np.ones((2, 2)), row_bounds=[0.5, 1]), "whole numbers"),
        (dict(gamma=np.ones((2, 2)), row_bounds=[[0, 1]] * 3), "one per drone (2x2)"),
        (dict(gamma=np.ones((2, 2)), col_bounds=[np.nan, 1]), "finite"),
        (dict(gamma=np.ones((2, 4)), col_bounds=[1, 1]), "waypoints need at least 4"),
    ],
)
def test_bad_input_is_named(kwargs, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        make_problem(**kwargs)


def test_solve_rejects_unknown_method_and_bad_eta():
    with pytest.raises(ValueError, match="unknown method 'simplex'"):
        solve(np.ones((1, 1)), method="simplex")
    with pytest.raises(ValueError, match="eta must be a positive number"):
        solve(np.ones((1, 1)), eta=0)


def test_default_bounds_exactly_one_when_enough_waypoints():
    p = make_problem(np.ones((2, 3)))
    assert p.row_bounds.tolist() == [[1, 1], [1, 1]]
    assert p.col_bounds.tolist() == [[0, 1]] * 3
    q = make_problem(np.ones((3, 2)), row_bounds=[0, 1])
    assert q.row_bounds.tolist() == [[0, 1]] * 3
