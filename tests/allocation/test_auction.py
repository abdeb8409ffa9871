"""The auction baseline: exact optimum (certified), deterministic, warm-startable, scoped."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swarmot.allocation import make_problem, solve
from swarmot.allocation.auction import solve_auction
from swarmot.allocation.certificate import default_tolerance

from ..hypothesis_profiles import examples


@settings(max_examples=examples(60), deadline=None)
@given(st.integers(0, 2**32 - 1), st.booleans())
def test_auction_is_optimal_and_certified(seed, ties):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 7))
    m = int(rng.integers(n, 40))
    if ties:
        gamma, delta = rng.integers(1, 4, (n, m)).astype(float), rng.integers(1, 4, (n, m)).astype(float)
    else:
        gamma, delta = rng.uniform(1, 10, (n, m)), rng.uniform(1, 10, (n, m))
    result = solve(gamma, delta, method="auction", tolerance=0.5 if ties else None)
    exact = solve(gamma, delta, method="assignment")
    assert result.converged and result.iterations >= 1
    assert result.value == pytest.approx(exact.value, abs=1e-6 * 20)
    assert result.bound >= exact.value - 1e-9
    m_int = result.matrix.astype(int)
    assert np.all(m_int.sum(axis=1) == 1) and np.all(m_int.sum(axis=0) <= 1)


def test_auction_warm_start_from_prices():
    rng = np.random.default_rng(3)
    gamma, delta = rng.uniform(1, 10, (20, 200)), rng.uniform(1, 10, (20, 200))
    problem = make_problem(gamma, delta)
    cold = solve_auction(problem, default_tolerance(problem))
    assert cold.certificate.certified
    gamma[0] = rng.uniform(1, 10, 200)
    changed = make_problem(gamma, delta)
    warm = solve_auction(changed, default_tolerance(changed), prices=cold.prices, eps_start=1e-3)
    assert warm.certificate.certified
    assert warm.certificate.value == pytest.approx(solve(gamma, delta, method="assignment").value)


def test_auction_handles_forbidden_edges():
    rng = np.random.default_rng(4)
    edges = rng.random((6, 30)) < 0.4
    edges[:, :6] |= np.eye(6, dtype=bool)
    gamma = rng.uniform(1, 10, (6, 30))
    result = solve(gamma, method="auction", edges=edges)
    assert result.converged and not np.any(result.matrix & ~edges)
    assert result.value == pytest.approx(solve(gamma, edges=edges, method="assignment").value)


def test_auction_rejects_other_bounds():
    with pytest.raises(ValueError, match="auction baseline needs"):
        solve(np.ones((2, 3)), method="auction", row_bounds=[0, 1])
