"""Hypothesis profiles: one knob for how hard every property test searches.

Select one with ``HYPOTHESIS_PROFILE=NAME`` (read by tests/conftest.py) or pytest's
``--hypothesis-profile=NAME``; unset, hypothesis' own choice stands (as before profiles):

* ``default``: hypothesis' built-in default, 100 examples per test unless the test scales it;
* ``ci``: hypothesis' built-in CI profile (the same counts, derandomized, no deadlines, no
  example database), which hypothesis loads by itself when it sees a CI environment;
* ``quick``: a fifth of the examples, for a fast local loop;
* ``thorough``: ten times the examples, no deadlines (now and then, or before a release).

A test that wants more or fewer examples than the base says so with
``@settings(max_examples=examples(n))``: n examples under ``default`` and ``ci``, scaled with
the loaded profile, so ``thorough`` multiplies every test alike and the default run keeps
exactly the counts the tests had when they were hard-coded.
"""

from __future__ import annotations

import os

from hypothesis import settings

BASE_EXAMPLES = 100  # max_examples of hypothesis' default and ci profiles: the unit of examples()

settings.register_profile("quick", settings.get_profile("default"), max_examples=BASE_EXAMPLES // 5)
settings.register_profile("thorough", settings.get_profile("default"), max_examples=BASE_EXAMPLES * 10,
                          deadline=None)


def load_profile_from_environment() -> str:
    """Load the profile HYPOTHESIS_PROFILE names, if it is set; the active profile's name."""
    name = os.environ.get("HYPOTHESIS_PROFILE")
    if name:
        settings.load_profile(name)
    return settings.get_current_profile_name()


def examples(n: int) -> int:
    """`n` examples under the default profile, scaled with the loaded one (at least 1)."""
    return max(1, round(n * settings().max_examples / BASE_EXAMPLES))
