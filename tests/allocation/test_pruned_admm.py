"""The pruned ADMM: exact pruning, true certificates, optimal answers, same per node."""

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from swarmot.allocation import make_problem, solve
from swarmot.allocation.certificate import default_tolerance
from swarmot.allocation.exact import optimal_value, solve_highs
from swarmot.allocation.methods import DEFAULT_ETA
from swarmot.allocation.price_certificate import PriceCertifier
from swarmot.allocation.pruned_admm import WIDEN_AFTER, PrunedADMM
from swarmot.allocation.pruning import EdgeLayout, kept_edges
from swarmot.allocation.stepping import PrunedADMMStepper, run
from swarmot.allocation.utilities import delta_from_importance, gamma_from_distance

from ..hypothesis_profiles import examples

seeds = st.integers(0, 2**32 - 1)


def _instance(seed, kind, max_n=6, max_m=30):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, max_n + 1))
    m = int(rng.integers(n, max_m + 1))
    if kind == "ties":
        return rng.integers(1, 4, (n, m)).astype(float), rng.integers(1, 4, (n, m)).astype(float)
    if kind == "distance":
        drones, wps = rng.uniform(0, 100, (n, 2)), rng.uniform(0, 100, (m, 2))
        return (gamma_from_distance(drones, wps, distance_scale=150.0),
                delta_from_importance(n, rng.uniform(0, 1, m), importance_weight=2.0))
    return rng.uniform(1, 10, (n, m)), rng.uniform(1, 10, (n, m))


def run_pruned(problem, keep):
    """A cold solve on a `keep`-wide first table; the stepper and its final certificate."""
    stepper = PrunedADMMStepper(problem, DEFAULT_ETA, default_tolerance(problem), keep=keep)
    return stepper, run(stepper, 20_000)


def _valid_one_to_one(matrix):
    m = np.asarray(matrix, dtype=int)
    assert np.all(m.sum(axis=0) <= 1) and np.all(m.sum(axis=1) == 1)


@pytest.mark.parametrize("method", ["pruned-admm", "fast"])  # "fast": the default's old name
@settings(max_examples=examples(60), deadline=None)
@given(seeds, st.sampled_from(["uniform", "distance", "ties"]))
def test_pruned_methods_reach_the_exact_optimum_and_certify_it(method, seed, kind):
    gamma, delta = _instance(seed, kind)
    tolerance = 0.5 if kind == "ties" else None  # integer utilities: a gap below 1 is exact
    result = solve(gamma, delta, method=method, tolerance=tolerance)
    exact = solve(gamma, delta, method="assignment")
    assert result.converged and result.gap <= (tolerance or 1e-6 * 20)
    assert result.value == pytest.approx(exact.value, abs=1e-6 * 20)
    assert result.bound >= exact.value - 1e-9  # the certificate's bound is a true upper bound
    _valid_one_to_one(result.matrix)


@settings(max_examples=examples(40), deadline=None)
@given(seeds)
def test_ties_are_deterministic(seed):
    gamma, delta = _instance(seed, "ties")
    a = solve(gamma, delta, tolerance=0.5)
    b = solve(gamma, delta, tolerance=0.5)
    assert np.array_equal(a.assignment, b.assignment)


@settings(max_examples=examples(60), deadline=None)
@given(seeds)
def test_pruning_keeps_the_optimum(seed):
    rng = np.random.default_rng(seed)
    n, m = int(rng.integers(1, 5)), int(rng.integers(2, 16))
    rows = np.sort(rng.integers(0, 3, (n, 2)), axis=1)
    cols = np.stack([np.zeros(m), rng.integers(0, 2, m)], axis=1)
    edges = rng.random((n, m)) < 0.8
    gamma = rng.integers(0, 4, (n, m)).astype(float) if seed % 2 else rng.normal(0, 5, (n, m))
    try:
        problem = make_problem(gamma, row_bounds=rows, col_bounds=cols, edges=edges)
    except ValueError:
        return
    keep = kept_edges(problem)
    assert not np.any(keep & ~problem.edges)
    if not keep.any():  # only waypoints of capacity 0 were reachable: nothing can be assigned
        assert problem.value(solve_highs(problem)) == 0
        return
    pruned = make_problem(gamma, row_bounds=rows, col_bounds=cols, edges=keep)
    assert problem.value(solve_highs(pruned)) == pytest.approx(problem.value(solve_highs(problem)), abs=1e-9)


