"""The dynamic solver (Alg. 2) re-converges warm to the new exact optimum."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swarmot.allocation import DynamicAllocator, solve

from ..hypothesis_profiles import examples


def _event(rng, gamma, delta, visited):
    g = np.delete(gamma, visited, axis=1)
    d = np.delete(delta, visited, axis=1)
    g[0] = rng.uniform(1, 10, g.shape[1])  # the drone that arrived has new distances
    return g, d


@pytest.mark.parametrize("method", ["admm-bellman-ford", "pruned-admm", "admm"])
@pytest.mark.parametrize("shape", [(3, 12), (4, 40), (10, 100)])
def test_warm_reconverges_to_new_optimum_faster_than_cold(shape, method):
    rng = np.random.default_rng(7)
    warm_total = cold_total = 0
    for _ in range(6):
        gamma, delta = rng.uniform(1, 10, shape), rng.uniform(1, 10, shape)
        dyn = DynamicAllocator(range(shape[0]), range(shape[1]), gamma, delta, method=method)
        assert dyn.run()
        visited = dyn.waypoints.index(dyn.assignment()[0])
        g, d = _event(rng, gamma, delta, visited)
        dyn.remove_waypoint(dyn.waypoints[visited])
        dyn.set_utilities(gamma=g)
        assert not dyn.converged
        assert dyn.run()
        assert dyn.certificate.value == pytest.approx(solve(g, d, method="assignment").value, abs=1e-4)
        warm_total += dyn.iterations_since_change
        cold_total += solve(g, d, method=method).iterations
    if method != "admm":  # cold is often a round or two already: warm must stay as cheap
        assert warm_total <= max(cold_total, 2 * 6)
    else:
        assert warm_total < cold_total


@pytest.mark.parametrize("method", ["admm-bellman-ford", "pruned-admm", "admm"])
def test_nodes_come_and_go_by_id(method):
    rng = np.random.default_rng(8)
    dyn = DynamicAllocator([10, 20, 30], ["a", "b", "c", "d", "e"], rng.uniform(1, 10, (3, 5)), method=method)
    assert dyn.run()
    dyn.remove_drone(20)
    assert dyn.run() and set(dyn.assignment()) == {10, 30}
    dyn.add_drone(40, rng.uniform(1, 10, 5))
    dyn.add_waypoint("f", [100.0, 100.0, 100.0])  # hugely attractive to everyone
    assert dyn.run()
    a = dyn.assignment()
    assert set(a) == {10, 30, 40} and "f" in a.values()
    assert len(set(a.values())) == 3


def test_idle_once_certified():
    dyn = DynamicAllocator([1, 2], [1, 2, 3], [[1, 2, 3], [3, 2, 1]])
    assert dyn.run()
    before = dyn.iterations
    for _ in range(100):
        dyn.step()
    assert dyn.iterations == before


def test_more_drones_than_waypoints_leaves_some_idle():
    dyn = DynamicAllocator([1, 2, 3], [7], [[1.0], [5.0], [2.0]])
    assert dyn.run()
    assert dyn.assignment() == {1: None, 2: 7, 3: None}


def test_bad_updates_are_named():
    dyn = DynamicAllocator([1], [1, 2], [[1, 2]])
    with pytest.raises(ValueError, match="already in the network"):
        dyn.add_drone(1, [1, 2])
    with pytest.raises(ValueError, match=r"gamma must have shape \(1, 2\)"):
        dyn.set_utilities(gamma=[[1, 2, 3]])
    with pytest.raises(ValueError, match="unique"):
        DynamicAllocator([1, 1], [1, 2], np.ones((2, 2)))


@settings(max_examples=examples(25), deadline=None)
@given(st.integers(0, 2**32 - 1), st.booleans())
def test_any_event_sequence_stays_certified_optimal(seed, ties):
    """Random events (visits, utility changes, delta changes, leaving, joining, new waypoints):
    after each, the warm default solver re-certifies the new exact optimum."""
    rng = np.random.default_rng(seed)
    draw = (lambda *s: rng.integers(1, 4, s).astype(float)) if ties else (lambda *s: rng.uniform(1, 10, s))
    n, m = int(rng.integers(2, 6)), int(rng.integers(8, 30))
    gamma, delta = draw(n, m), draw(n, m)
    dyn = DynamicAllocator(list(range(n)), list(range(m)), gamma, delta, tolerance=0.5 if ties else None)
    next_id = 1000
    for _ in range(6):
        assert dyn.run(5000)
        exact = solve(dyn.problem.gamma, dyn.problem.delta, method="assignment").value
        assert dyn.certificate.value == pytest.approx(exact, abs=1e-6 * 20)
        assignment = dyn.assignment()
        assert len(set(assignment.values()) - {None}) == len(dyn.drones)
        event = rng.integers(0, 6)
        nd, nw = len(dyn.drones), len(dyn.waypoints)
        if event == 0 and nw > nd:
            dyn.remove_waypoint(assignment[dyn.drones[0]])
        elif event == 1:
            g = dyn.problem.gamma.copy()
            g[rng.integers(nd)] = draw(nw)
            dyn.set_utilities(gamma=g)
        elif event == 2:
            d = dyn.problem.delta.copy()
            d[:, rng.integers(nw)] = draw(nd)
            dyn.set_utilities(delta=d)
        elif event == 3 and nd > 1:
            dyn.remove_drone(dyn.drones[int(rng.integers(nd))])
        elif event == 4 and nw > nd:
            dyn.add_drone(next_id, draw(nw), draw(nw))
            next_id += 1
        else:
            dyn.add_waypoint(next_id, draw(nd), draw(nd))
            next_id += 1
        assert not dyn.converged or dyn.iterations_since_change > 0


def test_default_method_its_old_name_and_eta_is_checked():
    dyn = DynamicAllocator([1, 2], [1, 2, 3], [[1, 2, 3], [3, 2, 1]])
    assert dyn.method == "admm-bellman-ford" and dyn.eta == pytest.approx(0.1)
    assert DynamicAllocator([1], [1], [[1.0]], method="fast").method == "admm-bellman-ford"
    with pytest.raises(ValueError, match="unknown method"):
        DynamicAllocator([1], [1], [[1.0]], method="simplex")
    with pytest.raises(ValueError, match="eta must be a positive number"):
        DynamicAllocator([1], [1], [[1.0]], eta=0)


def test_narrow_first_table_widens_inside_the_dynamic_allocator_and_stays_exact():
    """The pruned methods' 16-wide first table cannot hold 20 drones that share 16 favourites;
    the allocator widens it, certifies the optimum, and a later event keeps the wide table."""
    rng = np.random.default_rng(5)
    popular = np.zeros(200)
    popular[:16] = 1.0
    gamma = popular[None, :] + rng.uniform(0, 1, (20, 200))
    alloc = DynamicAllocator(range(20), range(200), gamma)
    assert alloc.run(20_000)
    assert alloc.certificate.value == pytest.approx(solve(gamma, method="assignment").value, abs=1e-6)
    alloc.remove_waypoint(alloc.assignment()[0])
    assert alloc.run(20_000)
    assert alloc._keep is None  # noqa: SLF001 - the width is internal; widening must stick


def test_one_default_penalty_rule_for_solve_the_dynamic_allocator_and_the_cli():
    from swarmot.allocation.methods import DEFAULT_ETA, PAPER_ETA, default_eta

    assert default_eta("admm") == PAPER_ETA and default_eta("fast") == default_eta("pruned-admm") == DEFAULT_ETA
    assert DynamicAllocator([1], [1], [[1.0]], method="admm").eta == PAPER_ETA
    assert DynamicAllocator([1], [1], [[1.0]]).eta == DEFAULT_ETA
