"""The fault drill: a whole swarm, one network namespace per drone, under faults.

Pure cores: `drill_scenarios` (what happens when), `nft` (rule text, counter parsing), `attack`
(hostile packets), `checker` (logs + ground truth + counters -> verdict), `drill_report` (table,
results JSON). Thin shells: `netns` (ip netns / veth / bridge / nft), `drill_run` (one scenario's
processes and triggers), `attacker` (the attacker process), `suite` (several scenarios at once).
"""
