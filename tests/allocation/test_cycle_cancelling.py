"""Clustered starts (issue #14): the market start, the cycle-cancelling price relaxation, and the
admm-bellman-ford solver that runs them with the pruned ADMM; against linear_sum_assignment."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swarmot.allocation import DynamicAllocator, default_tolerance, make_problem, solve
from swarmot.allocation.cycle_cancelling import CycleCancelling
from swarmot.allocation.exact import optimal_value
from swarmot.allocation.market import contributions, market_prices, price_bound, starting_prices, usable_utility
from swarmot.allocation.methods import DEFAULT_ETA
from swarmot.allocation.price_certificate import PriceCertifier
from swarmot.allocation.pruning import EdgeLayout, kept_edges
from swarmot.allocation.stepping import PrunedADMMStepper, run
from swarmot.allocation.utilities import gamma_from_distance

from ..hypothesis_profiles import examples

seeds = st.integers(0, 2**32 - 1)


def take_off(rng, n, m, field=50.0, fields=1):
    """Drones on `fields` take-off fields (squares of side `field` in opposite corners of a
    1 km square), waypoints spread over it; utility 100 - distance / 10 (issue #14)."""
    drones = rng.uniform(0, field, (n, 2))
    drones[n // 2:] += (1000.0 - field) * (fields - 1)
    waypoints = rng.uniform(0, 1000, (m, 2))
    return gamma_from_distance(drones, waypoints, distance_scale=1000.0, distance_weight=100.0)


def _optimal(result, gamma):
    return abs(result.value - solve(gamma, method="assignment").value) <= 1e-6 * np.abs(gamma).max()


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("fields", [1, 2])
def test_clustered_starts_certify_the_optimum_within_fifty_rounds(seed, fields):
    """The issue's target at 20 x 200 (the benchmark measures the larger sizes): the same
    instances take the pruned ADMM alone hundreds of rounds."""
    gamma = take_off(np.random.default_rng(seed), 20, 200, fields=fields)
    result = solve(gamma)
    assert result.method == "admm-bellman-ford" and result.converged and _optimal(result, gamma)
    assert result.iterations <= 50


@settings(max_examples=examples(40), deadline=None)
@given(seeds, st.sampled_from([0.0, 1.0, 10.0, 50.0]), st.integers(1, 2))
def test_any_take_off_field_certifies_the_exact_optimum(seed, field, fields):
    """Fields from a single point (every row identical: all tied) to 50 m, one or two."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 16))
    m = int(rng.integers(n, 6 * n))
    gamma = take_off(rng, n, m, field, fields)
    result = solve(gamma)
    assert result.converged and result.gap <= default_tolerance(make_problem(gamma))
    assert _optimal(result, gamma)
    assert result.bound >= solve(gamma, method="assignment").value - 1e-9


def _random_assignment(rng, layout):
    """Drones in random order each take a random free waypoint of their (exact) table."""
    n = layout.cols.shape[0]
    taken: set[int] = set()
    own = np.full(n, -1)
    for i in rng.permutation(n):
        free = [int(j) for j in layout.cols[i][layout.drone_mask[i]] if j not in taken]
        own[i] = free[int(rng.integers(len(free)))]  # exact pruning keeps n per drone: one is free
        taken.add(int(own[i]))
    return own


def _relaxation(problem):
    layout = EdgeLayout.build(kept_edges(problem))
    certifier = PriceCertifier(problem, layout)
    return CycleCancelling(problem, layout, certifier, default_tolerance(problem)), layout


@settings(max_examples=examples(40), deadline=None)
@given(seeds, st.booleans())
def test_settled_relaxation_proves_only_optima_and_improves_any_start(seed, clustered):
    """From a random assignment and random prices, the passes only ever improve the
    incumbent, and when they settle the certificate holds and the value is the optimum."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 10))
    m = int(rng.integers(n, 5 * n + 1))
    gamma = take_off(rng, n, m) if clustered else rng.integers(1, 5, (n, m)).astype(float)
    problem = make_problem(gamma)
    relax, layout = _relaxation(problem)
    start = _random_assignment(rng, layout)
    relax.offer(start, np.abs(rng.normal(0, 5, m)))
    assert relax.own is not None and np.array_equal(relax.own, start)
    value = relax.value
    for _ in range(200 * n + 100):
        settled = relax.step()
        assert relax.value >= value - 1e-12 and np.unique(relax.own).size == n
        value = relax.value
        if settled:
            break
    assert settled
    cert = relax.certificate(default_tolerance(problem))
    assert cert.certified and cert.value == pytest.approx(optimal_value(problem), abs=1e-6 * problem.scale())


@settings(max_examples=examples(30), deadline=None)
@given(seeds)
def test_per_node_passes_are_bit_identical_to_vectorised(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 12))
    problem = make_problem(take_off(rng, n, int(rng.integers(n, 6 * n))))
    a, layout = _relaxation(problem)
    b, _ = _relaxation(problem)
    start = _random_assignment(rng, layout)
    hint = market_prices(problem)
    a.offer(start, hint)
    b.offer(start, hint)
    assert a.own is not None
    for _ in range(4 * n):
        done_a, done_b = a.step(), b.step_per_node()
        assert done_a == done_b and np.array_equal(a.own, b.own)
        assert np.array_equal(a.prices, b.prices) and a.value == b.value
        if done_a:
            break


@settings(max_examples=examples(40), deadline=None)
@given(seeds, st.booleans())
def test_market_prices_are_each_waypoints_own_sum_and_never_a_worse_start(seed, clustered):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 12))
    m = int(rng.integers(n, 6 * n))
    gamma = take_off(rng, n, m) if clustered else rng.uniform(1, 10, (n, m))
    problem = make_problem(gamma)
    shares = contributions(usable_utility(problem))
    # What j adds up, over the drones that send it anything, divided by their number.
    per_waypoint = np.array([np.cumsum(shares[:, j])[-1] / max(np.count_nonzero(shares[:, j]), 1)
                             for j in range(m)])
    assert np.array_equal(market_prices(problem), per_waypoint)
    utility = usable_utility(problem)
    assert price_bound(utility, starting_prices(problem)) <= price_bound(utility, np.zeros(m))