def test_pruning_keeps_n_edges_per_drone_at_scale():
    problem = make_problem(np.random.default_rng(0).uniform(1, 10, (20, 200)))
    assert np.all(kept_edges(problem).sum(axis=1) == 20)


@settings(max_examples=examples(60), deadline=None)
@given(seeds)
def test_price_bound_covers_the_full_network_for_any_prices(seed):
    """Whatever the prices and the assignment, the bound is at least the full optimum."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 6))
    m = int(rng.integers(n, 40))
    problem = make_problem(rng.uniform(1, 10, (n, m)), rng.uniform(1, 10, (n, m)))
    layout = EdgeLayout.build(kept_edges(problem))
    certifier = PriceCertifier(problem, layout)
    assignment = rng.permutation(m)[:n]
    prices = rng.normal(0, 5, m) * (rng.random(m) < 0.7)
    cert = certifier.certify(assignment, prices, 1e-6, always_bound=True)
    assert cert.bound >= optimal_value(problem) - 1e-9
    assert cert.value == pytest.approx(problem.value(cert.matrix))


@settings(max_examples=examples(80), deadline=None)
@given(seeds, st.booleans())
def test_certificate_never_certifies_a_suboptimal_assignment(seed, ties):
    """Random assignments with random (or ADMM-like) prices: certified implies optimal."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 6))
    m = int(rng.integers(n, 25))
    draw = (lambda *s: rng.integers(1, 4, s).astype(float)) if ties else (lambda *s: rng.uniform(1, 10, s))
    problem = make_problem(draw(n, m), draw(n, m))
    layout = EdgeLayout.build(kept_edges(problem))
    certifier = PriceCertifier(problem, layout)
    optimum = optimal_value(problem)
    for _ in range(5):
        assignment = rng.permutation(m)[:n]
        prices = np.abs(rng.normal(0, 3, m))
        cert = certifier.certify(assignment, prices, 1e-9)
        if cert.certified:
            assert cert.value == pytest.approx(optimum, abs=1e-9)
        assert cert.bound >= optimum - 1e-9


@settings(max_examples=examples(30), deadline=None)
@given(seeds, st.floats(0.02, 3.0), st.booleans())
def test_per_node_form_is_bit_identical_to_vectorised(seed, eta, general):
    rng = np.random.default_rng(seed)
    n, m = int(rng.integers(1, 5)), int(rng.integers(4, 12))
    gamma, delta = rng.uniform(1, 10, (n, m)), rng.uniform(1, 10, (n, m))
    kwargs = {}
    if general:
        kwargs = dict(row_bounds=np.sort(rng.integers(0, 3, (n, 2)), axis=1),
                      col_bounds=np.sort(rng.integers(0, 2, (m, 2)), axis=1),
                      edges=rng.random((n, m)) < 0.8)
    try:
        problem = make_problem(gamma, delta, **kwargs)
    except ValueError:
        return
    solver = PrunedADMM(problem, eta)
    a = b = solver.initial_state()
    for _ in range(25):
        a, b = solver.step(a), solver.step_per_node(b)
        assert np.array_equal(a.plan, b.plan) and np.array_equal(a.alpha, b.alpha)


@pytest.mark.parametrize("seed", range(3))
def test_per_node_form_is_bit_identical_at_scale(seed):
    """Wide rows, where the batched shift cuts rows before sorting and pads the waypoints'."""
    rng = np.random.default_rng(seed)
    gamma, delta = rng.uniform(1, 10, (40, 400)), rng.integers(1, 4, (40, 400)).astype(float)
    solver = PrunedADMM(make_problem(gamma, delta))
    a = b = solver.initial_state()
    for _ in range(15):
        a, b = solver.step(a), solver.step_per_node(b)
        assert np.array_equal(a.plan, b.plan) and np.array_equal(a.alpha, b.alpha)


# General (non one-to-one) bounds against HiGHS: test_admm.py, for both methods.


def test_scale_free_and_robust_to_eta():
    rng = np.random.default_rng(11)
    gamma, delta = rng.uniform(1, 10, (30, 300)), rng.uniform(1, 10, (30, 300))
    exact = solve(gamma, delta, method="assignment").value
    base = solve(gamma, delta)
    for factor in (1e-3, 1e3):
        scaled = solve(gamma * factor, delta * factor)
        assert scaled.converged and np.array_equal(scaled.assignment, base.assignment)
        assert abs(scaled.iterations - base.iterations) <= 2
    for eta in (0.02, 0.05, 0.3, 1.0, 3.0):
        result = solve(gamma, delta, eta=eta, max_iterations=3000)
        assert result.converged and result.value == pytest.approx(exact, abs=1e-4)


