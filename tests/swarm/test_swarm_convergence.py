"""N replicas over a lossy, duplicating, reordering in-memory bus end equal and complete."""

from __future__ import annotations

import random

from hypothesis import given, settings
from hypothesis import strategies as st

from swarmot.swarm import FaultConfig, NodeConfig
from swarmot.swarm.simulation import LossyBus, run_mission, script

from ..hypothesis_profiles import examples


@settings(max_examples=examples(25), deadline=None)
@given(
    n_drones=st.integers(2, 6),
    n_waypoints=st.integers(3, 16),
    seed=st.integers(0, 2**32 - 1),
)
def test_replicas_converge_under_30_percent_loss(n_drones, n_waypoints, seed):
    faults = FaultConfig(drop=0.3, dup=0.1, delay=0.2, delay_max=2.0, seed=seed)
    run = run_mission(n_drones, n_waypoints, faults, seed=seed, max_rounds=80)
    assert run.converged, f"not converged after {run.rounds} rounds"
    truth = run.truth
    # complete: every scripted arrival is known everywhere, and nothing else
    assert truth.visited() == frozenset(range(n_waypoints))
    assert all(state == truth for state in run.states)
    # the contested waypoint went to the lowest id, on every replica
    (contested,) = truth.reservations().values()
    assert contested >= n_waypoints and truth.reservations() == {min(truth.active_drones()): contested}


def test_convergence_is_fast_without_loss_and_bounded_at_30_percent():
    clean = run_mission(4, 12, FaultConfig(), seed=3)
    lossy = run_mission(4, 12, FaultConfig(drop=0.3, dup=0.1, delay=0.1, delay_max=2.0, seed=3), seed=3)
    assert clean.converged and lossy.converged
    last_scripted_round = max(script(4, 12, random.Random(3)))
    assert clean.rounds <= last_scripted_round + 3
    assert lossy.rounds <= last_scripted_round + 30


def test_bus_drops_duplicates_and_reorders():
    bus = LossyBus(FaultConfig(drop=0.3, dup=0.2, seed=1), random.Random(1), jitter=1.0)
    for i in range(2000):
        bus.broadcast(0, [0, 1], bytes([i % 256, i // 256]), 0.0)
    delivered = [data for _, data in bus.due(10.0)]
    assert 0.6 * 2000 < len(set(delivered)) < 0.8 * 2000
    assert len(delivered) > len(set(delivered))  # duplicates
    assert delivered != sorted(delivered, key=lambda d: d[1] * 256 + d[0])  # reordered
    assert all(receiver == 1 for receiver, _ in bus.due(10.0)) and len(bus) == 0


@settings(max_examples=examples(15), deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n_drones=st.integers(2, 5), when=st.integers(1, 12))
def test_sigkilled_and_restarted_companion_rejoins_the_converged_state(seed, n_drones, when):
    faults = FaultConfig(drop=0.3, dup=0.1, delay=0.1, delay_max=1.0, seed=seed)
    run = run_mission(n_drones, 10, faults, seed=seed, max_rounds=80, restart=(1, when))
    assert run.converged
    assert run.truth.visited() == frozenset(range(10))


@settings(max_examples=examples(10), deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_converges_with_silence_detection_on_under_50_percent_loss(seed):
    """False "silent" verdicts under heavy loss are refuted and still end in one state."""
    config = NodeConfig(heartbeat_interval=1.0, orphan_push_interval=1.0, silence_timeout=3.0)
    faults = FaultConfig(drop=0.5, dup=0.1, seed=seed)
    run = run_mission(4, 10, faults, seed=seed, max_rounds=200, config=config)
    assert run.converged
    assert run.truth.visited() == frozenset(range(10))
    assert run.truth.active_drones() == (1, 2, 3, 4)  # nobody was really silent


def test_paced_mission_without_loss_needs_no_pushes():
    run = run_mission(5, 20, FaultConfig(), seed=1, pace=5, max_rounds=400)
    assert run.converged and run.settle_rounds <= 2
    assert run.stats["pushes"] == 0


def test_silence_refutation_really_happens_under_heavy_loss():
    config = NodeConfig(heartbeat_interval=1.0, orphan_push_interval=1.0, silence_timeout=2.0)
    runs = [run_mission(4, 10, FaultConfig(drop=0.5, seed=s), seed=s, max_rounds=150, config=config) for s in range(5)]
    assert all(r.converged for r in runs)
    assert sum(r.stats["refutations"] for r in runs) > 0


def test_loss_sweep_script_prints_a_table(capsys):
    from swarmot.swarm import simulation

    assert simulation.main(["--seeds", "2", "--losses", "0,0.3", "--drones", "3", "--waypoints", "6"]) == 0
    out = capsys.readouterr().out
    assert "| 30% | 2/2 |" in out and "| 0% | 2/2 |" in out