def test_market_start_prices_the_field_and_leaves_uncontested_waypoints_free():
    """Clustered, the most wanted waypoints start priced near their clearing level; when each
    drone has its own favourite, no price is needed and the start is zero, as before."""
    gamma = take_off(np.random.default_rng(3), 10, 100)
    assert starting_prices(make_problem(gamma)).max() > 10.0
    assert not starting_prices(make_problem(np.eye(5) * 10 + 1)).any()


def test_other_bounds_keep_the_pruned_admm_and_stay_exact():
    """Drones that may stay idle (more drones than waypoints): no market start, no cycle
    cancelling, the same certified optimum."""
    gamma = take_off(np.random.default_rng(4), 12, 8)
    result = solve(gamma, row_bounds=[0, 1])
    assert result.converged
    assert result.value == pytest.approx(solve(gamma, row_bounds=[0, 1], method="assignment").value)
    assert not market_prices(make_problem(gamma, row_bounds=[0, 1])).any()


def test_events_on_a_take_off_field_stay_certified_and_deterministic():
    """The companion's first networks: every drone on the field. Drones arrive (their row is
    now a waypoint's), one leaves; two allocators fed the same changes agree on every round."""
    rng = np.random.default_rng(6)
    drones = rng.uniform(0, 50, (12, 2))
    waypoints = rng.uniform(0, 1000, (80, 2))

    def gamma_of(d, w):
        return gamma_from_distance(d, w, distance_scale=1000.0, distance_weight=100.0)

    pair = [DynamicAllocator(range(12), range(80), gamma_of(drones, waypoints)) for _ in range(2)]
    ids = list(range(80))
    for event in range(6):
        for alloc in pair:
            assert alloc.run(5000)
        assert pair[0].assignment() == pair[1].assignment()
        assert pair[0].iterations == pair[1].iterations
        g = pair[0].problem.gamma
        assert pair[0].certificate.value == pytest.approx(solve(g, method="assignment").value, abs=1e-4)
        if event == 4:
            for alloc in pair:
                alloc.remove_drone(alloc.drones[3])
            drones = np.delete(drones, 3, axis=0)
            continue
        arrived = pair[0].drones[0]
        visited = pair[0].assignment()[arrived]
        drones[0] = waypoints[ids.index(visited)]
        keep = [k for k, w in enumerate(ids) if w != visited]
        waypoints, ids = waypoints[keep], [ids[k] for k in keep]
        for alloc in pair:
            alloc.remove_waypoint(visited)
            alloc.set_utilities(gamma=gamma_of(drones, waypoints))


