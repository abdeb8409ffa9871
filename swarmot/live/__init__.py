"""The live page of a mission: a pure model of what the swarm is doing (`model`), the thread-safe
handle the runner feeds it through (`shared`), the operator's buttons (`controls`) and the
aiohttp shell that serves the page and its event stream (`server`). See README.md."""
