"""Fault-injection config: parsing the CLI string and the delivery plan."""

from __future__ import annotations

import random

import pytest

from swarmot.swarm import FaultConfig, plan_delivery


def test_parse_full_string():
    config = FaultConfig.parse("drop=0.3,dup=0.1,delay=0.05:0.2,seed=7")
    assert config == FaultConfig(drop=0.3, dup=0.1, delay=0.05, delay_max=0.2, seed=7)
    assert FaultConfig.parse(str(config)) == config
    assert config.active


@pytest.mark.parametrize("text", ["", "none", " off "])
def test_parse_no_faults(text):
    assert FaultConfig.parse(text) == FaultConfig() and not FaultConfig().active


@pytest.mark.parametrize(
    "text, message",
    [
        ("drop", "NAME=VALUE"),
        ("drop=1.5", "probability in \\[0, 1\\]"),
        ("drop=x", "number"),
        ("delay=0.1", "P:SECONDS"),
        ("delay=0.1:-1", "from 0 to 60"),  # issue #23: bounded, finite, and the bound said
        ("delay=0:1e308", "from 0 to 60"),
        ("delay=0.5:inf", "not a finite number"),
        ("delay=nan:nan", "delay: 'nan' is not a finite number"),  # was "must be a fraction"
        ("dup=nan", "dup: 'nan' is not a finite number"),
        ("loss=0.1", "unknown fault"),
        ("drop=0.1,drop=0.2", "twice"),
    ],
)
def test_parse_errors(text, message):
    with pytest.raises(ValueError, match=message):
        FaultConfig.parse(text)


def test_plan_matches_the_configured_fractions():
    config = FaultConfig(drop=0.3, dup=0.1, delay=0.5, delay_max=0.2)
    rng = random.Random(0)
    plans = [plan_delivery(config, rng) for _ in range(20_000)]
    dropped = sum(not p for p in plans) / len(plans)
    duplicated = sum(len(p) == 2 for p in plans) / len(plans)
    delays = [d for p in plans for d in p]
    assert abs(dropped - 0.3) < 0.02
    assert abs(duplicated - 0.07) < 0.01
    assert all(0 <= d <= 0.2 for d in delays)
    assert abs(sum(d > 0 for d in delays) / len(delays) - 0.5) < 0.02
    assert plan_delivery(FaultConfig(), rng) == [0.0]


def test_same_seed_same_plan():
    config = FaultConfig(drop=0.5, dup=0.5, delay=0.5, delay_max=1.0, seed=11)
    one, two = config.rng(), config.rng()
    assert [plan_delivery(config, one) for _ in range(100)] == [plan_delivery(config, two) for _ in range(100)]