def test_out_of_rounds_returns_the_better_of_the_rounding_and_the_incumbent():
    """Stopped early, the answer is valid and at least as good as the ADMM's own rounding
    (the two methods run the same ADMM iterates)."""
    gamma = take_off(np.random.default_rng(7), 20, 200)
    early = solve(gamma, max_iterations=4)
    alone = solve(gamma, method="pruned-admm", max_iterations=4)
    assert not early.converged and early.value >= alone.value
    assert np.all(early.matrix.sum(axis=1) == 1) and np.all(early.matrix.sum(axis=0) <= 1)
    assert early.bound >= solve(gamma, method="assignment").value - 1e-9


def test_a_proven_optimum_becomes_the_admm_iterate_and_a_fixed_point_of_its_round():
    """When the relaxation proves its incumbent, the ADMM iterate is set to it (the plan is the
    assignment, the multipliers its prices): a round leaves it where it is, so the dynamic
    allocator's next warm start begins at the optimum."""
    gamma = take_off(np.random.default_rng(8), 15, 120)
    problem = make_problem(gamma)
    stepper = PrunedADMMStepper(problem, DEFAULT_ETA, default_tolerance(problem), cycles=True)
    cert = run(stepper, 5000)
    assert cert.certified and stepper.cycles is not None
    proven = stepper.state
    assert np.array_equal(stepper.solver.layout.dense(proven.plan) > 0.5, cert.matrix)
    after = stepper.solver.step(proven)
    assert np.allclose(after.plan, proven.plan, atol=1e-6) and np.allclose(after.alpha, proven.alpha, atol=1e-6)


def test_crossing_with_a_candidate_takes_its_better_cycles_and_leaves_its_worse_ones():
    """Drones 0 and 1 gain by trading waypoints, drones 2 and 3 lose: crossed with the
    assignment that makes both trades, the incumbent makes only the first; offered it as the
    ADMM's rounding, it is not taken whole (its value is lower)."""
    gamma = np.zeros((4, 8))
    gamma[0, :4] = 5.0, 7.0, 0.0, 0.0
    gamma[1, :4] = 6.0, 5.0, 0.0, 0.0
    gamma[2, :4] = 0.0, 0.0, 9.0, 5.0
    gamma[3, :4] = 0.0, 0.0, 4.0, 9.0
    problem = make_problem(gamma)
    relax, _ = _relaxation(problem)
    hint = np.zeros(8)
    relax.offer(np.array([0, 1, 2, 3]), hint)
    assert relax.value == 28.0
    relax._crossover(*relax._pointers(np.array([1, 0, 3, 2])))
    assert relax.own.tolist() == [1, 0, 2, 3] and relax.value == 31.0
    relax.offer(np.array([1, 0, 3, 2]), hint)
    assert relax.own.tolist() == [1, 0, 2, 3] and relax.value == 31.0


@settings(max_examples=examples(30), deadline=None)
@given(seeds, st.integers(1, 2))
def test_relaxing_along_pointers_meets_every_pointer_constraint_and_only_lowers(seed, fields):
    """On an optimum (no improving cycle), after the pointer relaxation every drone that
    points at another waypoint is within `slack` of happy there, and no price rose: the
    pass's rule on the pointer edges run to its fixed point in one go."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 25))
    gamma = take_off(rng, n, int(rng.integers(n + 1, 6 * n)), fields=fields)
    problem = make_problem(gamma)
    relax, _ = _relaxation(problem)
    relax.offer(solve(gamma, method="assignment").assignment, market_prices(problem))
    relax.step()
    before = relax.prices.copy()
    relax.prices = np.where(relax._holder >= 0, before + rng.uniform(0, 5, before.size), 0.0)
    raised = relax.prices.copy()
    relax._relax_along_pointers()
    assert np.all(relax.prices <= raised)
    utility = relax.certifier.kept_utility
    rows = np.arange(n)
    pointing = (relax._pred >= 0) & (relax._pred != relax.own)
    step = utility[rows, relax._slot] - utility[rows, relax._pred_slot]
    bearable = step + relax.prices[np.maximum(relax._pred, 0)]
    assert np.all(relax.prices[relax.own][pointing] <= bearable[pointing] + relax._slack + 1e-12)
