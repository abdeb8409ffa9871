"""Suite-wide setup: the hypothesis profile (see hypothesis_profiles.py)."""

from __future__ import annotations

from .hypothesis_profiles import load_profile_from_environment

load_profile_from_environment()