def test_more_drones_than_waypoints_and_forbidden_edges():
    rng = np.random.default_rng(12)
    gamma = rng.uniform(1, 10, (6, 4))
    result = solve(gamma, method="fast", row_bounds=[0, 1])
    expected = solve(gamma, row_bounds=[0, 1], method="assignment").value
    assert result.converged and result.value == pytest.approx(expected)
    edges = rng.random((5, 20)) < 0.5
    edges[:, :5] |= np.eye(5, dtype=bool)
    g = rng.uniform(1, 10, (5, 20))
    result = solve(g, method="fast", edges=edges)
    assert result.converged and not np.any(result.matrix & ~edges)
    assert result.value == pytest.approx(solve(g, edges=edges, method="assignment").value)


def test_half_cycle_plan_rounds_to_an_optimal_assignment():
    """Found by CI: with tied optima the plan settles on halves around a cycle; greedy rounding
    left one drone short and repaired it onto a worse edge (14 instead of 15), forever."""
    utility = np.array([[4.0, 4, 4, 5, 5], [4, 5, 3, 3, 5], [4, 5, 3, 5, 3]])
    result = solve(utility, method="fast", tolerance=0.5)
    assert result.converged and result.value == 15.0
    assert result.value == solve(utility, method="assignment").value


# --- a table narrower than exact (the default first guess) ---------------------------------


def test_a_table_that_cannot_seat_every_drone_is_widened_before_the_first_round():
    """20 drones share their 16 favourite waypoints: a 16-wide table holds 16 waypoints, so
    no assignment exists on it. The solver starts on the exact table instead of spending
    rounds that cannot certify."""
    rng = np.random.default_rng(5)
    popular = np.zeros(200)
    popular[:16] = 1.0
    gamma = popular[None, :] + rng.uniform(0, 1, (20, 200))
    problem = make_problem(gamma, np.zeros_like(gamma))
    assert PrunedADMM(problem, keep=16).keep is None
    stepper, cert = run_pruned(problem, keep=16)
    assert cert.certified and not stepper.widened_at
    assert abs(cert.value - optimal_value(problem)) <= 1e-6 * 2


@pytest.mark.parametrize("cycles", [False, True])
def test_narrow_table_widens_when_the_optimum_needs_a_dropped_edge(cycles):
    """Two drones keep the same two waypoints, a third keeps one of them and its own: the
    table seats all three, but the optimum sends drone 0 to its third choice (off the table)."""
    gamma = np.full((3, 6), -50.0)
    gamma[0, [0, 1, 3]] = 10.0, 9.9, 9.8
    gamma[1, [0, 1, 4]] = 10.0, 9.9, 1.0
    gamma[2, [1, 2, 5]] = 10.0, 9.0, 8.99
    problem = make_problem(gamma)
    assert PrunedADMM(problem, keep=2).keep == 2
    stepper = PrunedADMMStepper(problem, DEFAULT_ETA, default_tolerance(problem), keep=2, cycles=cycles)
    cert = run(stepper, 20_000)
    assert cert.certified and stepper.widened_at and stepper.widened_at[0] < WIDEN_AFTER
    assert cert.value == pytest.approx(29.8) == optimal_value(problem)


@settings(max_examples=examples(60), deadline=None)
@given(seeds, st.integers(1, 4))
@example(3003, 2)  # tied utilities: an optimal rounding the 6 repair passes never proved (DEEP_CHECK_EVERY)
def test_narrow_tables_still_end_certified_optimal(seed, keep):
    """Correlated rows (a common value per waypoint plus a drone's own): the optimum often
    needs edges a narrow table dropped. Widened as needed, the answer is the exact optimum."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 12))
    m = int(rng.integers(n, 5 * n))
    common = rng.uniform(0, 10, m)
    gamma = common[None, :] + rng.uniform(0, 3, (n, m))
    delta = rng.integers(0, 3, (n, m)).astype(float)  # ties too
    problem = make_problem(gamma, delta)
    _, cert = run_pruned(problem, keep=keep)
    assert cert.certified
    assert abs(cert.value - optimal_value(problem)) <= 1e-6 * max(1.0, problem.scale())
