"""ADMM reaches the exact optimum, certifies it, and is the same node by node as vectorised."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swarmot.allocation import case_study, make_problem, solve
from swarmot.allocation.admm import ADMMState, admm_step, admm_step_per_node
from swarmot.allocation.certificate import certify, dual_bound, round_plan
from swarmot.allocation.exact import optimal_value, solve_highs

from ..hypothesis_profiles import examples


def test_case_study_printed_sum_gives_paper_assignment():
    result = solve(case_study.PRINTED_SUM, method="admm", eta=case_study.PAPER_ETA)
    assert result.converged
    assert tuple(result.assignment) == case_study.PAPER_ASSIGNMENT
    result = solve(case_study.PRINTED_SUM)  # the accelerated default agrees
    assert result.converged
    assert tuple(result.assignment) == case_study.PAPER_ASSIGNMENT  # 1->8, 2->5, 3->10


def test_case_study_printed_delta_gamma_is_optimal_and_deterministic():
    results = [solve(case_study.GAMMA, case_study.DELTA, method="admm") for _ in range(3)]
    exact = solve(case_study.GAMMA, case_study.DELTA, method="assignment")
    first = results[0]
    assert first.converged and first.value == exact.value == 49.0
    # The plan is fractional on the tied rows, yet rounding gives one valid assignment.
    assert np.any((first.plan > 0.2) & (first.plan < 0.8))
    assert len(set(first.assignment)) == 3
    for other in results[1:]:
        assert np.array_equal(other.assignment, first.assignment)


@st.composite
def utilities(draw, max_n=5, max_m=9, integer=False):
    n = draw(st.integers(1, max_n))
    m = draw(st.integers(n, max_m))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    if integer:  # small integers: many ties, as in the paper's printed matrices
        return rng.integers(1, 4, (n, m)).astype(float), rng.integers(1, 4, (n, m)).astype(float)
    return rng.uniform(1, 10, (n, m)), rng.uniform(1, 10, (n, m))


@settings(max_examples=examples(60), deadline=None)
@given(utilities())
def test_admm_value_equals_exact_optimum(gd):
    gamma, delta = gd
    result = solve(gamma, delta, method="admm")
    exact = solve(gamma, delta, method="assignment")
    assert result.converged
    assert result.value == pytest.approx(exact.value, abs=1e-6 * 20)
    _assert_valid_one_to_one(result.matrix)


@settings(max_examples=examples(60), deadline=None)
@given(utilities(integer=True))
def test_admm_with_ties_is_optimal_valid_and_deterministic(gd):
    gamma, delta = gd
    result = solve(gamma, delta, method="admm", tolerance=0.5)  # integer utilities: gap < 1 is exact
    again = solve(gamma, delta, method="admm", tolerance=0.5)
    assert result.converged
    assert result.value == solve(gamma, delta, method="assignment").value
    assert np.array_equal(result.assignment, again.assignment)
    _assert_valid_one_to_one(result.matrix)


@pytest.mark.parametrize("method", ["admm", "admm-bellman-ford"])
@settings(max_examples=examples(40), deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_general_bounds_match_highs(method, seed):
    rng = np.random.default_rng(seed)
    n, m = rng.integers(1, 5), rng.integers(2, 9)
    rows = np.sort(rng.integers(0, 4, (n, 2)), axis=1)
    cols = np.sort(rng.integers(0, 3, (m, 2)), axis=1)
    edges = rng.random((n, m)) < 0.8
    gamma = rng.normal(0, 5, (n, m))
    try:
        problem = make_problem(gamma, row_bounds=rows, col_bounds=cols, edges=edges)
    except ValueError:
        return  # infeasible draw
    result = solve(gamma, method=method, row_bounds=rows, col_bounds=cols, edges=edges,
                   max_iterations=20_000)
    assert result.converged
    assert result.value == pytest.approx(problem.value(solve_highs(problem)), abs=1e-4)
    m_int = result.matrix.astype(int)
    assert np.all(m_int[~edges] == 0)
    assert np.all((rows[:, 0] <= m_int.sum(1)) & (m_int.sum(1) <= rows[:, 1]))
    assert np.all((cols[:, 0] <= m_int.sum(0)) & (m_int.sum(0) <= cols[:, 1]))


@settings(max_examples=examples(25), deadline=None)
@given(utilities(max_n=4, max_m=7), st.floats(0.5, 50))
def test_per_node_form_is_bit_identical_to_vectorised(gd, eta):
    gamma, delta = gd
    problem = make_problem(gamma, delta)
    a = b = ADMMState.zeros(problem.shape)
    for _ in range(30):
        a, b = admm_step(problem, a, eta), admm_step_per_node(problem, b, eta)
        assert np.array_equal(a.plan, b.plan) and np.array_equal(a.alpha, b.alpha)


def test_dual_bound_is_an_upper_bound_for_any_multipliers():
    rng = np.random.default_rng(1)
    problem = make_problem(rng.uniform(1, 10, (4, 9)), rng.uniform(1, 10, (4, 9)))
    opt = optimal_value(problem)
    for _ in range(50):
        assert dual_bound(problem, rng.normal(0, 5, (4, 9))) >= opt - 1e-9


def test_rounding_is_always_valid_even_for_garbage_plans():
    rng = np.random.default_rng(2)
    problem = make_problem(rng.uniform(1, 10, (5, 8)), col_bounds=[0, 1])
    for _ in range(100):
        _assert_valid_one_to_one(round_plan(problem, rng.uniform(-1, 2, (5, 8))), rows_exact=True)


def test_uncertified_iterate_reports_positive_gap():
    problem = make_problem(np.random.default_rng(3).uniform(1, 10, (10, 100)))
    state = admm_step(problem, ADMMState.zeros(problem.shape))
    cert = certify(problem, state.plan, state.alpha)
    assert not cert.certified and cert.gap > cert.tolerance


def test_exact_methods_agree():
    rng = np.random.default_rng(4)
    g = rng.uniform(1, 10, (6, 20))
    assert solve(g, method="assignment").value == pytest.approx(solve(g, method="highs").value)


def _assert_valid_one_to_one(matrix, rows_exact=True):
    m = np.asarray(matrix, dtype=int)
    assert np.all(m.sum(axis=0) <= 1)
    if rows_exact:
        assert np.all(m.sum(axis=1) == 1)
