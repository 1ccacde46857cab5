"""Test-wide settings: hypothesis draws the same examples on every run (derandomized), so that
CI reproduces exactly what a session saw; a property found to fail gets its own example test."""

from hypothesis import settings

settings.register_profile("breakmat", derandomize=True, deadline=None)
settings.load_profile("breakmat")
