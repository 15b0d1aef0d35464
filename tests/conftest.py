"""Shared test settings: headless plotting, and hypothesis tuned for a noisy shared machine."""

import os

os.environ.setdefault("MPLBACKEND", "Agg")

from hypothesis import HealthCheck, settings  # noqa: E402

# Timing varies a lot on shared CI machines: no per-example deadline, and a modest
# example budget so property tests stay quick; the properties themselves are unchanged.
settings.register_profile(
    "vinum", deadline=None, max_examples=60, suppress_health_check=[HealthCheck.too_slow]
)
settings.load_profile("vinum")
